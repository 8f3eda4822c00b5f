"""`pronk bag recover` through the CLI: exit 0 full, 3 partial, 1 nothing; one-line account."""

from __future__ import annotations

from pathlib import Path

import pytest
from mcap.reader import make_reader

from pronk_ros.cli import main
from tests.bag.bag_samples import read_anyreader, receive_time, write_sample_bag

COUNT = 300


def _crashed_bag(root: Path, cut: str) -> tuple[Path, int]:
    """A bag without metadata.yaml, its file cut; returns it and how many messages survive."""
    bag = write_sample_bag(root / "run", COUNT, chunk_size=4096, flush_interval_s=None)
    (bag / "metadata.yaml").unlink()
    mcap_file = bag / "run_0.mcap"
    with mcap_file.open("rb") as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None and len(summary.chunk_indexes) > 2
    last = summary.chunk_indexes[-1]
    end_of_data = last.chunk_start_offset + last.chunk_length + last.message_index_length
    size = {"footer": end_of_data, "mid_chunk": last.chunk_start_offset + 50, "header": 20}[cut]
    with mcap_file.open("r+b") as stream:
        stream.truncate(size)
    # Messages are in time order, so the last chunk holds those from its start time on.
    in_last = sum(receive_time(i) >= last.message_start_time for i in range(COUNT))
    return bag, {"footer": COUNT, "mid_chunk": COUNT - in_last, "header": 0}[cut]


@pytest.mark.parametrize(("cut", "code"), [("footer", 0), ("mid_chunk", 3), ("header", 1)])
def test_exit_codes_and_account(tmp_path: Path, cut: str, code: int,
                                capsys: pytest.CaptureFixture[str]) -> None:
    bag, kept = _crashed_bag(tmp_path, cut)
    assert main(["bag", "recover", str(bag)]) == code
    out, err = capsys.readouterr()
    line = out if code != 1 else err
    assert line.count("\n") == 1 and (err if code != 1 else out) == ""
    assert "Traceback" not in out + err
    if code == 1:
        assert "nothing recovered" in line and not (bag / "metadata.yaml").exists()
        return
    assert f"kept {kept} messages on 4 topics" in line
    assert len(list(read_anyreader(bag))) == kept
    assert main(["bag", "info", str(bag)]) == 0
    assert f"Messages:          {kept}" in capsys.readouterr().out


def test_missing_bag_is_exit_1(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bag", "recover", str(tmp_path / "nope")]) == 1
    _, err = capsys.readouterr()
    assert err.count("\n") == 1 and "does not exist" in err
