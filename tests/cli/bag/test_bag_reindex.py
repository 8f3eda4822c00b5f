"""`pronk bag reindex` through the CLI: one line on success, one-line errors with exit 1."""

from __future__ import annotations

from pathlib import Path

import pytest

from pronk_ros.cli import main
from tests.bag.bag_samples import write_sample_bag


def test_rebuilds_missing_metadata(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bag = write_sample_bag(tmp_path / "run", 40, split_duration_s=0.01)
    original = (bag / "metadata.yaml").read_text()
    (bag / "metadata.yaml").unlink()
    assert main(["bag", "reindex", str(bag)]) == 0
    out, err = capsys.readouterr()
    assert err == "" and out.count("\n") == 1
    assert out == (f"pronk bag reindex: {bag}: 40 messages on 4 topics in 4 files, 0.039 s; "
                   f"metadata.yaml rebuilt (it was missing)\n")
    assert (bag / "metadata.yaml").read_text() == original
    assert main(["bag", "info", str(bag)]) == 0
    out, err = capsys.readouterr()
    assert err == "" and "Messages:          40" in out
    assert main(["bag", "reindex", str(bag)]) == 0
    assert capsys.readouterr().out.endswith("metadata.yaml was already up to date\n")


def _bad(root: Path, case: str) -> Path:
    if case == "missing":
        return root / "missing"
    if case == "file":
        return write_sample_bag(root / "run", 4) / "run_0.mcap"
    path = root / case
    path.mkdir()
    if case == "crashed":
        data = (write_sample_bag(root / "run", 40) / "run_0.mcap").read_bytes()
        (path / "crashed_0.mcap").write_bytes(data[:len(data) - 200])
    elif case == "not_mcap":
        (path / "not_mcap_0.mcap").write_bytes(b"PK\x03\x04" * 20)
    return path


@pytest.mark.parametrize(("case", "says"), [
    ("missing", "does not exist"),
    ("file", "is not a bag directory"),
    ("empty", "holds no .mcap storage files"),
    ("crashed", "run `pronk bag recover`"),
    ("not_mcap", "not an MCAP file"),
])
def test_bad_input_is_one_line_exit_1(tmp_path: Path, case: str, says: str,
                                      capsys: pytest.CaptureFixture[str]) -> None:
    path = _bad(tmp_path, case)
    assert main(["bag", "reindex", str(path)]) == 1
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1 and err.startswith("pronk bag")
    assert says in err and "Traceback" not in err
    if path.is_dir():
        assert not (path / "metadata.yaml").exists()


def test_no_argument_is_a_usage_error(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(["bag", "reindex"])
    assert exit_info.value.code == 2
