"""No tool writes into its input: an output path among an input bag's own files is refused.

A bag is its directory's top level (metadata.yaml and the storage files, which every reader
globs there) or a bare `.mcap` file; a `.mcap` file inside a directory with a metadata.yaml
belongs to that bag. An output file is refused when it lies at the bag directory's top level or
is (after symlinks and hard links) one of the bag's files; an output directory when it is the bag
or holds it. Subdirectories of a bag (the figures `pronk bag analyze --figures BAG/figures`
draws, a converted copy) are never read as the bag and stay allowed.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path

from pronk_ros.bag.errors import BagOutputError
from pronk_ros.bag.metadata import METADATA_FILENAME


def bag_root(path: Path) -> Path:
    """The directory or file that makes up the bag ``path`` names (resolved)."""
    path = Path(path).expanduser().resolve()
    if path.is_file() and (path.parent / METADATA_FILENAME).is_file():
        return path.parent
    return path


def _resolved(path: Path) -> Path:
    path = Path(path).expanduser()
    return path.parent.resolve() / path.name if not path.exists() else path.resolve()


def refuse_output_in_bag(inputs: Path | Iterable[Path], output: Path, *,
                         directory: bool = False) -> None:
    """Raise BagOutputError if writing ``output`` (a file, or a directory if ``directory``)
    could change one of the ``inputs`` bags."""
    target = _resolved(Path(output))
    for source in [inputs] if isinstance(inputs, (str, os.PathLike)) else inputs:
        root = bag_root(Path(source))
        if directory:
            clash = root == target or root.is_relative_to(target)
        else:
            files = [root] if root.is_file() else [p for p in root.glob("*") if p.is_file()]
            clash = (root.is_dir() and target.parent == root) or target == root or (
                target.is_file() and any(os.path.samefile(target, f) for f in files))
        if clash:
            raise BagOutputError(f"output {output} would write into the input bag {source}; "
                                 f"choose a path outside it")
