"""The robot in a recorded run: markers and TF in the bag, stamped and posed as the body state.

A lockstep run records each stride in one BodyStateBatch, one MarkerArray and one TFMessage:
instant i of the stride is sample i of the batch, the i-th group of markers (each starting at
the body marker) and the i-th transform."""

from __future__ import annotations

import math
from collections import defaultdict
from pathlib import Path
from types import SimpleNamespace

import pytest

from pronk_ros.core.robot_geometry import CONE_TOLERANCE, FRICTION, ToeState
from pronk_ros.core.scenario import load_scenario
from pronk_ros.messages.conversions import body_samples_from_batch
from pronk_ros.ros import topics
from pronk_ros.ros.robot_markers import (
    BODY,
    FORCES,
    LEGS,
    TOE_COLOURS,
    TOES,
    hip_frame,
    pitch_of,
)
from tests.bag.bag_samples import read_anyreader
from tests.conftest import RECORDED_SCENARIO, SLIMPOD_STRIDES
from tests.harness import launch_with_bag


def stamp_ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def recorded(bag: Path) -> dict[str, list]:
    messages: dict[str, list] = defaultdict(list)
    for decoded in read_anyreader(bag):
        messages[decoded.topic].append(decoded.message)
    return messages


def samples_of(batch) -> list[SimpleNamespace]:
    """The samples of a recorded BodyStateBatch (as rosbags decoded it), one per sample."""
    samples = body_samples_from_batch(batch)
    return [SimpleNamespace(stamp=stamp, y=samples.y[i], z=samples.z[i],
                            pitch=samples.pitch[i], leg_length=samples.leg_length[i].tolist(),
                            leg_in_contact=samples.leg_in_contact[i].tolist())
            for i, stamp in enumerate(batch.stamps)]


def instants_of(array, legs: int) -> list[list]:
    """A stride's MarkerArray cut into its instants: the body, the ground, per leg three."""
    size = 2 + 3 * legs
    assert len(array.markers) % size == 0
    markers = list(array.markers)
    instants = [markers[i:i + size] for i in range(0, len(markers), size)]
    assert all(instant[0].ns == BODY for instant in instants)
    return instants


def contact_by_events(events: list, legs: int, at_ns: int) -> list[bool]:
    """Each toe's contact at ``at_ns`` by the last per-leg touchdown/lift-off before it."""
    contact = [False] * legs
    for event in sorted(events, key=lambda e: stamp_ns(e.header.stamp)):
        if stamp_ns(event.header.stamp) > at_ns or event.leg < 0:
            continue
        if event.kind in (event.TOUCHDOWN, event.LIFTOFF):
            contact[event.leg] = event.kind == event.TOUCHDOWN
    return contact


def colour_state(marker) -> ToeState:
    rgba = (marker.color.r, marker.color.g, marker.color.b, marker.color.a)
    (state,) = [s for s, c in TOE_COLOURS.items() if all(abs(a - b) < 1e-6
                                                         for a, b in zip(c, rgba, strict=True))]
    return state


@pytest.mark.ros
def test_a_recorded_run_shows_the_robot_where_the_body_state_puts_it(slimpod_run_bag) -> None:
    messages = recorded(slimpod_run_bag)
    batches, arrays, tfs = (messages[topics.BODY_STATE_BATCH], messages[topics.ROBOT_MARKERS],
                            messages[topics.TF])
    events = [event for batch in messages[topics.GAIT_EVENT_BATCH] for event in batch.events]
    # One of each per stride; lockstep publishes no message per sample.
    assert len(batches) == len(arrays) == len(tfs) == SLIMPOD_STRIDES
    assert topics.BODY_STATE not in messages and topics.GAIT_EVENT not in messages
    bodies = [body for batch in batches for body in samples_of(batch)]
    instants = [instant for array in arrays for instant in instants_of(array, 3)]
    transforms = [transform for tf in tfs for transform in tf.transforms]
    assert len(bodies) > 50 and len(instants) == len(transforms) == len(bodies)
    hip_offsets = load_scenario(RECORDED_SCENARIO).slimpod_params().hip_offsets
    (static,) = messages[topics.TF_STATIC]
    assert [(t.header.frame_id, t.child_frame_id, t.transform.translation.x)
            for t in static.transforms] == [("body", hip_frame(i), d)
                                            for i, d in enumerate(hip_offsets)]
    states_seen = set()
    for body, instant, transform in zip(bodies, instants, transforms, strict=True):
        when = stamp_ns(body.stamp)
        assert when < 60 * 10**9  # simulated time, not the wall clock
        assert {stamp_ns(m.header.stamp) for m in instant} == {when}
        assert stamp_ns(transform.header.stamp) == when
        assert (transform.header.frame_id, transform.child_frame_id) == ("world", "body")
        t = transform.transform
        assert (t.translation.x, t.translation.y, t.translation.z) == (body.y, 0.0, body.z)
        assert pitch_of(t.rotation) == pytest.approx(body.pitch, abs=1e-12)
        by_ns = {(m.ns, m.id): m for m in instant}
        box = by_ns[(BODY, 0)].pose
        assert (box.position.x, box.position.y, box.position.z) == (body.y, 0.0, body.z)
        assert pitch_of(box.orientation) == pytest.approx(body.pitch, abs=1e-12)
        contact = contact_by_events(events, 3, when)
        assert list(body.leg_in_contact) == contact
        for leg in range(3):
            state = colour_state(by_ns[(TOES, leg)])
            states_seen.add(state)
            assert (state != ToeState.FLIGHT) == contact[leg]
            hip, toe = by_ns[(LEGS, leg)].points
            length = ((hip.x - toe.x) ** 2 + (hip.z - toe.z) ** 2) ** 0.5
            assert length == pytest.approx(body.leg_length[leg], abs=1e-9)
            arrow = by_ns[(FORCES, leg)]
            assert (arrow.action == arrow.ADD) == contact[leg]
            if contact[leg]:
                assert abs(toe.z) < 1e-3
                start, tip = arrow.points
                assert (start.x, start.z) == (toe.x, toe.z)
                # The force leaves the friction cone (or pulls): the toe is marked slipping.
                dx, dz = tip.x - start.x, tip.z - start.z
                outside = abs(dx) > FRICTION * dz + CONE_TOLERANCE * math.hypot(dx, dz)
                assert (state == ToeState.SLIP) == outside
    assert ToeState.FLIGHT in states_seen and len(states_seen) >= 2


@pytest.mark.ros
def test_no_robot_view_records_no_markers_and_no_tf(tmp_path: Path, ros_domain: int) -> None:
    bag = tmp_path / "plain"
    launch_with_bag(bag, ros_domain, "--scenario", RECORDED_SCENARIO, "--strides",
                    str(SLIMPOD_STRIDES), "--no-robot-view")
    messages = recorded(bag)
    assert messages[topics.BODY_STATE_BATCH]
    assert not {topics.ROBOT_MARKERS, topics.TF, topics.TF_STATIC} & set(messages)
