"""The `pronk` command: one module per verb, each with `add_arguments(parser)` and `run(args)`.

Exit codes: 0 success, 1 a user error (a PronkError), 2 a usage error.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from pronk_ros.core.errors import PronkError

#: Verb name -> module under pronk_ros.cli. Each module's docstring is the verb's help.
VERBS: dict[str, str] = {
    "stride": "stride",
    "predict": "predict",
    "deadbeat": "deadbeat",
    "region": "region",
    "bench": "bench",
    "launch": "launch",
    "bag": "bag",
    "topic": "topic",
    "experiments": "experiments",
}


def add_verbs(parser: argparse.ArgumentParser, verbs: dict[str, str], *, dest: str,
              run_key: str) -> None:
    """Sub-commands from modules under pronk_ros.cli (``add_arguments``, ``run``, docstring)."""
    subparsers = parser.add_subparsers(dest=dest, metavar=dest.upper(), required=True)
    for name, module_name in verbs.items():
        module = importlib.import_module(f"pronk_ros.cli.{module_name}")
        doc = (module.__doc__ or "").strip().splitlines()
        sub = subparsers.add_parser(name, help=doc[0] if doc else None,
                                    description=module.__doc__)
        module.add_arguments(sub)
        sub.set_defaults(**{run_key: module.run})


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="pronk",
        description="Adaptive dead-beat control of the planar pronking hexapod (Slimpod).")
    add_verbs(parser, VERBS, dest="verb", run_key="_run")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the `pronk` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args._run(args) or 0)
    except PronkError as exc:
        print(f"pronk {args.verb}: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
