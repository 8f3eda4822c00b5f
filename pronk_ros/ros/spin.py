"""The life of a node: a suite node's process (`spin_node`; several in one: `spin_nodes`), or
a node of its own in a process shared with others (`OwnNode`: tools, the launcher's monitor,
rerun, benchmarks, tests).

Both run loopback-only DDS. A suite node declares `SuiteNode`: it ends its own run by setting
``finished`` to an exit code; when it stops it waits for its readers' acknowledgements, then logs
what it published per topic (`published_line`) and `summary()`.
"""

from __future__ import annotations

import faulthandler
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from types import TracebackType
from typing import Any, Self

import rclpy
from rclpy.duration import Duration
from rclpy.exceptions import InvalidParameterValueException, ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.publisher import Publisher
from rclpy.signals import SignalHandlerOptions

from pronk_ros.core.errors import PronkError
from pronk_ros.ros.environment import enforce_localhost, partition_note

SPIN_PERIOD = 0.01  # s: longest wait of one spin while polling a condition
#: Longest wait at the end for the readers' acknowledgements [s, wall clock]. A dead reader stays
#: matched until its lease ends (~20 s) and never acknowledges: with the simulator's wait for the
#: final answer, a stop must stay well within what the launcher gives the first SIGINT.
ACK_TIMEOUT = 2.0
ACK_SLICE = 0.1  # s, wall clock: the longest single wait for them (signals run in between)

def refuse_unknown_overrides(node: Node) -> None:
    """PronkError if --ros-args set a parameter the node never declared (rclpy ignores it)."""
    declared = node._parameters  # rclpy has no public view of either
    if unknown := sorted(set(node._parameter_overrides) - set(declared)):
        raise PronkError(f"unknown parameter{'s' if len(unknown) > 1 else ''} "
                         f"{', '.join(unknown)} (the parameters of {node.get_name()} are "
                         f"{', '.join(sorted(declared))})")


class CountedPublisher(Publisher):
    """A publisher that counts its messages: the count is its writer's last sequence number."""

    published = 0

    def publish(self, msg: object) -> None:
        super().publish(msg)
        self.published += 1


class SuiteNode(Node):
    """The contract of a node run by `spin_node`."""

    #: None while running; the process's exit code once the node finished its run.
    finished: int | None = None
    #: Set by a second SIGINT or by SIGTERM: end at once; long waits give up between slices.
    abandoned: bool = False

    def create_publisher(self, *args: Any, **kwargs: Any) -> Publisher:
        """Node.create_publisher, counting (`published_line`)."""
        kwargs.setdefault("publisher_class", CountedPublisher)
        return super().create_publisher(*args, **kwargs)

    def unacknowledged(self, timeout: float) -> list[str]:
        """Wait up to ``timeout`` [s] until every reader acknowledged everything; the topics
        some reader did not. Until then a sample a reader lost (a datagram dropped at its full
        socket buffer) can still be sent again; once this node is gone it is lost for good.

        In slices of ACK_SLICE: SIGTERM (`abandoned`) ends the wait within one, also when a
        reader never acknowledges (it is stopped). A wait longer than a slice is announced
        (a stop that pauses says why; a test knows the wait has begun).
        """
        deadline = time.monotonic() + timeout
        late: list[str] = []
        announced = False
        for publisher in self.publishers:
            if not publisher.get_subscription_count():
                continue
            if publisher.wait_for_all_acked(Duration(seconds=ACK_SLICE)):
                continue
            if not announced:
                announced = True
                print(f"{self.get_name()}: waiting (at most {timeout:g} s) for every reader to "
                      f"acknowledge, first of {publisher.topic_name}", file=sys.stderr,
                      flush=True)
            while not publisher.wait_for_all_acked(Duration(seconds=ACK_SLICE)):
                if self.abandoned or time.monotonic() > deadline:
                    late.append(publisher.topic_name)
                    break
        return late

    def published_line(self) -> str:
        """``NAME: published TOPIC N, ...``: what each counted publisher published."""
        counts = sorted((p.topic_name, p.published) for p in self.publishers
                        if isinstance(p, CountedPublisher))
        return f"{self.get_name()}: published " + ", ".join(f"{t} {n}" for t, n in counts)

    def stop(self) -> None:
        """Ctrl-C (a first SIGINT): end the run; a node with more to finish overrides it."""
        self.finished = 0

    def summary(self) -> str:
        """One line on what the node did (counts, misses), logged when it stops."""
        raise NotImplementedError


def spin_node(factory: Callable[[], SuiteNode], name: str,
              args: list[str] | None = None) -> int:
    """Build the node and spin it until Ctrl-C, SIGTERM or ``node.finished``; 0 on success.

    A first SIGINT asks the node to stop (`SuiteNode.stop`: the simulator ends on a complete
    stride); a second one, or SIGTERM, abandons the run (`SuiteNode.abandoned`): it ends after
    the running callback, within a spin (0.1 s). No exception is raised into a callback and
    rclpy's own handlers are not installed: they shut the context down under a running
    callback (a FATAL timer traceback when it was waiting for acknowledgements). Once the nodes
    have stopped, SIGINT is ignored until the process exits. Invalid or unknown parameters exit
    with 1 and a one-line reason; ``node.summary()`` is logged at the end.
    """
    return spin_nodes([factory], name, args)


def spin_nodes(factories: Sequence[Callable[[], SuiteNode]], name: str,
               args: list[str] | None = None) -> int:
    """`spin_node` for several nodes in one process, on one executor (composed mode): each is
    built in turn, signals reach them all, the process ends once every node has finished (the
    highest exit code) and logs each node's summary."""
    enforce_localhost()
    print(f"{name}: {partition_note()}", file=sys.stderr, flush=True)
    faulthandler.register(signal.SIGUSR1, all_threads=True)  # the last rung before SIGKILL
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    nodes: list[SuiteNode] = []
    received: list[int] = []

    def on_signal(number: int, _frame: object) -> None:
        received.append(number)
        if len(nodes) < len(factories):
            raise KeyboardInterrupt
        for node in nodes:
            if number == signal.SIGINT and len(received) == 1:
                node.stop()
            else:
                node.abandoned = True
                node.finished = 0 if node.finished is None else node.finished

    previous = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    code = 0
    try:
        # A launch starts a node with SIGINT blocked (`ManagedProcess`): one sent meanwhile
        # arrives here, where it is an orderly stop (0), not a traceback in an import (-2).
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
        executor = EventsExecutor()
        for factory in factories:
            node = factory()
            nodes.append(node)
            refuse_unknown_overrides(node)
            executor.add_node(node)
        while rclpy.ok() and any(node.finished is None for node in nodes):
            try:
                executor.spin_once(timeout_sec=0.1)
            except RuntimeError:  # RCLError, or a pybind11 cast error of a half-torn-down wait
                if rclpy.ok():
                    raise
                break  # the context was shut down under the executor: a normal stop
        code = max(int(node.finished or 0) for node in nodes)
        for node in nodes:
            if rclpy.ok() and not node.abandoned and (late := node.unacknowledged(ACK_TIMEOUT)):
                print(f"{node.get_name()}: warning: not acknowledged by every reader within "
                      f"{ACK_TIMEOUT:g} s: {', '.join(late)}", file=sys.stderr)
    except (KeyboardInterrupt, ExternalShutdownException):
        if not nodes:  # stopped while importing or building (the controller's warm-up solve)
            print(f"{name}: published nothing (stopped before it started)", file=sys.stderr)
        elif len(nodes) < len(factories):
            print(f"{name}: stopped before it started", file=sys.stderr)
    except (PronkError, InvalidParameterValueException, ParameterException) as exc:
        print(f"{name}: error: {exc}", file=sys.stderr)
        code = 1
    finally:
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # the summary is printed in any case,
        signal.signal(signal.SIGTERM, signal.SIG_DFL)  # and SIGTERM still ends a stuck exit
        for node in nodes:
            print(node.published_line(), file=sys.stderr)
            print(node.summary(), file=sys.stderr, flush=True)
            node.destroy_node()
        rclpy.try_shutdown()
        signals_for_the_exit(previous)
    return code


def signals_for_the_exit(previous: dict[int, Any]) -> None:
    """At the end of a node's process: SIGTERM back to its ``previous`` handler (it ends a stuck
    exit), SIGINT ignored until the process has exited (there is nothing left to stop). Python's
    own SIGINT handler, put back, is reset to the default action at finalization, and a second
    Ctrl-C during the slow end of DDS (the stop ladder's, 10 s after the first) killed a node
    that had stopped: -2."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, previous[signal.SIGTERM])


class OwnNode:
    """A node in an rclpy context and executor of its own, in a process shared with others.

    Spun by the caller (`spin_until`, `spin_for`) or in a background thread
    (`spin_in_background`); use as a context manager or call `close`. ``hidden`` makes a tool's
    node: no rosout, no parameter or type-description services (a service type's support
    imports numpy, through service_msgs: ~0.1 s of a tool's start). ``period`` [s] is the
    longest single wait of a spin, which bounds the reaction to a deadline or a condition.
    """

    def __init__(self, name: str, *, hidden: bool = False, period: float = SPIN_PERIOD) -> None:
        self.period = period
        enforce_localhost()
        self.context = rclpy.Context()
        rclpy.init(args=[], context=self.context)
        self.node = rclpy.create_node(
            name, context=self.context, enable_rosout=not hidden,
            start_parameter_services=not hidden,
            parameter_overrides=[Parameter("start_type_description_service", value=False)]
            if hidden else None)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._thread: threading.Thread | None = None

    def __enter__(self) -> Self:
        return self

    def __exit__(self, kind: type[BaseException] | None, value: BaseException | None,
                 traceback: TracebackType | None) -> None:
        self.close()

    def spin_until(self, done: Callable[[], bool], timeout: float | None) -> bool:
        """Spin until ``done()`` (True) or ``timeout`` seconds pass (False); None: no deadline.

        Ctrl-C that shut the context down under the executor raises KeyboardInterrupt.
        """
        deadline = None if timeout is None else time.monotonic() + timeout
        while not done():
            remaining = self.period if deadline is None else deadline - time.monotonic()
            if remaining <= 0.0:
                return False
            try:
                self.executor.spin_once(timeout_sec=min(self.period, remaining))
            except RuntimeError:  # RCLError, or a pybind11 cast error of a half-torn-down wait
                if self.context.ok():
                    raise
                raise KeyboardInterrupt from None
        return True

    def spin_for(self, seconds: float) -> None:
        """Spin (serving callbacks and discovery) for ``seconds``."""
        self.spin_until(lambda: False, seconds)

    def spin_in_background(self) -> None:
        """Spin in a daemon thread until `close`."""
        self._thread = threading.Thread(target=self._spin, name=self.node.get_name(),
                                        daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        try:
            while self.context.ok():
                self.executor.spin_once(timeout_sec=0.05)
        except Exception:  # noqa: BLE001  (the context was shut down under the executor)
            pass

    def close(self) -> None:
        """Leave the graph at once (a later run must not count this node's endpoints)."""
        if self._thread is not None:
            self.context.try_shutdown()
            self._thread.join(timeout=2.0)
            self.node.destroy_node()
        else:
            self.executor.shutdown(timeout_sec=1.0)
            self.node.destroy_node()
            self.context.try_shutdown()
