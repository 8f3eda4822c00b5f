"""Message introspection: type lookup, message <-> data <-> YAML, field paths, CSV, no-arr."""

from __future__ import annotations

import math

import pytest
import yaml
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseWithCovariance
from hypothesis import given, settings
from hypothesis import strategies as st
from pronk_msgs.msg import ApexState, BodyState, GaitEvent, LegCommand, StiffnessEstimate
from shape_msgs.msg import SolidPrimitive
from std_msgs.msg import (
    ByteMultiArray,
    Float64MultiArray,
    Header,
    MultiArrayDimension,
    MultiArrayLayout,
)
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from pronk_ros.core.errors import PronkError
from pronk_ros.messages.introspection import (
    DataOptions,
    FieldIndexError,
    FieldPathError,
    MessageValueError,
    UnknownTypeError,
    csv_row,
    field_path,
    field_path_steps,
    message_class,
    message_from_data,
    message_to_data,
    message_type_name,
    parse_yaml_values,
    type_text,
    yaml_text,
)


def body_state() -> BodyState:
    message = BodyState(stride=4, y=1.25, z=0.375, pitch=-0.0625, y_dot=1.5, z_dot=-0.5,
                        pitch_rate=0.25, phase=BodyState.COMPRESSION,
                        leg_length=[0.5, 0.25, 0.125], hip_torque=[1.0, -2.0, 3.5],
                        leg_in_contact=[True, False, True])
    message.header.stamp = Time(sec=12, nanosec=500000000)
    message.header.frame_id = "world"
    return message


def samples() -> list:
    """One message of every project type and of std types with the other rosidl shapes."""
    apex = ApexState(stride=3, height=0.42, speed=1.1, pitch=0.01, pitch_rate=-0.2,
                     position=7.5)
    apex.header.stamp = Time(sec=2, nanosec=7)
    pose = PoseWithCovariance()
    pose.pose.position.x = 1.5
    pose.covariance = [float(i) / 7.0 for i in range(36)]  # fixed-size array
    layout = MultiArrayLayout(dim=[MultiArrayDimension(label="legs", size=3, stride=3)],
                              data_offset=1)  # a sequence of messages
    return [apex, body_state(),
            GaitEvent(kind=GaitEvent.FALL, stride=9, leg=-1, detail="fell_over"),
            LegCommand(stride=2, touchdown_angle=0.3, touchdown_length=0.2,
                       liftoff_length=0.21, predicted_height=math.nan, feasible=True),
            StiffnessEstimate(stride=5, stiffness=2600.0, accepted=False, reason="outlier"),
            pose, layout, ByteMultiArray(data=[b"\x00", b"\xff"])]


# -- type lookup ----------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["pronk_msgs/msg/ApexState", "pronk_msgs/ApexState",
                                  " pronk_msgs/msg/ApexState "])
def test_message_class_finds_a_type_by_name(name: str) -> None:
    assert message_class(name) is ApexState


@pytest.mark.parametrize("message_type", [ApexState, BodyState, GaitEvent, LegCommand,
                                          StiffnessEstimate, Header, PoseWithCovariance])
def test_type_name_round_trips_through_the_lookup(message_type: type) -> None:
    name = message_type_name(message_type)
    assert name.count("/msg/") == 1
    assert message_class(name) is message_type


@pytest.mark.parametrize(("name", "says"), [
    ("ApexState", "expected pkg/msg/Type"),
    ("pronk_msgs/srv/ApexState", "expected pkg/msg/Type"),
    ("no_such_package_xyz/msg/Thing", "no message package 'no_such_package_xyz'"),
    ("pronk_msgs/msg/ApexStat", "did you mean pronk_msgs/msg/ApexState"),
    ("pronk_msgs/msg/Nothing", "has no message 'Nothing'"),
])
def test_unknown_types_fail_with_a_clear_error(name: str, says: str) -> None:
    with pytest.raises(UnknownTypeError, match=says) as caught:
        message_class(name)
    assert isinstance(caught.value, PronkError) and isinstance(caught.value, LookupError)
    assert "\n" not in str(caught.value)


def test_type_text_spells_types_like_rosidl() -> None:
    spelled = {name: type_text(slot) for name, slot in
               zip(BodyState.get_fields_and_field_types(), BodyState.SLOT_TYPES, strict=True)}
    assert spelled == BodyState.get_fields_and_field_types()
    assert type_text(PoseWithCovariance.SLOT_TYPES[1]) == "double[36]"


# -- message <-> data -----------------------------------------------------------------------
def test_message_to_data_is_plain_nested_data_in_field_order() -> None:
    data = message_to_data(body_state())
    assert list(data) == list(BodyState.get_fields_and_field_types())
    assert data["header"] == {"stamp": {"sec": 12, "nanosec": 500000000},
                              "frame_id": "world"}
    assert data["leg_length"] == [0.5, 0.25, 0.125]
    assert data["leg_in_contact"] == [True, False, True]
    assert type(data["leg_length"]) is list and type(data["leg_length"][0]) is float
    assert data["phase"] == BodyState.COMPRESSION
    pose = message_to_data(samples()[5])
    assert type(pose["covariance"]) is list and len(pose["covariance"]) == 36
    assert type(pose["covariance"][1]) is float
    assert message_to_data(ByteMultiArray(data=[b"\x00", b"\xff"]))["data"] == [0, 255]


@pytest.mark.parametrize("message", samples(), ids=lambda m: type(m).__name__)
def test_message_data_message_round_trip(message) -> None:
    data = message_to_data(message)
    back = message_from_data(type(message), data)
    if isinstance(message, LegCommand):  # NaN != NaN: compare the rest, then the NaN
        assert math.isnan(back.predicted_height)
        back.predicted_height = message.predicted_height = 0.0
    assert back == message


@pytest.mark.parametrize("message", samples(), ids=lambda m: type(m).__name__)
def test_echoed_yaml_is_valid_pub_input(message) -> None:
    """What echo prints, pub (YAML -> message) reads back to the same message."""
    text = yaml_text(message_to_data(message))
    back = message_from_data(type(message), parse_yaml_values(text))
    assert yaml_text(message_to_data(back)) == text  # text, not ==: LegCommand holds a NaN


finite = st.floats(allow_nan=False, allow_infinity=False)


@settings(max_examples=60, deadline=None)
@given(z=finite, legs=st.lists(finite, max_size=6), contact=st.lists(st.booleans(), max_size=6),
       stride=st.integers(0, 2**32 - 1), sec=st.integers(-2**31, 2**31 - 1),
       frame=st.text(max_size=12))
def test_body_state_round_trips_through_yaml(z, legs, contact, stride, sec, frame) -> None:
    message = BodyState(stride=stride, z=z, leg_length=legs, leg_in_contact=contact)
    message.header.stamp.sec = sec
    message.header.frame_id = frame
    text = yaml_text(message_to_data(message))
    assert message_from_data(BodyState, yaml.safe_load(text)) == message


def test_yaml_text_looks_like_ros2_topic_echo() -> None:
    message = ApexState(stride=3, height=0.5, speed=1.25)
    message.header.frame_id = "world"
    assert yaml_text(message_to_data(message)) == (
        "header:\n  stamp:\n    sec: 0\n    nanosec: 0\n  frame_id: world\nstride: 3\n"
        "run_id: 0\nheight: 0.5\nspeed: 1.25\npitch: 0.0\npitch_rate: 0.0\nposition: 0.0")
    assert yaml_text(0.5) == "0.5"
    assert yaml_text("") == "''"
    assert yaml_text([1.0, 2.0]) == "- 1.0\n- 2.0"


# -- data -> message: what pub accepts ------------------------------------------------------
def test_message_from_data_fills_given_fields_and_defaults_the_rest() -> None:
    message = message_from_data(BodyState, {"stride": 2, "z": 1, "leg_length": [1, 0.5],
                                            "header": {"frame_id": "odom"}})
    assert message.stride == 2 and message.z == 1.0 and type(message.z) is float
    assert list(message.leg_length) == [1.0, 0.5]
    assert message.header.frame_id == "odom" and message.header.stamp.sec == 0
    assert message.y == 0.0 and list(message.hip_torque) == []
    assert message_from_data(ApexState, None) == ApexState()


def test_now_and_auto_take_the_given_clock() -> None:
    now_ns = 1_700_000_123_456_789_012
    header = message_from_data(ApexState, {"header": "auto"}, now_ns=now_ns).header
    assert (header.stamp.sec, header.stamp.nanosec) == (1_700_000_123, 456_789_012)
    stamp = message_from_data(Header, {"stamp": "now", "frame_id": "w"}, now_ns=now_ns).stamp
    assert (stamp.sec, stamp.nanosec) == (1_700_000_123, 456_789_012)
    with pytest.raises(MessageValueError, match="needs a clock"):
        message_from_data(Header, {"stamp": "now"})


@pytest.mark.parametrize(("data", "says"), [
    ({"hieght": 0.5}, r"no field 'hieght' \(fields: header, stride, run_id, height"),
    ({"height": "high"}, r"field 'height': expected a number \(double\), got 'high'"),
    ({"height": True}, "expected a number"),
    ({"stride": -1}, r"field 'stride': expected an integer in \[0, 4294967295\]"),
    ({"stride": 2**32}, "expected an integer"),
    ({"stride": 1.5}, "expected an integer"),
    ({"header": {"stamp": {"sec": "x"}}}, "field 'header.stamp.sec': expected an integer"),
    ({"header": {"frame_id": 5}}, "field 'header.frame_id': expected a string"),
    ({"header": 3}, "header: expected a mapping of field names"),
    ({"header": {"stamp": {"nanosecs": 1}}}, "builtin_interfaces/msg/Time has no field "
                                              "'header.stamp.nanosecs'"),
])
def test_bad_values_fail_naming_the_field(data, says: str) -> None:
    with pytest.raises(MessageValueError, match=says):
        message_from_data(ApexState, data)


@pytest.mark.parametrize(("message_type", "data", "says"), [
    (BodyState, {"leg_length": 0.5}, "field 'leg_length': expected a list"),
    (BodyState, {"leg_in_contact": [1]}, r"field 'leg_in_contact\[0\]': expected true or "
                                         "false"),
    (PoseWithCovariance, {"covariance": [0.0] * 35}, "expected 36 values for double"),
    (ByteMultiArray, {"data": [256]}, r"expected an integer in \[0, 255\] \(octet\)"),
    (MultiArrayLayout, {"dim": [{"size": -2}]}, r"field 'dim\[0\].size'"),
])
def test_bad_array_values_fail_naming_the_element(message_type, data, says: str) -> None:
    with pytest.raises(MessageValueError, match=says):
        message_from_data(message_type, data)


def test_parse_yaml_values() -> None:
    assert parse_yaml_values("{stride: 3, height: 0.5}") == {"stride": 3, "height": 0.5}
    assert parse_yaml_values("stride: 3\nheader: auto") == {"stride": 3, "header": "auto"}
    assert parse_yaml_values("") is None and parse_yaml_values("{}") == {}
    with pytest.raises(MessageValueError, match="must be a YAML mapping"):
        parse_yaml_values("[1, 2]")
    with pytest.raises(MessageValueError, match="invalid YAML") as caught:
        parse_yaml_values("{height: [1")
    assert "\n" not in str(caught.value)


# -- field paths, no-arr, CSV ---------------------------------------------------------------
def test_field_paths_select_nested_fields() -> None:
    message = body_state()
    assert field_path(BodyState, "z").data(message) == 0.375
    assert field_path(BodyState, "header.stamp.sec").data(message) == 12
    assert field_path(BodyState, "header.stamp").data(message) == {"sec": 12,
                                                                   "nanosec": 500000000}
    assert field_path(BodyState, "leg_length").data(message) == [0.5, 0.25, 0.125]
    assert type_text(field_path(BodyState, "header.stamp").slot) == "builtin_interfaces/Time"


@pytest.mark.parametrize(("text", "says"), [
    ("hieght", r"pronk_msgs/msg/BodyState has no field 'hieght' \(fields: header, stride"),
    ("header.stamp.secs", "builtin_interfaces/msg/Time has no field 'secs'"),
    ("z.value", "'z' is double, which has no fields"),
    ("leg_length.x", r"'leg_length' is sequence<double>, which has no fields \(index it: "
                     r"leg_length\[0\]\)"),
])
def test_bad_field_paths_fail_saying_where(text: str, says: str) -> None:
    with pytest.raises(FieldPathError, match=says):
        field_path(BodyState, text)


def multi_array() -> Float64MultiArray:
    """Per-leg data with a layout: a sequence of messages and an array.array of doubles."""
    layout = MultiArrayLayout(dim=[MultiArrayDimension(label="legs", size=3, stride=6),
                                   MultiArrayDimension(label="axes", size=2, stride=2)])
    return Float64MultiArray(layout=layout, data=[0.5, 1.5, 2.5, 3.5, 4.5, 5.5])


def covariance_pose() -> PoseWithCovariance:
    pose = PoseWithCovariance()
    pose.covariance = [float(i) for i in range(36)]  # a numpy array, as rclpy keeps double[36]
    return pose


@pytest.mark.parametrize(("text", "steps"), [
    ("z", ("z",)),
    ("header.stamp.sec", ("header", "stamp", "sec")),
    ("leg_length[0]", ("leg_length", 0)),
    ("leg_length[-1]", ("leg_length", -1)),
    ("leg_length[0:2]", ("leg_length", slice(0, 2))),
    ("leg_length[:2]", ("leg_length", slice(None, 2))),
    ("leg_length[-2:]", ("leg_length", slice(-2, None))),
    ("leg_length[::-1]", ("leg_length", slice(None, None, -1))),
    ("leg_length[1:3:2]", ("leg_length", slice(1, 3, 2))),
    ("layout.dim[1].label", ("layout", "dim", 1, "label")),
    ("a[0][1]", ("a", 0, 1)),  # well-spelled; the type decides whether it means anything
])
def test_field_path_steps_parse_names_indices_and_slices(text: str, steps: tuple) -> None:
    assert field_path_steps(text) == steps


@pytest.mark.parametrize(("text", "says"), [
    ("", "field '': expected a field name"),
    ("[0]", r"field '\[0\]': expected a field name at character 1 \('\[0\]'\)"),
    (".z", "expected a field name at character 1"),
    ("z.", r"field 'z.': expected .name, \[index\] or \[start:stop\] at character 2 \('.'\)"),
    ("a..b", "at character 2"),
    ("leg_length[", r"at character 11 \('\['\)"),
    ("leg_length[]", r"at character 11 \('\[\]'\)"),
    ("leg_length[a]", "at character 11"),
    ("leg_length[1.5]", "at character 11"),
    ("leg_length[ 0]", "at character 11"),
    ("leg_length[0", "at character 11"),
    ("leg_length]", "at character 11"),
    ("leg_length[0]x", r"at character 14 \('x'\)"),
    ("leg_length[1:2:3:4]", "at character 11"),
    ("leg_length.0", r"at character 11 \('.0'; an index is written \[0\]\)"),
    ("leg_length[1:2:0]", "a slice step cannot be zero"),
    ("1z", "expected a field name at character 1"),
])
def test_malformed_field_paths_fail_saying_where(text: str, says: str) -> None:
    with pytest.raises(FieldPathError, match=says) as caught:
        field_path_steps(text)
    assert "\n" not in str(caught.value)
    with pytest.raises(FieldPathError, match=says):
        field_path(BodyState, text)


@pytest.mark.parametrize(("message", "text", "data", "slot"), [
    # Unbounded sequences: array.array (float64[]) and list (bool[]), as rclpy holds them.
    (body_state(), "leg_length[0]", 0.5, "double"),
    (body_state(), "leg_length[2]", 0.125, "double"),
    (body_state(), "leg_length[-1]", 0.125, "double"),
    (body_state(), "leg_length[-3]", 0.5, "double"),
    (body_state(), "hip_torque[1]", -2.0, "double"),
    (body_state(), "leg_in_contact[1]", False, "boolean"),
    (body_state(), "leg_in_contact[-1]", True, "boolean"),
    (body_state(), "leg_length[0:2]", [0.5, 0.25], "sequence<double>"),
    (body_state(), "leg_length[1:]", [0.25, 0.125], "sequence<double>"),
    (body_state(), "leg_length[-2:]", [0.25, 0.125], "sequence<double>"),
    (body_state(), "leg_length[::-1]", [0.125, 0.25, 0.5], "sequence<double>"),
    (body_state(), "leg_length[::2]", [0.5, 0.125], "sequence<double>"),
    (body_state(), "leg_length[1:99]", [0.25, 0.125], "sequence<double>"),  # clipped
    (body_state(), "leg_length[5:9]", [], "sequence<double>"),
    (body_state(), "leg_in_contact[0:2]", [True, False], "sequence<boolean>"),
    # A fixed array: numpy.
    (covariance_pose(), "covariance[0]", 0.0, "double"),
    (covariance_pose(), "covariance[35]", 35.0, "double"),
    (covariance_pose(), "covariance[-36]", 0.0, "double"),
    (covariance_pose(), "covariance[-1]", 35.0, "double"),
    (covariance_pose(), "covariance[30:33]", [30.0, 31.0, 32.0], "sequence<double>"),
    # Nested: a sequence of messages, then a field of one element.
    (multi_array(), "layout.dim[1].label", "axes", "string"),
    (multi_array(), "layout.dim[-1].size", 2, "uint32"),
    (multi_array(), "layout.dim[0]", {"label": "legs", "size": 3, "stride": 6},
     "std_msgs/MultiArrayDimension"),
    (multi_array(), "layout.dim[1:]", [{"label": "axes", "size": 2, "stride": 2}],
     "sequence<std_msgs/MultiArrayDimension>"),
    (multi_array(), "data[-1]", 5.5, "double"),
    # A bounded sequence (array.array) and octets (a list of bytes).
    (SolidPrimitive(dimensions=[1.0, 2.0]), "dimensions[-1]", 2.0, "double"),
    (ByteMultiArray(data=[b"\x00", b"\xff"]), "data[1]", 255, "octet"),
    (ByteMultiArray(data=[b"\x00", b"\xff"]), "data[0:2]", [0, 255], "sequence<octet>"),
], ids=lambda v: v if isinstance(v, str) else None)
def test_indices_and_slices_select_elements(message, text: str, data, slot: str) -> None:
    selected = field_path(type(message), text)
    value = selected.data(message)
    assert value == data and type(value) is type(data)  # plain data: no numpy scalars
    if isinstance(value, list) and value:
        assert type(value[0]) is type(data[0])
    assert type_text(selected.slot) == slot


@pytest.mark.parametrize(("message_type", "text", "says"), [
    (BodyState, "z[0]", "'z' is double, not an array or sequence, so it cannot be indexed"),
    (BodyState, "stride[-1]", "'stride' is uint32, not an array or sequence"),
    (BodyState, "header[0]", "'header' is std_msgs/Header, not an array or sequence"),
    (BodyState, "header.frame_id[0]", "'header.frame_id' is string, not an array or sequence"),
    (BodyState, "z[0:2]", "'z' is double, not an array or sequence"),
    (BodyState, "leg_length[0][0]", r"'leg_length\[0\]' is double, not an array or sequence"),
    (BodyState, "leg_length[0].x", r"'leg_length\[0\]' is double, which has no fields"),
    (BodyState, "leg_length[0:2][0]", r"a slice ends the path \('leg_length\[0:2\]' selects "
                                      "several values"),
    (MultiArrayLayout, "dim[0:2].size", "a slice ends the path"),
    (MultiArrayLayout, "dim[0].width", "std_msgs/msg/MultiArrayDimension has no field 'width'"),
    (BodyState, "hieght[0]", "pronk_msgs/msg/BodyState has no field 'hieght'"),
    # Indices that no message of the type can hold: a fixed array's size, a bound.
    (PoseWithCovariance, "covariance[36]", r"index 36 is out of range: 'covariance' is "
                                           r"double\[36\] \(indices -36 to 35\)"),
    (PoseWithCovariance, "covariance[-37]", "index -37 is out of range"),
    (SolidPrimitive, "dimensions[3]", "index 3 is out of range: 'dimensions' is "
                                      "sequence<double, 3>, which holds at most 3 values"),
    (SolidPrimitive, "dimensions[-4]", "index -4 is out of range"),
])
def test_bad_indices_fail_against_the_type(message_type: type, text: str, says: str) -> None:
    with pytest.raises(FieldPathError, match=says) as caught:
        field_path(message_type, text)
    assert str(caught.value).startswith(f"field {text!r}: ") and "\n" not in str(caught.value)


@pytest.mark.parametrize(("message", "text", "says"), [
    (body_state(), "leg_length[3]", "index 3 is out of range: 'leg_length' has 3 values"),
    (body_state(), "leg_length[-4]", "index -4 is out of range: 'leg_length' has 3 values"),
    (BodyState(leg_length=[0.5]), "leg_length[1]", "'leg_length' has 1 value$"),
    (BodyState(), "leg_in_contact[0]", "'leg_in_contact' has 0 values"),
    (multi_array(), "layout.dim[2].label", "index 2 is out of range: 'layout.dim' has 2"),
    (SolidPrimitive(dimensions=[1.0]), "dimensions[2]", "'dimensions' has 1 value"),
])
def test_an_index_past_a_messages_sequence_is_a_field_index_error(message, text: str,
                                                                   says: str) -> None:
    selected = field_path(type(message), text)  # the type allows it
    with pytest.raises(FieldIndexError, match=says) as caught:
        selected.data(message)
    assert str(caught.value).startswith(f"field {text!r}: ")
    assert isinstance(caught.value, PronkError) and isinstance(caught.value, IndexError)


def test_no_arr_replaces_slices_but_not_elements() -> None:
    options = DataOptions(no_arr=True)
    message = body_state()
    assert field_path(BodyState, "leg_length[0:2]").data(message, options) == \
        "<sequence type: double, length: 2>"
    assert field_path(BodyState, "leg_length[-1]").data(message, options) == 0.125
    assert field_path(PoseWithCovariance, "covariance[1:4]").data(covariance_pose(), options) \
        == "<sequence type: double, length: 3>"
    assert field_path(PoseWithCovariance, "covariance[7]").data(covariance_pose(), options) \
        == 7.0
    # An element that is a message keeps --no-arr for the arrays inside it.
    trajectory = JointTrajectory(points=[JointTrajectoryPoint(positions=[0.1, 0.2]),
                                         JointTrajectoryPoint(positions=[0.3, 0.4, 0.5])])
    assert field_path(JointTrajectory, "points[1]").data(trajectory, options)["positions"] == \
        "<sequence type: double, length: 3>"
    assert field_path(JointTrajectory, "points[1].positions[-1]").data(trajectory, options) \
        == 0.5
    assert field_path(JointTrajectory, "points[-2].positions[0:1]").data(trajectory) == [0.1]


def test_no_arr_and_no_str_replace_values_by_placeholders() -> None:
    options = DataOptions(no_arr=True, no_str=True)
    data = message_to_data(body_state(), options)
    assert data["leg_length"] == "<sequence type: double, length: 3>"
    assert data["leg_in_contact"] == "<sequence type: boolean, length: 3>"
    assert data["header"]["frame_id"] == "<string length: 5>"
    assert data["z"] == 0.375
    pose = message_to_data(samples()[5], DataOptions(no_arr=True))
    assert pose["covariance"] == "<array type: double[36]>"
    assert field_path(BodyState, "hip_torque").data(body_state(), options) == \
        "<sequence type: double, length: 3>"
    assert message_to_data(body_state(), DataOptions(no_arr=True))["header"]["frame_id"] == \
        "world"


def test_csv_rows_flatten_nested_fields_and_arrays_in_order() -> None:
    assert csv_row([message_to_data(body_state())]) == (
        "12,500000000,world,4,1.25,0.375,-0.0625,1.5,-0.5,0.25,1,"
        "0.5,0.25,0.125,1.0,-2.0,3.5,True,False,True")
    assert csv_row([3, [0.5, 0.25], "a,b"]) == '3,0.5,0.25,"a,b"'
    no_arr = message_to_data(body_state(), DataOptions(no_arr=True))
    assert csv_row([no_arr]).endswith(',1,"<sequence type: double, length: 3>",'
                                      '"<sequence type: double, length: 3>",'
                                      '"<sequence type: boolean, length: 3>"')
