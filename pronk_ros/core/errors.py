"""The core's errors: subclasses of the one base (pronk_ros/errors.py, re-exported here) that
also derive from the matching builtin."""

from __future__ import annotations

import math

from pronk_ros.errors import PronkError as PronkError


class InvalidParameterError(PronkError, ValueError):
    """A physical or controller parameter is out of its valid range."""


class InvalidStateError(PronkError, ValueError):
    """A state (apex, command) is non-finite or physically meaningless."""


class InfeasibleTargetError(PronkError, ValueError):
    """A target apex lies outside the physically meaningful range."""


def require_finite(owner: str, **values: float) -> None:
    """Raise InvalidStateError naming the first non-finite value."""
    for name, value in values.items():
        if value.__class__ is float and value - value == 0.0:
            continue  # the common case, checked first: a finite builtin float
        if not isinstance(value, (int, float)) or not math.isfinite(value):
            raise InvalidStateError(f"{owner}.{name} must be a finite number, got {value!r}")
