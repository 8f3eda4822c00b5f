"""Schema text and type hashes: rosbag2's exact concatenation rules, checked by two parsers."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
from mcap_ros2._dynamic import generate_dynamic
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from pronk_ros.bag.errors import DefinitionNotFoundError
from pronk_ros.bag.schema import message_definition, package_share_directory, type_hash

SEP = "=" * 80 + "\n"


def _package(prefix: Path, package: str, files: dict[str, str]) -> None:
    """An installed package under an ament prefix: index marker plus share files."""
    marker = prefix / "share" / "ament_index" / "resource_index" / "packages" / package
    marker.parent.mkdir(parents=True, exist_ok=True)
    marker.write_text("")
    for relative, text in files.items():
        path = prefix / "share" / package / relative
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)


@pytest.fixture
def prefix(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(tmp_path))
    return tmp_path


def test_rosbag2_reference_example(prefix: Path) -> None:
    # The expected text of rosbag2's own test (test_local_message_definition_source, jazzy).
    _package(prefix, "rosbag2_test_msgdefs", {
        "msg/ComplexMsg.msg": "rosbag2_test_msgdefs/BasicMsg b\n",
        "msg/BasicMsg.msg": "float32 c\n",
    })
    definition = message_definition("rosbag2_test_msgdefs/msg/ComplexMsg")
    assert definition.encoding == "ros2msg"
    assert definition.text == ("rosbag2_test_msgdefs/BasicMsg b\n\n" + SEP
                               + "MSG: rosbag2_test_msgdefs/BasicMsg\nfloat32 c\n")


def test_sorted_depth_first_each_once_names_as_written(prefix: Path) -> None:
    outer = ("# Outer: comments, blank lines and constants stay verbatim\n\n"
             "pkg_b/Leaf[] leaves  # a qualified array\n"
             "Inner[3] inners\n"
             "string<=5 bounded\n"
             "int32 LIMIT=3\n"
             "  Inner indented_again\n")
    inner = "pkg_b/Leaf leaf\nfloat32 c\n"
    leaf = "uint8 v\n"
    _package(prefix, "pkg_a", {"msg/Outer.msg": outer, "msg/Inner.msg": inner})
    _package(prefix, "pkg_b", {"msg/Leaf.msg": leaf})
    text = message_definition("pkg_a/msg/Outer").text
    # Dependencies of Outer sorted: pkg_a/Inner (unqualified, gets the current package) before
    # pkg_b/Leaf; Inner's own dependency pkg_b/Leaf comes depth-first right after it, and is
    # not repeated for Outer.
    assert text == (outer + "\n" + SEP + "MSG: pkg_a/Inner\n" + inner
                    + "\n" + SEP + "MSG: pkg_b/Leaf\n" + leaf)


def test_falls_back_to_idl_when_a_msg_file_is_missing(prefix: Path) -> None:
    root_idl = ('#include "pkg_c/msg/Basic.idl"\n\nmodule pkg_c { module msg {\n'
                "  struct Root { pkg_c::msg::Basic a; };\n}; };\n")
    basic_idl = "module pkg_c { module msg { struct Basic { float x; }; }; };\n"
    _package(prefix, "pkg_c", {"msg/Root.msg": "Basic a\n", "msg/Root.idl": root_idl,
                               "msg/Basic.idl": basic_idl})
    definition = message_definition("pkg_c/msg/Root")
    assert definition.encoding == "ros2idl"
    assert definition.text == (SEP + "IDL: pkg_c/msg/Root\n" + root_idl + "\n"
                               + SEP + "IDL: pkg_c/msg/Basic\n" + basic_idl)


def test_unknown_types_raise(prefix: Path) -> None:
    with pytest.raises(DefinitionNotFoundError, match="not installed"):
        message_definition("no_such_pkg/msg/Thing")
    with pytest.raises(DefinitionNotFoundError, match="not understood"):
        message_definition("not a type")
    with pytest.raises(DefinitionNotFoundError):
        type_hash("std_msgs/msg/NoSuchType")


def _share_text(type_name: str) -> str:
    package, _, name = type_name.split("/")
    return (Path(sys.prefix) / "share" / package / "msg" / f"{name}.msg").read_text()


def test_installed_pose_stamped_matches_rosbag2_order() -> None:
    text = message_definition("geometry_msgs/msg/PoseStamped").text
    # PoseStamped: {std_msgs/Header, geometry_msgs/Pose} sorted; Pose -> Point, Quaternion;
    # Header -> builtin_interfaces/Time. Names exactly as the fields spell them.
    expected = _share_text("geometry_msgs/msg/PoseStamped")
    for written, full in [("geometry_msgs/Pose", "geometry_msgs/msg/Pose"),
                          ("geometry_msgs/Point", "geometry_msgs/msg/Point"),
                          ("geometry_msgs/Quaternion", "geometry_msgs/msg/Quaternion"),
                          ("std_msgs/Header", "std_msgs/msg/Header"),
                          ("builtin_interfaces/Time", "builtin_interfaces/msg/Time")]:
        expected += "\n" + SEP + f"MSG: {written}\n" + _share_text(full)
    assert text == expected


@pytest.mark.parametrize("type_name", [
    "std_msgs/msg/Header",
    "geometry_msgs/msg/PoseStamped",
    "diagnostic_msgs/msg/DiagnosticArray",
    "rosgraph_msgs/msg/Clock",
])
def test_independent_parsers_accept_the_schema(type_name: str) -> None:
    definition = message_definition(type_name)
    assert definition.encoding == "ros2msg"
    types = get_types_from_msg(definition.text, type_name)
    store = get_typestore(Stores.EMPTY)
    store.register(types)
    # rosbags rebuilds the RIHS01 hash from the parsed definitions: it must equal the
    # installed type's hash (AnyReader performs this same check on every bag).
    assert store.hash_rihs01(type_name) == type_hash(type_name)
    assert type_name in generate_dynamic(type_name, definition.text)


def test_share_directory_without_ament_prefix_path(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    assert package_share_directory("std_msgs") == Path(sys.prefix) / "share" / "std_msgs"
    assert type_hash("std_msgs/msg/Header").startswith("RIHS01_")
