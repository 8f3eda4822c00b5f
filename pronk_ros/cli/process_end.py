"""The end of a `pronk` process whose verb had a graph node: without the exit that waits.

Fast DDS's participant factory is a static C++ object; its destructor, run by the C library's
exit handlers after Python has finalized, sleeps 100 ms (``DomainParticipantFactory::
~DomainParticipantFactory``, seen with gdb and strace): 0.1 s of wall and no CPU at the end of
every graph verb, as much as a third of its start-up. By the time the verb returns, its node has
been destroyed: its participant has told the peers that it left and its DDS threads have ended.
A graph verb keeps nothing else an exit handler would finish (no files, threads or temporary
files), so the process flushes its output and ends with `os._exit`. Only a process that is the
command's own ends so (`pronk_ros.cli.main` without ``argv``); a caller's process goes on.
"""

from __future__ import annotations

import os
import sys

#: Set once a graph verb's node has left the graph (`node_left`).
_graph_node_left = False


def node_left() -> None:
    """Note that this process's graph node has been destroyed (its participant is gone)."""
    global _graph_node_left
    _graph_node_left = True


def end(code: int) -> None:
    """End this process with ``code`` at once if its graph node has left; else return.

    A closed stdout (`| head`) ends with 0, as the dispatcher ends it.
    """
    if not _graph_node_left:
        return
    try:
        sys.stdout.flush()
    except BrokenPipeError:
        code = 0
    try:
        sys.stderr.flush()
    except OSError:
        pass
    os._exit(code)
