"""`pronk bag analyze` options: a tolerance must be a finite number >= 0, figures go beside
the bag or below it, never among its files."""

from __future__ import annotations

from pathlib import Path

import pytest

from pronk_ros.cli import main
from tests.bag.bag_samples import write_sample_bag


@pytest.mark.parametrize("tolerance", ["nan", "inf", "-1e-9", "x"])
def test_a_tolerance_that_makes_every_run_consistent_is_refused(
        tmp_path: Path, tolerance: str, capsys: pytest.CaptureFixture[str]) -> None:
    """Before: `--tolerance nan` compared nothing and reported "consistent", exit 0."""
    with pytest.raises(SystemExit) as raised:
        main(["bag", "analyze", str(tmp_path), "--tolerance", tolerance])
    assert raised.value.code == 2
    err = capsys.readouterr().err
    assert "--tolerance" in err and "Traceback" not in err


def test_figures_among_the_bags_files_are_refused(tmp_path: Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    bag = write_sample_bag(tmp_path / "run", 20)
    before = sorted(p.name for p in bag.iterdir())
    assert main(["bag", "analyze", str(bag), "--figures", str(bag)]) == 1
    out, err = capsys.readouterr()
    assert err.count("\n") == 1 and "would write into the input bag" in err
    assert sorted(p.name for p in bag.iterdir()) == before
