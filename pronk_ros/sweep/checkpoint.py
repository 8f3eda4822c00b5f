"""The results of a sweep's finished tasks on disk, so that an interrupted sweep resumes.

A sweep is identified by a fingerprint of its task function and its tasks: the same command
finds its own results again, a changed sweep (other sizes, scenario, code path) never reuses
another's. Each finished chunk is one pickle of ``{task index: result}``, written to a
temporary name and renamed, so a Ctrl-C or a killed process never leaves half a file. The store
is removed when the sweep completes.
"""

from __future__ import annotations

import hashlib
import os
import pickle
import shutil
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any


def sweep_fingerprint(function: Callable[[Any], Any], tasks: Sequence[Any]) -> str:
    """A hex digest naming the task function and every task (their pickles)."""
    digest = hashlib.sha256(f"{function.__module__}.{function.__qualname__}".encode())
    for task in tasks:
        digest.update(pickle.dumps(task, protocol=5))
    return digest.hexdigest()


class ChunkStore:
    """Finished tasks of one sweep under ``directory/<fingerprint>/``."""

    def __init__(self, directory: Path, fingerprint: str) -> None:
        self.directory = Path(directory) / fingerprint[:20]

    def load(self) -> dict[int, Any]:
        """Every stored task result by task index (empty when nothing is stored)."""
        done: dict[int, Any] = {}
        for path in sorted(self.directory.glob("chunk-*.pkl")):
            with path.open("rb") as stream:
                done.update(pickle.load(stream))
        return done

    def save(self, results: dict[int, Any]) -> None:
        """Store the results of one finished chunk."""
        self.directory.mkdir(parents=True, exist_ok=True)
        first = min(results)
        path = self.directory / f"chunk-{first:07d}.pkl"
        temporary = path.with_suffix(".tmp")
        with temporary.open("wb") as stream:
            pickle.dump(results, stream, protocol=5)
        os.replace(temporary, path)

    def clear(self) -> None:
        """Remove this sweep's store, and its parent directory when that is left empty."""
        shutil.rmtree(self.directory, ignore_errors=True)
        try:
            self.directory.parent.rmdir()
        except OSError:
            pass
