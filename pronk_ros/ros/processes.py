"""Supervised child processes: start, collect output, stop with signal escalation.

Used by the launcher and by the integration-test harness. Each child runs in its own session
(process group), so stopping it also stops anything it spawned: Ctrl-C never leaves orphans.
"""

from __future__ import annotations

import ctypes
import functools
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

_PR_SET_PDEATHSIG = 1  # prctl option (linux/prctl.h)
_SIG_DFL = 0  # signal.h: the default disposition

#: The escalation ladder and how long each rung waits for the process to exit [s]. The first
#: SIGINT is an orderly stop: the simulator's wait for its final answer (1 s) and every node's
#: for its readers' acknowledgements (2 s), then the teardown; at load 15 a simulator that had
#: printed its summary had still not exited 5 s after it. SIGUSR1 before SIGKILL: a node then
#: prints every thread's stack (`spin_node` registers faulthandler, which answers even while
#: the interpreter is stuck in C), so a hang says where.
ESCALATION: tuple[tuple[signal.Signals, float], ...] = (
    (signal.SIGINT, 10.0),
    (signal.SIGINT, 3.0),
    (signal.SIGTERM, 3.0),
    (signal.SIGUSR1, 1.0),
    (signal.SIGKILL, 5.0),
)


def _prepare_child(defer_sigint: bool) -> None:
    """In the child, before exec: SIGINT back to its default, SIGTERM when the supervisor dies;
    with ``defer_sigint``, SIGINT blocked (`ManagedProcess`).

    A supervisor started in the background by a non-interactive shell (`cmd &`) inherits SIGINT
    ignored, and so would every child: Ctrl-C must stop a node however the run was started. libc's
    signal(), not Python's, because Popen may be called from a thread other than the main one.
    """
    libc = ctypes.CDLL(None, use_errno=True)
    libc.signal(signal.SIGINT, _SIG_DFL)
    if defer_sigint:
        signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})  # kept across exec
    if sys.platform.startswith("linux"):
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)


@dataclass(frozen=True)
class StopReport:
    """How a supervised process ended."""

    name: str
    returncode: int | None
    signals: tuple[str, ...]  # signals sent, in order (empty: it had exited on its own)

    @property
    def killed(self) -> bool:
        return "SIGKILL" in self.signals

    @property
    def clean(self) -> bool:
        """Exited with status 0 without needing SIGKILL."""
        return self.returncode == 0 and not self.killed

    def describe(self) -> str:
        if self.signals:
            how = " -> ".join(self.signals)
        elif self.returncode is not None and self.returncode < 0:
            how = f"killed by {signal.Signals(-self.returncode).name}, not by the launcher"
        else:
            how = "exited by itself"
        return f"{self.name}: returncode {self.returncode} ({how})"


class ManagedProcess:
    """A child process whose combined stdout/stderr is collected line by line.

    ``defer_sigint``: the child starts with SIGINT blocked, and a SIGINT sent meanwhile waits
    until the program unblocks it once its own handler is in place (a suite node: `spin_nodes`,
    the recorder). Else Python's default handler raises KeyboardInterrupt wherever the child is,
    and one sent while a node still imports its modules (1.3-1.5 s at load 6) ended it with -2
    instead of an orderly stop's 0.
    """

    def __init__(self, name: str, argv: Sequence[str], env: Mapping[str, str], *,
                 on_line: Callable[[str, str], None] | None = None,
                 defer_sigint: bool = False) -> None:
        self.name = name
        self.argv = list(argv)
        self._lines: list[str] = []
        self._lock = threading.Lock()
        self._on_line = on_line
        self._signals: list[str] = []
        self.popen = subprocess.Popen(
            self.argv, env=dict(env), stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT, text=True, bufsize=1, start_new_session=True,
            preexec_fn=functools.partial(_prepare_child, defer_sigint))
        self._reader = threading.Thread(target=self._read, name=f"{name}-output", daemon=True)
        self._reader.start()

    def _read(self) -> None:
        assert self.popen.stdout is not None
        for line in self.popen.stdout:
            line = line.rstrip("\n")
            with self._lock:
                self._lines.append(line)
            if self._on_line is not None:
                self._on_line(self.name, line)

    @property
    def pid(self) -> int:
        return self.popen.pid

    @property
    def output(self) -> str:
        with self._lock:
            return "\n".join(self._lines)

    def running(self) -> bool:
        return self.popen.poll() is None

    def wait_for_output(self, text: str, timeout: float) -> bool:
        """Wait until ``text`` appears in the output; False on timeout or exit without it."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if text in self.output:
                return True
            if not self.running() and not self._reader.is_alive():
                return text in self.output
            time.sleep(0.02)
        return text in self.output

    def send(self, sig: signal.Signals) -> None:
        """Send a signal to the child's whole process group."""
        if self.running():
            self._signals.append(sig.name)
            try:
                os.killpg(self.popen.pid, sig)
            except ProcessLookupError:
                pass

    def wait(self, timeout: float | None = None) -> int | None:
        try:
            return self.popen.wait(timeout)
        except subprocess.TimeoutExpired:
            return None

    def stop(self, ladder: Sequence[tuple[signal.Signals, float]] = ESCALATION) -> StopReport:
        """Stop by the rungs of ``ladder`` (SIGINT, SIGINT, SIGTERM, SIGUSR1, SIGKILL), each given
        time to work."""
        for sig, patience in ladder:
            if not self.running():
                break
            self.send(sig)
            self.wait(patience)
        self._reader.join(timeout=2.0)
        return self.report()

    def report(self) -> StopReport:
        return StopReport(self.name, self.popen.poll(), tuple(self._signals))
