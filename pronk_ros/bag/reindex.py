"""Rebuild a bag's `metadata.yaml` from its storage files (like `ros2 bag reindex`).

Only `metadata.yaml` is written; the `.mcap` files (all of them, in split order) are only read,
from their summary sections. A file without a valid summary and footer (its writer was killed)
is refused with a pointer to `pronk bag recover`, which rebuilds such files. Counts, times,
topics, schemas' types, offered QoS and type hashes come from the files; a type hash or QoS
missing from a file's channels (rosbags writes no hash there), the custom data and the ROS
distro come from the files' last `rosbag2` record, else from the old `metadata.yaml`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from pronk_ros.bag.errors import BagError, BagFormatError, BagNotFoundError
from pronk_ros.bag.metadata import (
    METADATA_FILENAME,
    BagMetadata,
    read_metadata_file,
    write_metadata_file,
)
from pronk_ros.bag.reader import (
    FileSummary,
    bag_metadata_of,
    read_bag_summary,
    read_file_summary,
    storage_files,
)


@dataclass(frozen=True)
class ReindexResult:
    """The rebuilt metadata and what the old `metadata.yaml` was."""

    path: Path
    metadata: BagMetadata
    #: "missing", "unreadable", "stale" or "current".
    previous: str
    #: Why the old file was unreadable, or how it differed.
    detail: str = ""

    def account(self) -> str:
        """One line: what the bag holds now and what the old metadata.yaml was."""
        m = self.metadata
        files = len(m.files)
        head = (f"{self.path}: {m.message_count} messages on "
                f"{len(m.topics_with_message_count)} topics in {files} "
                f"file{'s' if files != 1 else ''}, {m.duration_ns / 1e9:.3f} s")
        if self.previous == "current":
            return f"{head}; {METADATA_FILENAME} was already up to date"
        why = f" ({self.detail})" if self.detail else ""
        return f"{head}; {METADATA_FILENAME} rebuilt (it was {self.previous}{why})"


def _file_summaries(bag_dir: Path) -> tuple[FileSummary, ...]:
    if not bag_dir.is_dir():
        what = "is not a bag directory" if bag_dir.exists() else "does not exist"
        raise BagNotFoundError(f"{bag_dir} {what}")
    paths = storage_files(bag_dir)
    if not paths:
        raise BagNotFoundError(f"{bag_dir} holds no .mcap storage files")
    try:
        return tuple(read_file_summary(p) for p in paths)
    except BagFormatError as exc:
        hint = "" if "pronk bag recover" in str(exc) else (
            "; reindex only rewrites metadata.yaml, `pronk bag recover` rebuilds damaged files")
        raise BagFormatError(f"cannot reindex {bag_dir}: {exc}{hint}") from None


def _differences(old: BagMetadata, new: BagMetadata) -> str:
    said = []
    if old.message_count != new.message_count:
        said.append(f"{old.message_count} messages")
    if old.relative_file_paths != new.relative_file_paths:
        said.append(f"files {', '.join(old.relative_file_paths) or '(none)'}")
    old_topics = {t.topic_metadata.name: t for t in old.topics_with_message_count}
    new_topics = {t.topic_metadata.name: t for t in new.topics_with_message_count}
    if set(old_topics) != set(new_topics):
        said.append(f"{len(old_topics)} topics")
    elif old_topics != new_topics:
        said.append("other topic counts or descriptions")
    if (old.starting_time_ns, old.duration_ns) != (new.starting_time_ns, new.duration_ns):
        said.append(f"{old.duration_ns / 1e9:.3f} s")
    return "it said " + ", ".join(said) if said else "other fields differed"


def reindex_bag(bag_dir: Path) -> ReindexResult:
    """Write `<bag_dir>/metadata.yaml` anew from the bag's storage files; read it back."""
    bag_dir = Path(bag_dir)
    files = _file_summaries(bag_dir)
    old: BagMetadata | None = None
    try:
        old = read_metadata_file(bag_dir)
        previous, detail = "stale", ""
    except BagNotFoundError:
        previous, detail = "missing", ""
    except BagFormatError as exc:
        previous, detail = "unreadable", str(exc)
    metadata = bag_metadata_of(files, old)
    if old is not None and old.to_dict() == metadata.to_dict():
        return ReindexResult(bag_dir, metadata, "current")
    if old is not None:
        detail = _differences(old, metadata)
    write_metadata_file(bag_dir, metadata)
    check = read_bag_summary(bag_dir)
    if check.warnings or check.message_count != metadata.message_count:
        raise BagError(f"{bag_dir}: the rebuilt {METADATA_FILENAME} does not read back: "
                       f"{'; '.join(check.warnings) or check.message_count}")
    return ReindexResult(bag_dir, metadata, previous, detail)
