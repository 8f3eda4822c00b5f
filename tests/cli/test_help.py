"""Every verb's --help speaks to users: each option explained, the verb's text as written.

Before: several options had no help, `experiments --help` printed its usage text as one
paragraph, and `topic --help` showed implementation notes.
"""

from __future__ import annotations

import argparse
import importlib
from collections.abc import Iterator

from pronk_ros.cli import VERBS, build_parser


def parsers(parser: argparse.ArgumentParser,
            module: str | None = None) -> Iterator[tuple[argparse.ArgumentParser, str | None]]:
    """``parser`` with the module that made it, then every sub-command's, depth first."""
    yield parser, module
    group = importlib.import_module(f"pronk_ros.cli.{module}") if module else None
    table = VERBS if module is None else getattr(group, "SUBVERBS", {})
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():  # a verb's own sub-commands: no module
                yield from parsers(sub, table.get(name))


def test_every_option_has_help_or_is_a_refused_ros2_flag_named_in_the_epilog() -> None:
    seen = 0
    for parser, _ in parsers(build_parser()):
        for action in parser._actions:
            if isinstance(action, (argparse._HelpAction, argparse._SubParsersAction)):
                continue
            seen += 1
            if action.help == argparse.SUPPRESS:  # refused: named with its reason instead
                assert all(flag in (parser.epilog or "") for flag in action.option_strings), (
                    parser.prog, action.option_strings)
            else:
                assert action.help and action.help.strip(), (parser.prog, action.dest)
    assert seen > 300


def test_each_verbs_help_is_its_docstring_with_its_line_breaks() -> None:
    """Every --help also formats (a bare % in a help text made `topic echo --help` fail)."""
    checked = 0
    for parser, module in parsers(build_parser()):
        text = parser.format_help()
        if module is not None:
            doc = importlib.import_module(f"pronk_ros.cli.{module}").__doc__
            assert doc and doc.strip() in text, parser.prog
            checked += 1
    assert checked >= len(VERBS)


def test_group_help_names_its_verbs_without_implementation_notes() -> None:
    for verb in ("topic", "bag", "param", "node", "service", "interface"):
        doc = importlib.import_module(f"pronk_ros.cli.{VERBS[verb]}").__doc__ or ""
        assert len(doc.strip().splitlines()) <= 4, verb
        assert not any(word in doc for word in ("rclpy", "import", "module", "SUBVERBS")), verb
