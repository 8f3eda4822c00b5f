"""The `pronk` command: one module per verb, each with `add_arguments(parser)` and `run(args)`.

A verb group (`bag`, `topic`) is a package whose ``SUBVERBS`` name its verb modules (and no
``add_arguments``). Verbs import no other verb: what several share lives in an argument or
helper module. Exceptions become exit codes here and nowhere else: 0 success, 1 a user error (a
PronkError or OSError), 2 a usage error (UsageError; argparse's own too), 130 Ctrl-C; a closed
stdout (`| head`) ends quietly with 0. Tab completion (argcomplete):
`eval "$(register-python-argcomplete pronk)"`.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence

from pronk_ros.cli import process_end
from pronk_ros.cli.arguments import INTERRUPTED, UsageError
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
    "param": "param",
    "node": "node",
    "service": "service",
    "interface": "interface",
    "experiments": "experiments",
}

USER_ERROR, USAGE_ERROR = 1, 2


#: The words of the command line being parsed (set by `main`): a group builds only the typed
#: sub-verb's parser when it names one, so `pronk bag info` imports no `bag rerun` (numba).
_typed: tuple[str, ...] = ()


def add_verbs(parser: argparse.ArgumentParser, verbs: dict[str, str], *, dest: str) -> None:
    """Sub-commands from modules under pronk_ros.cli (``add_arguments``, ``run``, docstring).

    A group's module has no ``run``: the chosen sub-verb's ``run`` is the one called.
    """
    if (dest == "subverb" and len(_typed) == 2 and parser.prog.split()[-1] == _typed[0]
            and _typed[1] in verbs):  # the typed group and one of its sub-verbs
        verbs = {_typed[1]: verbs[_typed[1]]}
    subparsers = parser.add_subparsers(dest=dest, metavar=dest.upper(), required=True)
    for name, module_name in verbs.items():
        module = importlib.import_module(f"pronk_ros.cli.{module_name}")
        doc = (module.__doc__ or "").strip().splitlines()
        sub = subparsers.add_parser(name, help=doc[0] if doc else None,
                                    description=module.__doc__,  # its own line breaks
                                    formatter_class=argparse.RawDescriptionHelpFormatter)
        if hasattr(module, "SUBVERBS"):  # a group: its sub-verbs are its arguments
            add_verbs(sub, module.SUBVERBS, dest="subverb")
        else:
            module.add_arguments(sub)
        sub.set_defaults(_parser=sub)  # the deepest chosen one wins: it reports unknown flags
        if hasattr(module, "run"):
            sub.set_defaults(_run=module.run)


def build_parser(verb: str | None = None) -> argparse.ArgumentParser:
    """The `pronk` parser: every verb, or only ``verb`` (a known one), so that a verb starts
    without importing the modules of the others (numba, matplotlib, the bag library)."""
    parser = argparse.ArgumentParser(
        prog="pronk",
        description="Adaptive dead-beat control of the planar pronking hexapod (Slimpod).")
    add_verbs(parser, VERBS if verb is None else {verb: VERBS[verb]}, dest="verb")
    return parser


def typed(words: Sequence[str]) -> None:
    """Build the parsers of what ``words`` (the arguments after `pronk`) name, only."""
    global _typed
    _typed = tuple(words[:2])


def completion_parser(line: str) -> argparse.ArgumentParser:
    """The parser tab completion needs for the command line ``line`` typed so far: the chosen
    verb's (its options, sub-verbs, choices), else one naming the verbs (no verb imported)."""
    words = line.split()
    if len(words) > 1 and words[1] in VERBS and (len(words) > 2 or line.endswith(" ")):
        complete = words[1:] if len(words) > 3 or line.endswith(" ") else words[1:2]
        typed(complete)  # a sub-verb still being typed: the group's every sub-verb
        return build_parser(words[1])
    parser = argparse.ArgumentParser(prog="pronk")
    subparsers = parser.add_subparsers(dest="verb")
    for name in VERBS:
        subparsers.add_parser(name)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the `pronk` console script: the exit code of the command ``argv``.

    Without ``argv`` (the script, `python -m pronk_ros.cli`) the process is the command's own:
    a graph verb ends it at once (`process_end`); a caller that passes ``argv`` goes on.
    """
    code = dispatch(list(sys.argv[1:] if argv is None else argv))
    if argv is None:
        process_end.end(code)
    return code


def dispatch(argv: list[str]) -> int:
    """Run the verb ``argv`` names; its exit code."""
    if "_ARGCOMPLETE" in os.environ:  # argcomplete's shell hook asks for completions
        import argcomplete

        line = os.environ.get("COMP_LINE", "")[:int(os.environ.get("COMP_POINT", "0") or 0)]
        argcomplete.autocomplete(completion_parser(line))  # answers and exits
    prog = "pronk"
    try:  # building the parser imports the verb: Ctrl-C there ends quietly too
        typed(argv)
        parser = build_parser(argv[0] if argv and argv[0] in VERBS else None)
        typed(())  # a later build_parser() in this process (tests, tools) is whole again
        prog = parser.prog
        args, unknown = parser.parse_known_args(argv)
        if unknown:  # with the sub-verb's usage, not the top-level one
            args._parser.error(f"unrecognized arguments: {' '.join(unknown)}")
        prog = f"{parser.prog} {args.verb}"
        return int(args._run(args) or 0)
    except UsageError as exc:
        print(f"{exc.prog or prog}: error: {exc}", file=sys.stderr)
        return USAGE_ERROR
    except BrokenPipeError:
        # `pronk topic echo ... | head`: the reader left; end quietly, as a filter should.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except (PronkError, OSError) as exc:
        # Bag and graph errors are PronkErrors; a raw OSError (permissions, disk full) still
        # gets one line, never a traceback.
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return USER_ERROR
    except KeyboardInterrupt:
        return INTERRUPTED
    except ImportError as exc:
        if interrupted_import(exc):
            return INTERRUPTED
        raise


def interrupted_import(exc: BaseException | None) -> bool:
    """True if Ctrl-C caused ``exc``: a SIGINT while a C extension initialises (rclpy's
    pybind11 module) comes back as an ImportError raised from the KeyboardInterrupt."""
    while exc is not None:
        if isinstance(exc, KeyboardInterrupt):
            return True
        exc = exc.__cause__ or exc.__context__
    return False


if __name__ == "__main__":
    sys.exit(main())
