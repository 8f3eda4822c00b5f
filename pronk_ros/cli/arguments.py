"""What the verbs share about their arguments: usage errors and argparse number types."""

from __future__ import annotations

import argparse
import math
from typing import NoReturn

from pronk_ros.core.errors import PronkError

#: The exit code of a command stopped by Ctrl-C (128 + SIGINT, as shells report it).
INTERRUPTED = 130


class UsageError(PronkError):
    """The command line asks for something impossible (exit code 2, one line)."""

    def __init__(self, message: str, *, prog: str | None = None) -> None:
        super().__init__(message)
        self.prog = prog  # the (sub-)command that reports it; None: the verb


def one_line_errors(parser: argparse.ArgumentParser) -> None:
    """Report the parser's usage errors in one line (no usage block), as a UsageError."""
    def error(message: str) -> NoReturn:
        raise UsageError(message, prog=parser.prog)
    parser.error = error  # type: ignore[method-assign]


def finite_float(text: str) -> float:
    """argparse type: a finite real number."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
    return value


def positive_float(text: str) -> float:
    value = float(text)
    if not value > 0.0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
    return value


def positive_int(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {text}")
    return value


def non_negative_float(text: str) -> float:
    value = finite_float(text)
    if not value >= 0.0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text}")
    return value


def non_negative_int(text: str) -> int:
    value = int(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text}")
    return value


def port_number(text: str) -> int:
    """argparse type: a TCP port, 1 to 65535."""
    value = int(text)
    if not 1 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"must be a port in [1, 65535], got {text}")
    return value


def exact_names(topics: list[str]) -> str:
    """A regex that finds exactly these topic names ("" for none): --exclude-topics."""
    import re

    return f"^(?:{'|'.join(map(re.escape, topics))})$" if topics else ""


class _Refused(argparse.Action):
    """A ros2 flag this verb does not take: using it is a usage error that says why."""

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace,
                 values: object, option_string: str | None = None) -> None:
        raise UsageError(f"{option_string}: not supported: {self.reason}", prog=parser.prog)


def refuse(parser: argparse.ArgumentParser, *flags: str, reason: str,
           takes_value: bool = True) -> None:
    """Declare ros2's ``flags`` as refused with ``reason``: left out of the usage, named in the
    help's epilog, and a one-line usage error with the reason when typed."""
    action = parser.add_argument(*flags, action=_Refused, nargs="?" if takes_value else 0,
                                 dest=argparse.SUPPRESS, default=argparse.SUPPRESS,
                                 help=argparse.SUPPRESS)
    action.reason = reason  # type: ignore[attr-defined]
    listed = f"{', '.join(flags)} ({reason})"
    head = "ros2 flags not taken here: "
    parser.epilog = f"{parser.epilog}; {listed}" if parser.epilog else head + listed
