"""Errors of the bag library: each is a PronkError that also derives from the matching builtin."""

from __future__ import annotations

from pronk_ros.errors import PronkError


class BagError(PronkError):
    """Base of every error the bag library raises on purpose."""


class BagNotFoundError(BagError, FileNotFoundError):
    """A bag directory, a storage file it lists, or its metadata.yaml is missing."""


class BagExistsError(BagError, FileExistsError):
    """The output path of a new bag (or of a recovered file) already exists."""


class BagFormatError(BagError, ValueError):
    """A storage file or metadata.yaml is truncated, corrupt or not in the rosbag2 convention."""


class DefinitionNotFoundError(BagError, LookupError):
    """No installed `.msg`/`.idl`/`.json` file describes a message type."""


class UnknownTopicError(BagError, KeyError):
    """A message was written to a topic that was never added to the bag."""

    def __str__(self) -> str:
        # KeyError.__str__ would quote the message.
        return str(self.args[0]) if self.args else ""


class BagOutputError(BagError, ValueError):
    """An output path would overwrite or land among the files of an input bag."""
