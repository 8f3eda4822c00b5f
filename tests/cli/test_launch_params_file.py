"""`pronk launch --params-file FILE`: ros2's parameters YAML, checked before anything starts."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from pronk_ros.cli import main
from pronk_ros.cli.params_file import load_params_file, merged
from pronk_ros.core.errors import PronkError
from pronk_ros.ros.environment import ros_environment
from pronk_ros.ros.topics import STIFFNESS
from tests.bag.bag_samples import read_anyreader

NODES = ["pronk_sim", "pronk_controller", "pronk_adapter", "pronk_recorder"]


def params(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "params.yaml"
    path.write_text(text)
    return path


def test_node_names_wildcards_and_nested_names(tmp_path: Path) -> None:
    path = params(tmp_path, """
/**:
  ros__parameters:
    scenario: stiffness_high_20
pronk_adapter:
  ros__parameters:
    gain: 0.9
/pronk_sim:
  ros__parameters:
    strides: 7
    nested: {a: 1, b: [1.0, 2.0]}
/pronk_c*:
  ros__parameters:
    variant: v1
""")
    got = load_params_file(path, NODES)
    assert got["pronk_adapter"] == {"scenario": "stiffness_high_20", "gain": 0.9}
    assert got["pronk_sim"] == {"scenario": "stiffness_high_20", "strides": 7, "nested.a": 1,
                                "nested.b": [1.0, 2.0]}
    assert got["pronk_controller"] == {"scenario": "stiffness_high_20", "variant": "v1"}
    assert got["pronk_recorder"] == {"scenario": "stiffness_high_20"}
    # --param wins over the file.
    assert merged(got, {"pronk_adapter": {"gain": 0.5}})["pronk_adapter"]["gain"] == 0.5


@pytest.mark.parametrize(("text", "says"), [
    ("pronk_adaptr:\n  ros__parameters:\n    gain: 0.9\n",
     "pronk_adaptr: no such node (the nodes are pronk_sim, pronk_controller, pronk_adapter, "
     "pronk_recorder)"),
    ("pronk_adapter:\n  gain: 0.9\n", "no ros__parameters mapping under the node name"),
    ("pronk_adapter:\n  ros__parameters: {gain: .nan}\n", "parameter gain: the value must be "
     "finite"),
    ("pronk_adapter:\n  ros__parameters: {gain: [[1]]}\n", "is not a parameter value"),
    ("- just\n- a list\n", "not a mapping of node names"),
    ("a: [unclosed\n", "not YAML"),
])
def test_bad_files_are_refused_with_the_reason(tmp_path: Path, text: str, says: str) -> None:
    with pytest.raises(PronkError, match="--params-file") as caught:
        load_params_file(params(tmp_path, text), NODES)
    assert says in str(caught.value) and "\n" not in str(caught.value)


def test_a_bad_file_stops_the_launch_before_anything_starts(tmp_path: Path, capsys) -> None:
    bag = tmp_path / "bag"
    path = params(tmp_path, "pronk_simulator:\n  ros__parameters: {plant: slip}\n")
    assert main(["launch", "--bag", str(bag), "--params-file", str(path)]) == 1
    out, err = capsys.readouterr()
    assert err.count("\n") == 1 and "no such node (the nodes are pronk_sim," in err, err
    assert "started" not in out and not bag.exists()
    assert main(["launch", "--no-record", "--params-file", str(tmp_path / "none.yaml")]) == 1
    assert "No such file or directory" in capsys.readouterr().err


@pytest.mark.ros
def test_a_params_file_reaches_the_nodes_and_param_wins(tmp_path: Path, ros_domain: int) -> None:
    path = params(tmp_path, """
pronk_sim:
  ros__parameters: {plant: slip, strides: 6}
pronk_adapter:
  ros__parameters: {gain: 0.5}
""")
    bag = tmp_path / "run"
    result = subprocess.run(
        [sys.executable, "-m", "pronk_ros.cli", "launch", "--params-file", str(path),
         "--param", "pronk_adapter:gain:=0.9", "--bag", str(bag), "--no-colour",
         "--domain-id", str(ros_domain)],
        env=ros_environment(domain_id=ros_domain), capture_output=True, text=True, timeout=180)
    output = result.stdout + result.stderr
    assert result.returncode == 0, output
    assert "slip plant" in output and "pronk_sim: 6 strides" in output, output
    gains = {m.message.gain for m in read_anyreader(bag) if m.topic == STIFFNESS}
    assert gains == {0.9}, gains
