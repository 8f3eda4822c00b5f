"""The Slimpod anchor plant (slimpod.py): oracles, the embedding, events, failures, robustness."""

from __future__ import annotations

import copy
import dataclasses
import math
import pickle
from collections.abc import Callable

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.linalg import expm

from pronk_ros.core import slip
from pronk_ros.core.embedding import EmbeddingMode, EmbeddingSettings
from pronk_ros.core.errors import InvalidParameterError
from pronk_ros.core.parameters import SlimpodParams, nominal_slimpod, nominal_slip
from pronk_ros.core.slimpod import CONTACT_MODELS, SlimpodOptions, simulate_stride
from pronk_ros.core.states import Apex, Command, FailureKind, Phase, StrideResult

PARAMS = nominal_slimpod()
L0 = PARAMS.rest_length
X_STAR = Apex(height=0.195, speed=1.6)
#: The P6 fixed-point commands of physics.md E: rest-length switch, and SLIP-T.
U_SWITCH = Command(angle=math.radians(19.82), r_td=0.9219 * L0, r_lo=L0)
U_TORQUE = Command(angle=math.radians(26.17), r_td=L0, r_lo=L0, torque=7.0)
IDEAL = EmbeddingSettings(mode=EmbeddingMode.IDEAL)
PASSIVE = EmbeddingSettings(mode=EmbeddingMode.PASSIVE)
#: The ablation of the earlier sessions (legs may pull, toes never slip), pinned where a test
#: measures the embedding itself rather than the contact.
BILATERAL = CONTACT_MODELS["bilateral"]
FRICTIONLESS = SlimpodOptions(friction=None)
#: The oracles check the model, not the integrator: they integrate it tightly (the default's
#: tolerance 3e-7 gives the apex to ~4e-6 relative, the fixed-step RK4 ablation to ~1e-9 in
#: the smooth ideal and passive embeddings).
TIGHT = SlimpodOptions(tolerance=1e-10)
RK4 = SlimpodOptions(tolerance=None)
#: The adaptive integrator holds the motor limit and the friction cone up to where it locates
#: an active-set switch (two secant steps): a free torque passes its bound by that much first.
#: Measured over the Table 2 grid, 100 strides and random strides: <= 5e-7 of the limit
#: (1.5e-5 N m), <= 7.5e-5 of mu (RK4 and the exact solve: 1e-12).
LIMIT = PARAMS.torque_limit * (1.0 + 1e-6)
CONE_SLACK = 1e-4


def _energy(apex: Apex, params: SlimpodParams = PARAMS) -> float:
    return (0.5 * params.mass * apex.speed**2 + 0.5 * params.inertia * apex.pitch_rate**2
            + params.mass * params.gravity * apex.height)


def _times(result: StrideResult, kind: str, leg: int | None) -> list[float]:
    return [e.time for e in result.events if e.kind == kind and e.leg == leg]


def _ok(result: StrideResult) -> Apex:
    assert result.failure is None, result.failure
    assert result.next_apex is not None
    return result.next_apex


# --- Oracles ---------------------------------------------------------------------------------

@pytest.mark.parametrize("command", [U_SWITCH, U_TORQUE], ids=["switch", "slip_t"])
def test_ideal_embedding_reproduces_the_slip_stride(command: Command) -> None:
    template = _ok(slip.simulate_stride(X_STAR, command, nominal_slip()))
    anchor = _ok(simulate_stride(X_STAR, command, PARAMS, embedding=IDEAL, options=TIGHT))
    # The brief asks for 1 %; both integrate the same ODE, so they agree far more closely.
    for name in ("height", "speed", "position", "time"):
        assert getattr(anchor, name) == pytest.approx(getattr(template, name), rel=1e-6)
    assert anchor.pitch == 0.0 and anchor.pitch_rate == 0.0


def test_ideal_embedding_pitch_follows_the_pd_moment() -> None:
    """Ballistic pitch in flight, I alpha'' = -K alpha - D alpha' in the template stance."""
    apex = Apex(height=0.195, speed=1.6, pitch=0.05, pitch_rate=-0.3)
    result = simulate_stride(apex, U_SWITCH, PARAMS, embedding=IDEAL, options=TIGHT)
    nxt = _ok(result)
    (t_td,), (t_lo,) = _times(result, "touchdown", None), _times(result, "liftoff", None)
    k_alpha, d_alpha = IDEAL.pitch_gains(PARAMS)
    system = np.array([[0.0, 1.0], [-k_alpha / PARAMS.inertia, -d_alpha / PARAMS.inertia]])
    alpha, rate = expm(system * (t_lo - t_td)) @ [apex.pitch + apex.pitch_rate * t_td,
                                                   apex.pitch_rate]
    assert nxt.pitch_rate == pytest.approx(rate, rel=1e-6)
    assert nxt.pitch == pytest.approx(alpha + rate * (nxt.time - t_lo), rel=1e-6)


@pytest.mark.parametrize("apex", [X_STAR, Apex(height=0.2, speed=1.5, pitch=0.03,
                                                pitch_rate=0.4)])
@pytest.mark.parametrize("angle", [0.35, 0.45])
def test_undamped_passive_stride_conserves_energy(apex: Apex, angle: float) -> None:
    params = PARAMS.with_changes(leg_damping=0.0)
    # Unilateral and undamped, a leg lifts off at r = l0; without friction no toe can slip.
    result = simulate_stride(apex, Command(angle, L0, L0), params, embedding=PASSIVE,
                             options=dataclasses.replace(FRICTIONLESS, tolerance=1e-10))
    assert _energy(_ok(result), params) == pytest.approx(_energy(apex, params), rel=1e-8)
    assert result.diagnostics["damping_loss"] == 0.0
    assert result.diagnostics["motor_work"] == 0.0


@pytest.mark.parametrize("command", [U_SWITCH, U_TORQUE], ids=["switch", "slip_t"])
def test_energy_change_is_motor_work_minus_damping_loss(command: Command) -> None:
    """Checks the torque's force, its reaction moment and the joint rate against each other
    (the RK4 ablation: 4e-9 of the energy; the default's at 1e-10 in
    test_adaptive_integrator_keeps_the_energy_books)."""
    apex = Apex(height=0.2, speed=1.5, pitch=0.03, pitch_rate=0.4)
    result = simulate_stride(apex, command, PARAMS, options=RK4)
    d = result.diagnostics
    assert d["motor_work"] != 0.0 and d["damping_loss"] > 0.0
    change = _energy(_ok(result)) - _energy(apex)
    books = d["motor_work"] - d["damping_loss"] - d["release_loss"]
    assert change == pytest.approx(books, abs=1e-7 * _energy(apex))


def test_stride_is_invariant_under_translation_in_time_and_position() -> None:
    base = _ok(simulate_stride(X_STAR, U_SWITCH, PARAMS))
    moved = _ok(simulate_stride(Apex(0.195, 1.6, position=3.0, time=7.0), U_SWITCH, PARAMS))
    assert moved.position - 3.0 == pytest.approx(base.position, abs=1e-12)
    assert moved.time - 7.0 == pytest.approx(base.time, abs=1e-12)
    assert (moved.height, moved.speed, moved.pitch) == pytest.approx(
        (base.height, base.speed, base.pitch), abs=1e-12)


def test_halving_the_rk4_step_changes_the_apex_little() -> None:
    coarse = _ok(simulate_stride(X_STAR, U_TORQUE, PARAMS, options=RK4))
    fine = _ok(simulate_stride(X_STAR, U_TORQUE, PARAMS,
                               options=SlimpodOptions(tolerance=None, step_fraction=0.0125)))
    assert coarse.height == pytest.approx(fine.height, rel=1e-5)
    assert coarse.speed == pytest.approx(fine.speed, rel=1e-5)


@pytest.mark.parametrize("contact", sorted(CONTACT_MODELS))
@pytest.mark.parametrize("command", [U_SWITCH, U_TORQUE], ids=["switch", "slip_t"])
def test_adaptive_integrator_gives_the_apex_to_its_stated_accuracy(command: Command,
                                                                    contact: str) -> None:
    """The default tolerance 3e-7: the apex is within 1e-5 relative (height, speed) and 1e-5
    rad (pitch) of the stride at 1e-10 (measured <= 2.7e-6), with fewer right-hand sides than
    the fixed-step RK4 ablation (measured 58-79 %)."""
    options = CONTACT_MODELS[contact]
    rk4 = simulate_stride(X_STAR, command, PARAMS,
                          options=dataclasses.replace(options, tolerance=None))
    coarse = simulate_stride(X_STAR, command, PARAMS, options=options)
    fine = _ok(simulate_stride(X_STAR, command, PARAMS,
                               options=dataclasses.replace(options, tolerance=1e-10)))
    apex = _ok(coarse)
    assert apex.height == pytest.approx(fine.height, rel=1e-5)
    assert apex.speed == pytest.approx(fine.speed, rel=1e-5)
    assert apex.pitch == pytest.approx(fine.pitch, abs=1e-5)
    assert coarse.diagnostics["rhs_evaluations"] < 0.85 * rk4.diagnostics["rhs_evaluations"]


@pytest.mark.parametrize("contact", sorted(CONTACT_MODELS))
def test_adaptive_stride_map_is_smooth_in_the_apex(contact: str) -> None:
    """The active set of the stance least squares is frozen within a step and its switches are
    events: the next apex is a smooth function of the apex. Second differences over apexes
    1e-7 m apart measure <= 2e-14 (before, on the honest contact: up to 4e-7 m in height,
    2e-6 m/s in speed, 4e-6 rad in pitch)."""
    options = CONTACT_MODELS[contact]
    apexes = [_ok(simulate_stride(Apex(0.195 + 1e-7 * i, 1.6), U_SWITCH, PARAMS,
                                  options=options)) for i in range(5)]
    values = np.array([(a.height, a.speed, a.pitch) for a in apexes])
    assert np.abs(np.diff(values, 2, axis=0)).max() < 1e-11
    assert np.abs(np.diff(values, axis=0)).min() > 1e-9  # the apexes do move


@pytest.mark.parametrize("command", [U_SWITCH, U_TORQUE], ids=["switch", "slip_t"])
def test_adaptive_integrator_keeps_the_energy_books(command: Command) -> None:
    apex = Apex(height=0.2, speed=1.5, pitch=0.03, pitch_rate=0.4)
    result = simulate_stride(apex, command, PARAMS, options=SlimpodOptions(tolerance=1e-10))
    d = result.diagnostics
    change = _energy(_ok(result)) - _energy(apex)
    books = d["motor_work"] - d["damping_loss"] - d["release_loss"]
    assert change == pytest.approx(books, abs=1e-8 * _energy(apex))


# --- The least-squares embedding ------------------------------------------------------------

def test_slip_t_torque_is_shared_by_the_legs_as_a_counter_clockwise_sum() -> None:
    """A forward template torque tau is sum(tau_i) = -tau (motor torque on the leg, CCW)."""
    result = simulate_stride(X_STAR, U_TORQUE, PARAMS, trajectory=True, options=BILATERAL)
    traj = result.trajectory
    assert traj is not None
    first = np.flatnonzero(traj.phase == Phase.COMPRESSION)[0]
    assert traj.hip_torque[first].sum() == pytest.approx(-U_TORQUE.torque, abs=0.1)


def test_template_mismatch_of_one_stride_from_the_fixed_point() -> None:
    """SLIP-T embeds closely (bilateral contact); the radial command does not, so that stride
    lands about 11 % too high. The measured cause is the touchdown placement geometry: with
    r_td < l0 the flight controller puts the passive legs down at phi = acos(r_td cos theta /
    l0), 9-15 degrees steeper than theta over the Table 2 region (30.3 against 19.8 degrees
    here), so the legs realise a steeper SLIP with rest length l0; the missing rest-length
    switch acts with the opposite sign, and parallel legs' rank-2 wrench map leaves the
    radial force passive, so hip torque cannot close the gap."""
    torque = _ok(simulate_stride(X_STAR, U_TORQUE, PARAMS, options=BILATERAL))
    assert torque.height == pytest.approx(X_STAR.height, rel=0.01)
    assert torque.speed == pytest.approx(X_STAR.speed, rel=0.03)
    switch = _ok(simulate_stride(X_STAR, U_SWITCH, PARAMS, options=BILATERAL))
    assert 0.05 < switch.height / X_STAR.height - 1.0 < 0.15
    assert -0.12 < switch.speed / X_STAR.speed - 1.0 < 0.0
    for result in (torque, switch):
        assert abs(result.pitch) < 0.01


def test_toe_behind_its_hip_unloads_at_touchdown() -> None:
    """Why all toes go ahead by default: the splayed rear leg lifts off at once."""
    splayed = EmbeddingSettings(toe_ahead=(True, True, False))
    result = simulate_stride(X_STAR, U_SWITCH, PARAMS, embedding=splayed)
    (down,), (up,) = _times(result, "touchdown", 2), _times(result, "liftoff", 2)
    assert up - down < 1e-3
    assert _times(result, "liftoff", 0)[0] - down > 0.05


def _linear_deadbeat(command: Callable[[np.ndarray], Command], u_star: np.ndarray,
                     ) -> Callable[[Apex], Command]:
    """Stride feedback u = u* + K (X - X*) with K = -B^-1 A from the SLIP plant's Jacobians.

    The template's own return map is unstable under a fixed command (eigenvalue ~1.5 at X*),
    so consecutive strides need some gait-level feedback; this one knows only the template.
    """
    x_star = np.array([X_STAR.height, X_STAR.speed])
    template = nominal_slip()

    def stride(x: np.ndarray, u: np.ndarray) -> np.ndarray:
        apex = _ok(slip.simulate_stride(Apex(x[0], x[1]), command(u), template))
        return np.array([apex.height, apex.speed])

    h = 1e-6
    a = np.column_stack([(stride(x_star + h * e, u_star) - stride(x_star - h * e, u_star))
                         / (2 * h) for e in np.eye(2)])
    b = np.column_stack([(stride(x_star, u_star + h * e) - stride(x_star, u_star - h * e))
                         / (2 * h) for e in np.eye(2)])
    gain = -np.linalg.solve(b, a)
    return lambda apex: command(u_star + gain @ (np.array([apex.height, apex.speed]) - x_star))


@pytest.mark.parametrize(("family", "pitch_bound", "height_error", "speed_error"), [
    ("switch", 0.05, 0.20, 0.15), ("slip_t", 0.02, 0.01, 0.04)])
def test_hundred_strides_near_the_fixed_point_command(family: str, pitch_bound: float,
                                                      height_error: float,
                                                      speed_error: float) -> None:
    """The real embedding, 30 N m limits, bilateral contact, 100 consecutive strides around the
    nominal command."""
    if family == "switch":
        controller = _linear_deadbeat(lambda u: Command(u[0], u[1], L0),
                                      np.array([U_SWITCH.angle, U_SWITCH.r_td]))
    else:
        controller = _linear_deadbeat(lambda u: Command(u[0], L0, L0, u[1]),
                                      np.array([U_TORQUE.angle, U_TORQUE.torque]))
    apex, pitches, apexes = X_STAR, [], []
    for _ in range(100):
        result = simulate_stride(apex, controller(apex), PARAMS, options=BILATERAL)
        apex = _ok(result)
        pitches += [result.diagnostics["pitch_min"], result.diagnostics["pitch_max"]]
        apexes.append((apex.height, apex.speed))
        assert result.diagnostics["max_torque"] <= LIMIT
    assert max(abs(p) for p in pitches) < pitch_bound
    height, speed = np.mean(apexes[-20:], axis=0)
    assert abs(height / X_STAR.height - 1.0) < height_error
    assert abs(speed / X_STAR.speed - 1.0) < speed_error


def test_unilateral_contact_lifts_legs_off_no_later() -> None:
    geometric = simulate_stride(X_STAR, U_SWITCH, PARAMS, options=BILATERAL)
    unilateral = simulate_stride(X_STAR, U_SWITCH, PARAMS, options=FRICTIONLESS)
    _ok(unilateral)
    for leg in range(3):
        assert _times(unilateral, "liftoff", leg)[0] <= _times(geometric, "liftoff", leg)[0]


# --- Events and trajectory ------------------------------------------------------------------

@pytest.mark.parametrize("command", [U_SWITCH, U_TORQUE], ids=["switch", "slip_t"])
def test_events_are_ordered_and_consistent(command: Command) -> None:
    apex = Apex(height=0.2, speed=1.55, pitch=0.02, pitch_rate=-0.2, time=1.0)
    result = simulate_stride(apex, command, PARAMS)
    _ok(result)
    times = [e.time for e in result.events]
    assert times == sorted(times) and times[0] > apex.time
    (td,), (bottom,), (lo,), (top,) = (_times(result, kind, None)
                                       for kind in ("touchdown", "bottom", "liftoff", "apex"))
    assert td < bottom < lo < top
    assert result.events[-1].kind == "apex" and top == result.next_apex.time  # type: ignore
    for leg in range(3):
        downs, ups = _times(result, "touchdown", leg), _times(result, "liftoff", leg)
        assert len(downs) == len(ups) == 1
        assert td <= downs[0] < ups[0] < top
    assert result.diagnostics["stance_time"] == pytest.approx(lo - td, abs=1e-12)


def test_trajectory_agrees_with_events_and_contact_geometry() -> None:
    result = simulate_stride(X_STAR, U_SWITCH, PARAMS, trajectory=True)
    traj = result.trajectory
    assert traj is not None and traj.leg_angle is not None
    assert traj.leg_length.shape == traj.hip_torque.shape == traj.leg_angle.shape
    assert traj.leg_length.shape == (len(traj.time), 3)
    assert np.all(np.diff(traj.time) >= 0.0)
    assert traj.time[0] == X_STAR.time and traj.time[-1] == pytest.approx(
        result.next_apex.time)  # type: ignore[union-attr]
    assert traj.z[-1] == pytest.approx(result.next_apex.height)  # type: ignore[union-attr]
    assert abs(traj.z_dot[-1]) < 1e-9
    changes = [int(p) for i, p in enumerate(traj.phase) if i == 0 or p != traj.phase[i - 1]]
    assert changes == [Phase.FLIGHT, Phase.COMPRESSION, Phase.DECOMPRESSION, Phase.FLIGHT]
    assert np.all(traj.leg_length <= L0 * (1.0 + 1e-9))
    assert np.all(np.abs(traj.hip_torque) <= LIMIT)
    for leg in range(3):
        (down,), (up,) = _times(result, "touchdown", leg), _times(result, "liftoff", leg)
        inside = (traj.time > down) & (traj.time < up)
        hip_y = traj.y + PARAMS.hip_offsets[leg] * np.cos(traj.pitch)
        hip_z = traj.z + PARAMS.hip_offsets[leg] * np.sin(traj.pitch)
        toe_y = hip_y + traj.leg_length[:, leg] * np.sin(traj.leg_angle[:, leg])
        toe_z = hip_z - traj.leg_length[:, leg] * np.cos(traj.leg_angle[:, leg])
        assert np.ptp(toe_y[inside]) < 1e-12 and np.max(np.abs(toe_z[inside])) < 1e-12
        assert np.all(traj.hip_torque[~inside & (traj.time < down), leg] == 0.0)


def test_the_lazily_built_fields_are_those_of_an_ordinary_stride_result() -> None:
    """events, diagnostics and contact are built on first access, once; pickled, copied and
    replaced results carry them (also a failed stride's "fall")."""
    for apex, command in ((Apex(0.195, 1.6, position=2.0, time=3.0), U_TORQUE),
                          (Apex(0.195, 1.6), Command(1.2, L0, L0))):
        result = simulate_stride(apex, command, PARAMS)
        assert isinstance(result, StrideResult) and result.trajectory is None
        copied = pickle.loads(pickle.dumps(result))  # before its lazy fields were built
        deep = copy.deepcopy(result)
        events, diagnostics, contact = result.events, result.diagnostics, result.contact
        assert result.events is events and result.diagnostics is diagnostics
        assert result.contact is contact and len(contact) == 3
        assert events[-1].kind == ("apex" if result.ok else "fall")
        assert copied == result == deep and copied.events == events == deep.events
        assert copied.contact == contact and copied.diagnostics == diagnostics
        replaced = dataclasses.replace(result, next_apex=None)
        assert replaced.events == events and replaced.contact == contact
        plain = StrideResult(**{f.name: getattr(result, f.name)
                                for f in dataclasses.fields(result)})
        assert plain.diagnostics == diagnostics and plain.events == events
    assert simulate_stride(X_STAR, U_SWITCH, PARAMS, embedding=IDEAL).contact == ()


def test_no_trajectory_unless_asked() -> None:
    assert simulate_stride(X_STAR, U_SWITCH, PARAMS).trajectory is None


# --- Failures --------------------------------------------------------------------------------

@pytest.mark.parametrize(("apex", "command", "kind"), [
    (Apex(0.1, 1.6), U_SWITCH, FailureKind.NO_TOUCHDOWN),
    (Apex(0.16, 0.0), Command(0.2, 0.92 * L0, 0.6 * L0), FailureKind.NO_LIFTOFF),
    (Apex(0.16, 0.0), Command(0.2, 0.92 * L0, L0), FailureKind.NEGATIVE_LIFTOFF_VELOCITY),
    (Apex(0.18, 2.0), Command(-0.6, L0, L0), FailureKind.NO_BOTTOM),
    (Apex(0.195, 1.6), Command(0.0, 0.35 * L0, 0.35 * L0), FailureKind.GROUND_CONTACT),
    (Apex(0.195, 1.6, pitch_rate=8.0), U_SWITCH, FailureKind.GROUND_CONTACT),
    (Apex(0.5, 1.6, pitch=0.9, pitch_rate=3.0), U_SWITCH, FailureKind.FELL_OVER),
])
def test_each_failure_is_typed(apex: Apex, command: Command, kind: FailureKind) -> None:
    result = simulate_stride(apex, command, PARAMS, trajectory=True)
    assert result.failure is kind
    assert result.next_apex is None
    assert result.events[-1].kind == "fall"
    assert all(math.isfinite(v) for v in result.diagnostics.values())
    if kind is FailureKind.NO_TOUCHDOWN:
        assert result.trajectory is None
    else:
        assert result.trajectory is not None
        assert result.trajectory.time[-1] == pytest.approx(result.events[-1].time, abs=1e-12)


@pytest.mark.parametrize("changes", [{"pitch_limit": 0.0}, {"pitch_limit": 2.0},
                                     {"body_length": -1.0}, {"step_fraction": 0.0},
                                     {"step_fraction": 0.5}, {"tolerance": 0.0},
                                     {"tolerance": 0.1}, {"friction": -0.1},
                                     {"friction": math.inf}])
def test_options_reject_invalid_values(changes: dict[str, float]) -> None:
    with pytest.raises(InvalidParameterError):
        SlimpodOptions(**changes)  # type: ignore[arg-type]


finite = {"allow_nan": False, "allow_infinity": False}


@settings(max_examples=60, deadline=None)
@given(height=st.floats(0.03, 0.6, **finite), speed=st.floats(-1.0, 3.5, **finite),
       pitch=st.floats(-1.2, 1.2, **finite), pitch_rate=st.floats(-10.0, 10.0, **finite),
       angle=st.floats(-1.4, 1.4, **finite), r_td=st.floats(0.3, 1.2, **finite),
       r_lo=st.floats(0.3, 1.3, **finite), torque=st.floats(-30.0, 30.0, **finite),
       mode=st.sampled_from(list(EmbeddingMode)), record=st.booleans())
def test_any_stride_gives_a_finite_apex_or_a_typed_failure(
        height: float, speed: float, pitch: float, pitch_rate: float, angle: float,
        r_td: float, r_lo: float, torque: float, mode: EmbeddingMode, record: bool) -> None:
    apex = Apex(height, speed, pitch=pitch, pitch_rate=pitch_rate)
    command = Command(angle, r_td * L0, r_lo * L0, torque)
    result = simulate_stride(apex, command, PARAMS, trajectory=record,
                             embedding=EmbeddingSettings(mode=mode))
    assert (result.failure is None) == (result.next_apex is not None)
    if result.next_apex is not None:
        nxt = result.next_apex
        assert nxt.height > 0.0 and nxt.time > apex.time
        assert abs(nxt.pitch) <= SlimpodOptions().pitch_limit
    else:
        assert isinstance(result.failure, FailureKind)
    assert all(math.isfinite(e.time) for e in result.events)
    assert all(math.isfinite(v) for v in result.diagnostics.values())
    if result.trajectory is not None:
        traj = result.trajectory
        for values in (traj.y, traj.z, traj.pitch, traj.leg_length, traj.hip_torque):
            assert np.all(np.isfinite(values))


@settings(max_examples=40, deadline=None)
@given(height=st.floats(0.17, 0.26, **finite), speed=st.floats(1.2, 2.0, **finite),
       pitch=st.floats(-0.1, 0.1, **finite), pitch_rate=st.floats(-1.0, 1.0, **finite),
       angle=st.floats(0.25, 0.55, **finite), r_td=st.floats(0.85, 1.0, **finite),
       r_lo=st.floats(0.95, 1.05, **finite), torque=st.floats(0.0, 10.0, **finite))
def test_strides_near_the_operating_point_keep_the_energy_books(
        height: float, speed: float, pitch: float, pitch_rate: float, angle: float,
        r_td: float, r_lo: float, torque: float) -> None:
    apex = Apex(height, speed, pitch=pitch, pitch_rate=pitch_rate)
    result = simulate_stride(apex, Command(angle, r_td * L0, r_lo * L0, torque), PARAMS)
    if result.next_apex is None:
        assert result.failure in (FailureKind.NO_LIFTOFF, FailureKind.NEGATIVE_LIFTOFF_VELOCITY,
                                  FailureKind.SLIP)
        return
    d = result.diagnostics
    change = _energy(result.next_apex) - _energy(apex)
    books = d["motor_work"] - d["damping_loss"] - d["release_loss"]
    # The default tolerance 3e-7 closes the books to 4.6e-6 E over 400 random such strides.
    assert change == pytest.approx(books, abs=1e-5 * _energy(apex))
    assert d["max_torque"] <= LIMIT
    assert 0.0 <= d["torque_saturation"] <= 1.0 + 1e-9


def test_ideal_embedding_reports_only_virtual_leg_events() -> None:
    result = simulate_stride(X_STAR, U_SWITCH, PARAMS, embedding=IDEAL)
    assert [e.kind for e in result.events] == ["touchdown", "bottom", "liftoff", "apex"]
    assert all(e.leg is None for e in result.events)


# --- Honest contact: unilateral legs, friction cones, torque limits -------------------------

def _table2_strides(sides: int, input_set: str, options: SlimpodOptions,
                    params: SlimpodParams = PARAMS) -> list[tuple[Apex, StrideResult]]:
    """One stride from each Table 2 target under the template map's dead-beat command."""
    from pronk_ros.core.controllable_region import TABLE2_HEIGHTS, TABLE2_SPEEDS
    from pronk_ros.core.deadbeat import DeadbeatController
    from pronk_ros.core.scenario import Scenario

    out = []
    scenario = Scenario(input_set=input_set)  # type: ignore[arg-type]
    bounds = scenario.command_bounds()
    for height in np.linspace(*TABLE2_HEIGHTS, sides):
        for speed in np.linspace(*TABLE2_SPEEDS, sides):
            target = Apex(float(height), float(speed))
            controller = DeadbeatController(scenario.approximate_map(), target, bounds=bounds)
            command = controller.command(target).command
            out.append((target, simulate_stride(target, command, params, options=options)))
    return out


def _assert_honest_contact(strides: list[tuple[Apex, StrideResult]], mu: float,
                           limit: float = LIMIT, cone_slack: float = CONE_SLACK) -> None:
    for target, result in strides:
        assert len(result.contact) == 3
        for leg in result.contact:
            assert leg.touched, target
            assert leg.min_normal_force >= 0.0, target
            assert leg.peak_hip_torque <= limit, target
            if result.failure is not FailureKind.SLIP:
                assert leg.max_friction_ratio <= mu * (1.0 + cone_slack), target


@pytest.mark.parametrize("input_set", ["torque", "radial", "traction"])
def test_honest_contact_extremes_over_the_table2_grid(input_set: str) -> None:
    """All 49 targets (a few seconds, so in the default suite)."""
    _assert_honest_contact(_table2_strides(7, input_set, SlimpodOptions()), 0.8)


def test_honest_contact_extremes_over_the_table2_grid_at_half_the_torque_limit() -> None:
    """Issue 12 asks for results at 15 N m per planar leg too: the motors then bind (peak
    15.00 N m), the contact stays honest. The located cone switches overshoot a little more
    than at 30 N m: 1.03e-4 of mu at most (at 0.230 m, 1.855 m/s), hence 2e-4."""
    params = PARAMS.with_changes(torque_limit=15.0)
    strides = _table2_strides(7, "traction", SlimpodOptions(), params)
    _assert_honest_contact(strides, 0.8, 15.0 * (1.0 + 1e-6), 2e-4)
    assert max(leg.peak_hip_torque for _, r in strides for leg in r.contact) > 14.99


def test_the_ideal_embedding_of_a_traction_command_is_the_proportional_torque_template() -> None:
    traction = Command(math.radians(26.69), L0, L0, 2.43, "proportional")
    ideal = _ok(simulate_stride(X_STAR, traction, PARAMS, embedding=IDEAL, options=TIGHT))
    template = slip.simulate_stride(X_STAR, traction, PARAMS.template()).next_apex
    assert template is not None
    assert ideal.height == pytest.approx(template.height, rel=1e-6)
    assert ideal.speed == pytest.approx(template.speed, rel=1e-6)
    constant = _ok(simulate_stride(X_STAR, Command(traction.angle, L0, L0, 2.43), PARAMS,
                                   embedding=IDEAL))
    assert constant.speed < ideal.speed  # 2.43 N m held is less than 2.43 N m per m g
    honest = simulate_stride(X_STAR, traction, PARAMS)
    _ok(honest)
    assert all(leg.min_normal_force >= 0.0 and leg.max_friction_ratio <= 0.8 * (1.0 + CONE_SLACK)
               for leg in honest.contact)


def test_bilateral_ablation_pulls_on_the_ground_and_leaves_the_cone() -> None:
    """What the honest contact removes: at X* every leg pulls, some far outside mu = 0.8."""
    result = simulate_stride(X_STAR, U_TORQUE, PARAMS, options=BILATERAL)
    _ok(result)
    assert all(leg.min_normal_force < -10.0 for leg in result.contact)
    assert max(leg.max_friction_ratio for leg in result.contact) > 0.8


def test_friction_binds_the_slip_t_torque_and_a_lower_mu_slips() -> None:
    honest = simulate_stride(X_STAR, U_TORQUE, PARAMS)
    _ok(honest)
    assert honest.diagnostics["friction_bound"] > 0.1
    assert max(leg.max_friction_ratio for leg in honest.contact) == pytest.approx(
        0.8, rel=CONE_SLACK)
    # Passive legs at 0.55 rad from vertical need mu > tan(0.55) = 0.61 at touchdown.
    slipping = simulate_stride(X_STAR, Command(0.55, L0, L0), PARAMS, embedding=PASSIVE,
                               options=SlimpodOptions(friction=0.3))
    assert slipping.failure is FailureKind.SLIP
    assert slipping.events[-1].kind == "fall"


@pytest.mark.parametrize("limit", [15.0, 30.0])
def test_hip_torque_never_exceeds_its_limit(limit: float) -> None:
    params = PARAMS.with_changes(torque_limit=limit)
    result = simulate_stride(X_STAR, U_TORQUE, params, trajectory=True)
    assert result.trajectory is not None
    assert np.all(np.abs(result.trajectory.hip_torque) <= limit * (1.0 + 1e-6))
    assert all(leg.peak_hip_torque <= limit * (1.0 + 1e-6) for leg in result.contact)


#: Honest-contact strides from X* under the fixed-step RK4 (the default then) recorded before
#: the session-5 speed work (commit 89003bb: no warm start, no kept event state), each with a
#: friction cone bound over most of the stance.
HONEST_STRIDES = (
    (Command(math.radians(19.82), 0.9219 * 0.175, 0.175),
     (0.22035493663199807, 1.431120785414556, 0.002266904237310797, -0.03789299981767983,
      0.4133836989050024, 0.2766519596973825)),
    (Command(math.radians(26.17), 0.175, 0.175, torque=7.0),
     (0.19885312438720565, 1.4831873139097502, 0.019160526294319604, 0.16418833965792293,
      0.3778688699147043, 0.24914598508760388)),
    (Command(math.radians(26.17), 0.175, 0.175, torque=7.0, torque_law="proportional"),
     (0.19176759485228456, 1.8270538350023557, 0.0008920254672195732, -0.40790771383666174,
      0.4064500758931986, 0.23852353537424031)),
)


@pytest.mark.parametrize(("command", "recorded"), HONEST_STRIDES)
def test_honest_contact_strides_equal_the_recorded_ones(command: Command,
                                                        recorded: tuple[float, ...]) -> None:
    """The golden runs pin the bilateral contact; these pin the honest one under RK4 (the speed
    work must not move the active-set solve): to 1e-12 relative (they agreed bit for bit when
    recorded)."""
    honest = SlimpodOptions(unilateral=True, friction=0.8, tolerance=None)
    result = simulate_stride(Apex(0.195, 1.6), command, nominal_slimpod(), options=honest)
    assert result.next_apex is not None and result.diagnostics["friction_bound"] > 0.7
    apex = result.next_apex
    got = (apex.height, apex.speed, apex.pitch, apex.pitch_rate, apex.position, apex.time)
    np.testing.assert_allclose(got, recorded, rtol=1e-12, atol=1e-14)


#: The same strides under the default (adaptive, tolerance 3e-7), recorded when it became the
#: default (within 1.1e-5 m/s in speed and 5.5e-5 rad/s in pitch rate of the RK4 ones above).
DEFAULT_HONEST_STRIDES = (
    (0.22035443013381945, 1.4311182672781269, 0.00226937292834926, -0.03786969063866697,
     0.4133827472021173, 0.27665149339436945),
    (0.19885281789159692, 1.483181987891047, 0.01915987789587796, 0.16417836769958527,
     0.37786771520912943, 0.24914566371892666),
    (0.19176767432857136, 1.8270432528704208, 0.000887470394074788, -0.40796230923305626,
     0.40644918730788704, 0.23852364228878276),
)


@pytest.mark.parametrize(("command", "recorded"),
                         [(command, recorded) for (command, _), recorded
                          in zip(HONEST_STRIDES, DEFAULT_HONEST_STRIDES, strict=True)])
def test_default_honest_strides_equal_the_recorded_ones(command: Command,
                                                        recorded: tuple[float, ...]) -> None:
    result = simulate_stride(Apex(0.195, 1.6), command, nominal_slimpod())
    assert result.next_apex is not None
    apex = result.next_apex
    got = (apex.height, apex.speed, apex.pitch, apex.pitch_rate, apex.position, apex.time)
    np.testing.assert_allclose(got, recorded, rtol=1e-12, atol=1e-14)
