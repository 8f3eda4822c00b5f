"""pronk service list|type|find|call against a real `pronk bag play` over DDS: the player's
pause service pauses and resumes it."""

from __future__ import annotations

import pytest

from pronk_ros.cli import main
from tests.bag.bag_samples import write_sample_bag

pytestmark = pytest.mark.ros

DEADLINE = "30"  # s: generous discovery and answer deadline on a loaded 2-core machine
PAUSE = "/pronk_player/pause"


def run_cli(capfd, *argv: str) -> tuple[int, str, str]:
    code = main(["service", *argv])
    out, err = capfd.readouterr()
    return code, out, err


def test_list_type_find_and_call_the_players_pause(tmp_path, ros_processes, capfd) -> None:
    bag = write_sample_bag(tmp_path / "run", 40)
    player = ros_processes.start_module("player", "pronk_ros.cli", "bag", "play", str(bag),
                                        "--start-paused")
    code, out, err = run_cli(capfd, "type", PAUSE, "--spin-time", DEADLINE)
    assert (code, out) == (0, "std_srvs/srv/SetBool\n"), err
    code, out, err = run_cli(capfd, "list", "-t", "--spin-time", "5")
    assert code == 0, err
    assert f"{PAUSE} [std_srvs/srv/SetBool]" in out.splitlines()
    assert "/pronk_player/get_parameters [rcl_interfaces/srv/GetParameters]" in out
    code, out, err = run_cli(capfd, "find", "std_srvs/srv/SetBool", "--spin-time", "5")
    assert (code, out) == (0, f"{PAUSE}\n"), err
    code, out, err = run_cli(capfd, "find", "std_srvs/srv/SetBool", "-c", "--spin-time", "5")
    assert (code, out) == (0, "1\n"), err

    code, out, err = run_cli(capfd, "call", PAUSE, "std_srvs/srv/SetBool", "{data: true}",
                             "--timeout", DEADLINE)
    assert code == 0, err
    assert out == ("requester: making request: std_srvs.srv.SetBool_Request(data=True)\n\n"
                   "response:\nstd_srvs.srv.SetBool_Response(success=True, "
                   "message='already paused')\n\n")
    assert player.running
    code, out, err = run_cli(capfd, "call", PAUSE, "std_srvs/srv/SetBool", "{data: false}",
                             "--timeout", DEADLINE)
    assert code == 0, err
    assert "message='playing')" in out
    assert player.wait(60) == 0, player.output
    assert "played 40 messages" in player.output


def test_call_errors_are_one_line(capfd) -> None:
    code, out, err = run_cli(capfd, "call", PAUSE, "std_srvs/srv/NoSuch", "{}")
    assert (code, out) == (1, "")
    assert err == ("pronk service: error: unknown service type 'std_srvs/srv/NoSuch': package "
                   "'std_srvs' has no service 'NoSuch'\n")
    code, out, err = run_cli(capfd, "call", "/pronk_nobody/pause", "std_srvs/srv/SetBool",
                             "{data: true}", "--timeout", "0.5")
    assert (code, out) == (1, "")
    assert err == ("pronk service: error: service '/pronk_nobody/pause' does not exist (not "
                   "in the graph after 0.5 s)\n")
    code, out, err = run_cli(capfd, "call", PAUSE, "std_srvs/srv/SetBool", "{dta: true}")
    assert code == 1 and "dta" in err and err.count("\n") == 1, err
