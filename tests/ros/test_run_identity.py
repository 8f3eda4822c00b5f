"""Run identity: a follower takes the next apex of its run and answers stamped with its apexes."""

from __future__ import annotations

from builtin_interfaces.msg import Time

from pronk_ros.ros.run_identity import NEW_RUN_SILENCE, RunFollower, new_run_id


def stamp(seconds: float) -> Time:
    return Time(sec=int(seconds), nanosec=round((seconds % 1) * 1e9))


def test_run_ids_are_fresh_and_never_zero() -> None:
    ids = {new_run_id() for _ in range(100)}
    assert 0 not in ids and len(ids) > 90


def test_a_follower_takes_only_the_next_apex_of_its_run() -> None:
    run = RunFollower()
    assert run.admit_apex(7, 12, stamp(3.0)) is None  # the first apex seen starts following
    assert "not of this run 7" in run.admit_apex(8, 13, stamp(3.3))
    assert "not of this run 7" in run.admit_apex(8, 0, stamp(0.0))  # no takeover while live
    assert "not the next one (13)" in run.admit_apex(7, 14, stamp(3.3))
    assert "not the next one (13)" in run.admit_apex(7, 12, stamp(3.0))
    assert "is not within" in run.admit_apex(7, 13, stamp(2.9))  # in the past
    assert "is not within" in run.admit_apex(7, 13, stamp(14.0))  # in the future
    assert run.admit_apex(7, 13, stamp(3.3)) is None
    assert run.admit_apex(7, 14, stamp(3.3)) is None  # a fall's reset apex shares the stamp
    assert run.stride == 14


def test_a_follower_that_missed_an_apex_catches_up_after_three_in_a_row() -> None:
    run = RunFollower()
    run.admit_apex(7, 1, stamp(0.3))
    assert run.admit_apex(7, 3, stamp(0.9)) is not None  # apex 2 never came
    assert run.admit_apex(7, 4, stamp(1.2)) is not None
    assert run.admit_apex(7, 5, stamp(1.5)) is None
    assert run.stride == 5
    assert run.admit_apex(7, 8, stamp(2.4)) is not None  # not in a row: no catching up
    assert run.admit_apex(7, 10, stamp(3.0)) is not None
    assert run.admit_apex(7, 12, stamp(3.6)) is not None
    assert run.stride == 5


def test_answers_must_carry_the_run_and_the_stamp_of_their_apex() -> None:
    run = RunFollower()
    assert run.answer_problem(9, 4, stamp(1.0)) is None  # nothing known yet
    run.admit_apex(7, 4, stamp(1.2))
    assert "not of this run 7" in run.answer_problem(9, 4, stamp(1.2))
    assert "not with its apex's 1.200000 s" in run.answer_problem(7, 4, stamp(1.1))
    assert run.answer_problem(7, 4, stamp(1.2)) is None
    assert run.answer_problem(7, 5, stamp(1.5)) is None  # its apex is not here yet


def test_a_new_run_replaces_a_silent_one() -> None:
    run = RunFollower()
    run.admit_apex(7, 40, stamp(12.0))
    run._since -= NEW_RUN_SILENCE + 1.0  # the run has been silent that long
    assert run.admit_apex(8, 1, stamp(0.3)) is not None  # only from its first apex
    assert run.admit_apex(8, 0, stamp(0.0)) is None
    assert run.run_id == 8 and run.stamps == {0: stamp(0.0)}
