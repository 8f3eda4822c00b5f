"""The dispatcher builds only the chosen verb's parser, so a graph verb starts without the
numerical stack (numba, scipy, matplotlib) and without rclpy until it runs."""

from __future__ import annotations

import subprocess
import sys

import pytest

from pronk_ros.cli import VERBS, build_parser

HEAVY = ("numba", "scipy", "matplotlib", "rclpy")
PROBE = ("import sys; from pronk_ros.cli import build_parser; build_parser({verb!r}); "
         f"print(' '.join(m for m in {HEAVY!r} if m in sys.modules))")


@pytest.mark.parametrize("verb", ["param", "node", "service", "interface", "topic"])
def test_building_a_graph_verbs_parser_imports_nothing_heavy(verb: str) -> None:
    done = subprocess.run([sys.executable, "-c", PROBE.format(verb=verb)], capture_output=True,
                          text=True, timeout=120, check=True)
    assert done.stdout.split() == []


def test_the_full_parser_still_knows_every_verb(capsys) -> None:
    with pytest.raises(SystemExit):
        build_parser().parse_args(["--help"])
    out = capsys.readouterr().out
    assert all(f"    {verb}" in out for verb in VERBS)


def complete(line: str, tmp_path) -> list[str]:
    """What argcomplete's shell hook gets for ``line`` (the cursor at its end)."""
    import os

    out = tmp_path / "completions"
    env = {**os.environ, "_ARGCOMPLETE": "1", "COMP_LINE": line, "COMP_POINT": str(len(line)),
           "_ARGCOMPLETE_STDOUT_FILENAME": str(out), "_ARGCOMPLETE_IFS": "\n"}
    subprocess.run([sys.executable, "-m", "pronk_ros.cli"], env=env, timeout=120, check=True)
    return out.read_text().split()


def test_tab_completion_knows_verbs_sub_verbs_and_flags(tmp_path) -> None:
    assert complete("pronk ba", tmp_path) == ["bag"]
    assert complete("pronk bag rec", tmp_path) == ["recover", "record"]
    assert "--topic-name" in complete("pronk bag info --to", tmp_path)
    assert complete("pronk launch --params", tmp_path) == ["--params-file"]


@pytest.mark.parametrize(("argv", "usage"), [
    (["bag", "info", "--bogus", "x"], "usage: pronk bag info"),
    (["param", "list", "--bogus"], "usage: pronk param list"),
    (["launch", "--bogus"], "usage: pronk launch"),
])
def test_a_wrong_flag_prints_the_sub_verbs_usage(argv: list[str], usage: str, capsys) -> None:
    """Before: the top-level usage (`usage: pronk [-h] VERB ...`)."""
    from pronk_ros.cli import main

    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith(usage) and "unrecognized arguments: --bogus" in err


#: Imports a graph verb's whole run must not make: the numerical stack, numpy (every service
#: type's support imports it through service_msgs), rosidl's code generator (lark).
NOT_AT_RUN = ("numpy", "scipy", "numba", "matplotlib", "lark", "rosidl_parser.parser",
              "service_msgs")
RUN_PROBE = ("import sys; from pronk_ros.cli import main; code = main({argv!r}); "
             f"print(code, *(m for m in {NOT_AT_RUN!r} if m in sys.modules))")


@pytest.mark.parametrize("argv", [["topic", "list", "--spin-time", "0.01"],
                                  ["node", "list", "--spin-time", "0.01"]])
def test_a_graph_verbs_run_imports_neither_numpy_nor_the_code_generator(argv, ros_domain):
    """Before: 0.1 s for numpy (the node's type-description service) and 0.04 s for lark."""
    from pronk_ros.ros.environment import ros_environment

    done = subprocess.run([sys.executable, "-c", RUN_PROBE.format(argv=argv)],
                          env=ros_environment(domain_id=ros_domain), capture_output=True,
                          text=True, timeout=120, check=True)
    assert done.stdout.split()[-1:] == ["0"], done.stdout + done.stderr


#: Ctrl-C (a SIGINT from another thread) DELAY seconds after `main` was entered: while the
#: parser imports the verb, while the node starts, or while it waits for a topic.
CTRL_C_PROBE = """
import os, signal, sys, threading, time
from pronk_ros.cli import main
MAIN = threading.get_ident()

def in_main():
    frame = sys._current_frames().get(MAIN)
    while frame is not None and frame.f_code is not main.__code__:
        frame = frame.f_back
    return frame is not None

def interrupt():
    while not in_main():
        time.sleep(0.0005)
    time.sleep({delay})
    os.kill(os.getpid(), signal.SIGINT)

threading.Thread(target=interrupt, daemon=True).start()
sys.exit(main(["topic", "echo", "/pronk/nothing_here", "--spin-time", "30"]))
"""


def test_ctrl_c_inside_a_c_extensions_import_ends_with_130(monkeypatch, capsys) -> None:
    """A SIGINT while rclpy's pybind11 module initialises reaches Python as `ImportError:
    initialization failed` raised from the KeyboardInterrupt (the test below, delay 0.1, under
    two CPU hogs: exit 1 with a traceback). Any other ImportError still propagates."""
    import pronk_ros.cli as cli

    def interrupted_import(verb):
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as interrupt:
            raise ImportError("initialization failed") from interrupt

    monkeypatch.setattr(cli, "build_parser", interrupted_import)
    assert cli.dispatch(["topic", "list"]) == 130
    assert capsys.readouterr() == ("", "")

    def missing(verb):
        raise ImportError("no module named nowhere")

    monkeypatch.setattr(cli, "build_parser", missing)
    with pytest.raises(ImportError, match="nowhere"):
        cli.dispatch(["topic", "list"])


@pytest.mark.parametrize("delay", [0.0, 0.02, 0.1, 0.3, 1.0])
def test_ctrl_c_at_any_point_of_a_verbs_start_ends_with_130_and_no_traceback(delay, ros_domain):
    """Before: Ctrl-C while the verb's modules were imported printed a traceback."""
    from pronk_ros.ros.environment import ros_environment

    done = subprocess.run([sys.executable, "-c", CTRL_C_PROBE.format(delay=delay)],
                          env=ros_environment(domain_id=ros_domain), capture_output=True,
                          text=True, timeout=120, check=False)
    assert done.returncode == 130 and "Traceback" not in done.stderr, done.stderr
