"""The base of every error pronk_ros raises on purpose, below every package that raises one.

The core's errors (core/errors.py) and the bag library's (bag/errors.py) derive from it, so the
bag library needs nothing of the core, and `pronk` reports any of them in one line.
"""

from __future__ import annotations


class PronkError(Exception):
    """Base of every error pronk_ros raises on purpose."""
