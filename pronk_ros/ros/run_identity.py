"""Which run a suite node serves, and which messages belong to its next stride.

The simulator draws a run identity when it starts (`new_run_id`) and stamps it on every
ApexState; every answer carries the identity of the apex it answers. The controller and the
adapter follow the run of the first apex they accept (`RunFollower`) and from then on take
only apexes of that run with the next stride index and a stamp no earlier than the previous
apex's and at most `MAX_STRIDE_TIME` after it, and answers of that run stamped with their
apex's stamp. Anything else (a hijacked command, an early fake apex, a stamp in the past or the
future) is a rejection with its reason. A new run (stride 0 of another identity) replaces one
that has been silent for `NEW_RUN_SILENCE`; a follower that missed an apex catches up once
`RESYNC` apexes of its run in a row continue each other.
"""

from __future__ import annotations

import secrets
import time

from builtin_interfaces.msg import Time

from pronk_ros.messages.conversions import seconds

MAX_STRIDE_TIME = 10.0  # s, simulated: the longest apex-to-apex time an apex may claim
NEW_RUN_SILENCE = 5.0  # s, wall clock: how long a run is silent before another may replace it
HISTORY = 16  # strides of apex stamps kept to check the answers against
RESYNC = 3  # apexes of the run in a row, each the next of the one before, that a follower takes


def new_run_id() -> int:
    """A fresh, non-zero run identity (0 means none: a recording older than run identities)."""
    return secrets.randbits(32) or 1


def same_stamp(a: Time, b: Time) -> bool:
    return a.sec == b.sec and a.nanosec == b.nanosec


def _follows(previous: Time, stamp: Time) -> bool:
    """``stamp`` may be the next apex's after ``previous`` (a fall's reset apex may share it)."""
    return seconds(previous) <= seconds(stamp) <= seconds(previous) + MAX_STRIDE_TIME


class RunFollower:
    """The run a node follows: its identity, the last accepted stride and the apex stamps."""

    def __init__(self) -> None:
        self.run_id: int | None = None
        self.stride = -1
        self.stamps: dict[int, Time] = {}
        self._since = 0.0
        self._skipped: list[tuple[int, Time]] = []  # rejected apexes of the run, in a row

    def admit_apex(self, run_id: int, stride: int, stamp: Time) -> str | None:
        """Follow the apex if it is the next one of this run (or the first one seen); else
        why not. A run that went on without this follower (an apex it missed) is taken up
        again after RESYNC apexes that continue each other."""
        problem = self._apex_problem(run_id, stride, stamp)
        if problem is not None and not self._caught_up(run_id, stride, stamp):
            return problem
        if run_id != self.run_id:
            self.stamps.clear()
        self._skipped = []
        self.run_id, self.stride, self._since = run_id, stride, time.monotonic()
        self.stamps[stride] = stamp
        for old in [s for s in self.stamps if s < stride - HISTORY]:
            del self.stamps[old]
        return None

    def _caught_up(self, run_id: int, stride: int, stamp: Time) -> bool:
        """Whether an apex of this run ahead of the follower ends RESYNC of them in a row."""
        chain = self._skipped
        if run_id != self.run_id or stride <= self.stride:
            return False
        if chain and not (stride == chain[-1][0] + 1 and _follows(chain[-1][1], stamp)):
            chain.clear()
        chain.append((stride, stamp))
        return len(chain) >= RESYNC

    def foreign(self, run_id: int, stride: int) -> str | None:
        """Why apex ``stride`` of run ``run_id`` belongs to another run than the one followed
        (None: to this one, or it may begin a new one). Needs neither the apex's values nor its
        stamp, so a node asks it before decoding the message."""
        if self.run_id is None or run_id == self.run_id:
            return None
        if stride == 0 and time.monotonic() - self._since > NEW_RUN_SILENCE:
            return None  # a new run after the previous one went silent
        return f"of run {run_id}, not of this run {self.run_id}"

    def _apex_problem(self, run_id: int, stride: int, stamp: Time) -> str | None:
        if self.run_id is None:
            return None
        if run_id != self.run_id:
            return self.foreign(run_id, stride)
        if stride != self.stride + 1:
            return f"stride {stride} is not the next one ({self.stride + 1})"
        if not _follows(self.stamps[self.stride], stamp):
            return (f"stamp {seconds(stamp):.6f} s is not within {MAX_STRIDE_TIME} s after the "
                    f"previous apex's {seconds(self.stamps[self.stride]):.6f} s")
        return None

    def answer_problem(self, run_id: int, stride: int, stamp: Time) -> str | None:
        """Why an answer to apex ``stride`` is not of this run's apex (None: it is, as far as
        is known; an answer whose apex has not been accepted yet is checked again later)."""
        if self.run_id is not None and run_id != self.run_id:
            return f"of run {run_id}, not of this run {self.run_id}"
        apex_stamp = self.stamps.get(stride)
        if apex_stamp is not None and not same_stamp(stamp, apex_stamp):
            return (f"stamped {seconds(stamp):.6f} s, not with its apex's "
                    f"{seconds(apex_stamp):.6f} s")
        return None
