"""Complete message definitions (MCAP schema data) and type hashes of installed message types.

The schema text follows rosbag2's `LocalMessageDefinitionSource` (jazzy): the root `.msg` file
verbatim, then for each dependency in sorted order, depth-first, each once,
`"\\n" + "=" * 80 + "\\nMSG: " + <type as written in the field> + "\\n" + <its .msg text>`.
Dependencies are the first word of every line that is not a primitive; a name without a package
gets the package of the file it appears in. If any `.msg` file of the tree is missing, the whole
definition falls back to `.idl` files (encoding `ros2idl`, every section delimited, the root
included). Files are found through the ament index (`AMENT_PREFIX_PATH`), else `sys.prefix/share`.
"""

from __future__ import annotations

import json
import os
import re
import sys
from dataclasses import dataclass
from pathlib import Path

from pronk_ros.bag.errors import DefinitionNotFoundError

#: `pkg/msg/Type` (or another interface namespace); the only spelling a bag topic type may have.
_NAME = r"[a-zA-Z][a-zA-Z0-9_]*"
TYPE_NAME_PATTERN = re.compile(rf"{_NAME}/{_NAME}/{_NAME}")

_SEPARATOR = "=" * 80 + "\n"
_MAX_DEPTH = 50
_PRIMITIVES = frozenset({"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16",
                         "uint16", "int32", "uint32", "int64", "uint64", "string"})
# The first word of a line, optionally followed by an array suffix, then whitespace. `^` only
# matches at the start of the text (no MULTILINE), exactly like std::regex's ECMAScript default.
_MSG_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_IDL_INCLUDE = re.compile(r"(?:^|\n)#include\s+(?:\"|<)([a-zA-Z0-9_/]+)\.idl(?:\"|>)")
_SHORT_NAME = re.compile(rf"({_NAME})/({_NAME})")
_LONG_NAME = re.compile(rf"({_NAME})/({_NAME})/({_NAME})")


@dataclass(frozen=True)
class MessageDefinition:
    """Schema `encoding` (`ros2msg` or `ros2idl`) and the complete definition `text`."""

    encoding: str
    text: str


def package_share_directory(package: str) -> Path:
    """The `share/<package>` directory of an installed ROS package."""
    if os.environ.get("AMENT_PREFIX_PATH"):
        from ament_index_python.packages import (
            PackageNotFoundError,
            get_package_share_directory,
        )

        try:
            return Path(get_package_share_directory(package))
        except PackageNotFoundError:
            pass
    fallback = Path(sys.prefix) / "share" / package
    if fallback.is_dir():
        return fallback
    raise DefinitionNotFoundError(f"package {package!r} is not installed (searched the ament "
                                  f"index and {fallback.parent})")


def _interface_file(type_name: str, extension: str) -> Path:
    """`share/<pkg>/<ns>/<Type><extension>` for `pkg/Type` (namespace msg) or `pkg/ns/Type`."""
    if match := _SHORT_NAME.fullmatch(type_name):
        package, namespace, name = match[1], "msg", match[2]
    elif match := _LONG_NAME.fullmatch(type_name):
        package, namespace, name = match[1], match[2], match[3]
    else:
        raise DefinitionNotFoundError(f"message type name {type_name!r} is not understood")
    path = package_share_directory(package) / namespace / f"{name}{extension}"
    if not path.is_file():
        raise DefinitionNotFoundError(f"no {extension} definition of {type_name!r} ({path})")
    return path


def _msg_dependencies(text: str, package: str) -> list[str]:
    found = set()
    for match in _MSG_FIELD_TYPE.finditer(text):
        name = match[1]
        if name in _PRIMITIVES:
            continue
        found.add(name if "/" in name else f"{package}/{name}")
    return sorted(found)


def _idl_dependencies(text: str) -> list[str]:
    return sorted({match[1] for match in _IDL_INCLUDE.finditer(text)})


def _full_text(root: str, extension: str, marker: str) -> str:
    seen: set[str] = set()

    def append(type_name: str, depth: int) -> str:
        if depth <= 0:
            raise DefinitionNotFoundError(f"definition of {root!r} nests deeper than {_MAX_DEPTH}")
        text = _interface_file(type_name, extension).read_text(encoding="utf-8")
        if extension == ".msg":
            dependencies = _msg_dependencies(text, type_name.split("/", 1)[0])
        else:
            dependencies = _idl_dependencies(text)
        parts = [text]
        for dependency in dependencies:
            if dependency not in seen:
                seen.add(dependency)
                parts.append(f"\n{_SEPARATOR}{marker}: {dependency}\n")
                parts.append(append(dependency, depth - 1))
        return "".join(parts)

    return append(root, _MAX_DEPTH)


def message_definition(type_name: str) -> MessageDefinition:
    """The complete definition rosbag2 would store as the MCAP schema of `type_name`.

    Raises DefinitionNotFoundError if neither the `.msg` nor the `.idl` files of the type and
    all its dependencies are installed.
    """
    try:
        return MessageDefinition("ros2msg", _full_text(type_name, ".msg", "MSG"))
    except DefinitionNotFoundError as msg_error:
        try:
            idl = _full_text(type_name, ".idl", "IDL")
        except DefinitionNotFoundError:
            raise msg_error from None
        return MessageDefinition("ros2idl", f"{_SEPARATOR}IDL: {type_name}\n{idl}")


def type_hash(type_name: str) -> str:
    """The `RIHS01_...` hash of an installed type, read from its `share/<pkg>/msg/<Type>.json`."""
    path = _interface_file(type_name, ".json")
    try:
        hashes = json.loads(path.read_text(encoding="utf-8"))["type_hashes"]
        found: str = next(x["hash_string"] for x in hashes if x["type_name"] == type_name)
        return found
    except (ValueError, KeyError, TypeError, StopIteration):
        raise DefinitionNotFoundError(f"{path} holds no type hash of {type_name!r}") from None
