"""The damped SLIP / SLIP-T stride plant: known answers, energy, scaling, events, failures."""

from __future__ import annotations

import dataclasses
import math
import pickle

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pronk_ros.core.dimensionless import (
    Scales,
    apex_from_dimensionless,
    apex_to_dimensionless,
    command_from_dimensionless,
    command_to_dimensionless,
    dimensionless_damping,
    dimensionless_stiffness,
    from_dimensionless_params,
)
from pronk_ros.core.parameters import SlipParams, nominal_slip
from pronk_ros.core.slip import simulate_stride
from pronk_ros.core.states import Apex, Command, FailureKind, Phase, StrideResult

L0 = 0.175
P6 = nominal_slip("P6")
P3 = nominal_slip("P3")
X_STAR = Apex(height=0.195, speed=1.6)
#: Fixed points at X* (physics.md E): r_lo > r_td, and SLIP-T with r_td = r_lo = l0.
FIXED_P6 = Command(angle=math.radians(19.82), r_td=0.9219 * L0, r_lo=L0)
FIXED_SLIP_T = Command(angle=math.radians(26.17), r_td=L0, r_lo=L0, torque=7.00)


def apex_energy(apex: Apex, params: SlipParams) -> float:
    return 0.5 * params.mass * apex.speed**2 + params.mass * params.gravity * apex.height


def event_times(result: object) -> dict[str, float]:
    return {event.kind: event.time for event in result.events}  # type: ignore[attr-defined]


# --- a fine fixed-step reference, in Cartesian form (an independent formulation) -------------

def _rk4(f, s: list[float], h: float) -> list[float]:  # type: ignore[no-untyped-def]
    k1 = f(s)
    k2 = f([a + 0.5 * h * b for a, b in zip(s, k1, strict=True)])
    k3 = f([a + 0.5 * h * b for a, b in zip(s, k2, strict=True)])
    k4 = f([a + h * b for a, b in zip(s, k3, strict=True)])
    return [a + h / 6.0 * (p + 2.0 * q + 2.0 * r + w)
            for a, p, q, r, w in zip(s, k1, k2, k3, k4, strict=True)]


def _run_to_event(f, event, t: float, s: list[float],  # type: ignore[no-untyped-def]
                  h: float) -> tuple[float, list[float]]:
    """Fixed RK4 steps until event(s) turns >= 0, then bisect the length of the last step."""
    while True:
        s1 = _rk4(f, s, h)
        if event(s1) >= 0.0:
            lo, hi = 0.0, h
            for _ in range(60):
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if event(_rk4(f, s, mid)) < 0.0 else (lo, mid)
            return t + hi, _rk4(f, s, hi)
        t, s = t + h, s1


def reference_stride(apex: Apex, command: Command, params: SlipParams,
                     h: float = 1e-5) -> tuple[dict[str, float], Apex]:
    m, k, b, g = params.mass, params.stiffness, params.damping, params.gravity
    theta, tau = command.angle, command.torque
    toe, rho = 0.0, command.r_td

    def flight(s: list[float]) -> list[float]:
        return [s[2], s[3], 0.0, -g]

    def stance(s: list[float]) -> list[float]:
        dy, z = s[0] - toe, s[1]
        r = math.hypot(dy, z)
        er, et = (dy / r, z / r), (z / r, -dy / r)  # radial and d/dpsi directions
        radial = k * (rho - r) - b * (er[0] * s[2] + er[1] * s[3])
        return [s[2], s[3], (radial * er[0] + tau / r * et[0]) / m,
                (radial * er[1] + tau / r * et[1]) / m - g]

    def leg(s: list[float]) -> tuple[float, float]:
        dy, z = s[0] - toe, s[1]
        r = math.hypot(dy, z)
        return r, (dy * s[2] + z * s[3]) / r

    times = {}
    state = [apex.position, apex.height, apex.speed, 0.0]
    z_td = command.r_td * math.cos(theta)
    times["touchdown"], state = _run_to_event(flight, lambda s: z_td - s[1], apex.time,
                                              state, h)
    toe = state[0] + command.r_td * math.sin(theta)
    times["bottom"], state = _run_to_event(stance, lambda s: leg(s)[1], times["touchdown"],
                                           state, h)
    rho = command.r_lo
    times["liftoff"], state = _run_to_event(stance, lambda s: leg(s)[0] - command.r_lo,
                                            times["bottom"], state, h)
    times["apex"], state = _run_to_event(flight, lambda s: -s[3], times["liftoff"], state, h)
    return times, Apex(height=state[1], speed=state[2], position=state[0], time=times["apex"])


# --- known answers ---------------------------------------------------------------------------

def test_flight_is_exactly_ballistic() -> None:
    apex = Apex(height=0.21, speed=1.4, position=0.3, time=1.5)
    result = simulate_stride(apex, FIXED_P6, P6, trajectory=True)
    traj, g = result.trajectory, P6.gravity
    assert traj is not None and result.next_apex is not None
    times = event_times(result)
    t_fall = math.sqrt(2.0 * (apex.height - FIXED_P6.r_td * math.cos(FIXED_P6.angle)) / g)
    assert times["touchdown"] == pytest.approx(apex.time + t_fall, abs=1e-14)
    before = traj.phase == Phase.FLIGHT
    before[np.argmax(traj.phase != Phase.FLIGHT):] = False
    dt = traj.time[before] - apex.time
    assert before.sum() > 50
    np.testing.assert_allclose(traj.z[before], apex.height - 0.5 * g * dt**2, atol=1e-14)
    np.testing.assert_allclose(traj.y[before], apex.position + apex.speed * dt, atol=1e-14)
    np.testing.assert_allclose(traj.z_dot[before], -g * dt, atol=1e-13)
    np.testing.assert_array_equal(traj.y_dot[before], apex.speed)
    # After lift-off the COM follows the parabola whose vertex is the next apex.
    nxt = result.next_apex
    after = (traj.phase == Phase.FLIGHT) & (traj.time >= times["liftoff"])
    to_apex = nxt.time - traj.time[after]
    assert after.sum() > 50
    np.testing.assert_allclose(traj.z[after], nxt.height - 0.5 * g * to_apex**2, atol=1e-12)
    np.testing.assert_allclose(traj.y[after], nxt.position - nxt.speed * to_apex, atol=1e-12)
    np.testing.assert_allclose(traj.y_dot[after], nxt.speed, atol=1e-12)
    d = result.diagnostics
    assert d["flight_time"] == pytest.approx(t_fall + d["liftoff_z_dot"] / g, rel=1e-12)


@pytest.mark.parametrize("command", [
    Command(angle=0.30, r_td=L0, r_lo=L0),
    Command(angle=0.25, r_td=0.95 * L0, r_lo=0.95 * L0),
    Command(angle=0.45, r_td=L0, r_lo=L0),
    Command(angle=0.30, r_td=0.9 * L0, r_lo=0.9 * L0),
])
def test_undamped_stride_with_equal_leg_lengths_conserves_energy(command: Command) -> None:
    params = P6.with_changes(damping=0.0)
    result = simulate_stride(X_STAR, command, params)
    assert result.next_apex is not None, result.failure
    energy = apex_energy(X_STAR, params)
    assert apex_energy(result.next_apex, params) == pytest.approx(energy, rel=1e-9)
    assert result.diagnostics["energy_dissipated"] == 0.0
    assert result.next_apex.height != pytest.approx(X_STAR.height, rel=1e-3)  # not trivial


def test_undamped_stance_energy_is_constant_along_the_trajectory() -> None:
    params = P3.with_changes(damping=0.0)
    command = Command(angle=0.35, r_td=L0, r_lo=L0)
    traj = simulate_stride(X_STAR, command, params, trajectory=True).trajectory
    assert traj is not None
    leg = traj.leg_length[:, 0]
    energy = (0.5 * params.mass * (traj.y_dot**2 + traj.z_dot**2)
              + params.mass * params.gravity * traj.z
              + 0.5 * params.stiffness * (leg - L0) ** 2)
    assert (traj.phase != Phase.FLIGHT).sum() > 50
    np.testing.assert_allclose(energy, apex_energy(X_STAR, params), rtol=1e-7)


@pytest.mark.parametrize("r_td, r_lo", [(0.92 * L0, L0), (L0, 0.96 * L0), (0.9 * L0, 0.95 * L0)])
def test_energy_jump_at_bottom_is_the_spring_energy_change(r_td: float, r_lo: float) -> None:
    params = P6.with_changes(damping=0.0)
    result = simulate_stride(X_STAR, Command(angle=0.33, r_td=r_td, r_lo=r_lo), params,
                             trajectory=True)
    assert result.next_apex is not None and result.trajectory is not None, result.failure
    r_b = result.diagnostics["bottom_leg_length"]
    jump = 0.5 * params.stiffness * ((r_lo - r_b) ** 2 - (r_td - r_b) ** 2)
    gained = apex_energy(result.next_apex, params) - apex_energy(X_STAR, params)
    assert abs(jump) > 1.0  # joules: a real energy change
    assert gained == pytest.approx(jump, abs=1e-9 * apex_energy(X_STAR, params))
    assert result.diagnostics["energy_bottom_jump"] == pytest.approx(jump, rel=1e-12)
    # r_b is the minimum of the leg length (bottom located between the samples around it).
    leg = result.trajectory.leg_length[:, 0]
    assert leg.min() >= r_b - 1e-12 and leg.min() == pytest.approx(r_b, abs=1e-5)


@pytest.mark.parametrize("command", [
    Command(angle=0.30, r_td=0.92 * L0, r_lo=L0, torque=3.0),
    Command(angle=0.45, r_td=L0, r_lo=L0, torque=-2.0),
    FIXED_SLIP_T,
])
def test_energy_balance_with_damping_and_torque(command: Command) -> None:
    result = simulate_stride(X_STAR, command, P6)
    assert result.next_apex is not None, result.failure
    d = result.diagnostics
    assert d["torque_work"] == pytest.approx(command.torque * (d["liftoff_angle"]
                                                               + command.angle), rel=1e-12)
    assert d["energy_dissipated"] > 1.0
    gained = apex_energy(result.next_apex, P6) - apex_energy(X_STAR, P6)
    assert gained == pytest.approx(d["energy_injected"] - d["energy_dissipated"],
                                   abs=1e-9 * apex_energy(X_STAR, P6))


@pytest.mark.parametrize("command", [FIXED_P6, FIXED_SLIP_T])
def test_two_robots_with_equal_dimensionless_parameters_give_the_same_stride(
        command: Command) -> None:
    scales_a = Scales.of(P6)
    scales_b = Scales(mass=60.0, length=0.62, gravity=9.81)
    robot_b = from_dimensionless_params(dimensionless_stiffness(P6), dimensionless_damping(P6),
                                        scales_b)
    assert robot_b.stiffness != pytest.approx(P6.stiffness, rel=0.1)
    apex_a = Apex(height=0.2, speed=1.5, position=0.4, time=0.7)
    apex_bar = apex_to_dimensionless(apex_a, scales_a)
    command_bar = command_to_dimensionless(command, scales_a)
    result_a = simulate_stride(apex_a, command, P6)
    result_b = simulate_stride(apex_from_dimensionless(apex_bar, scales_b),
                               command_from_dimensionless(command_bar, scales_b), robot_b)
    assert result_a.next_apex is not None and result_b.next_apex is not None
    next_a = apex_to_dimensionless(result_a.next_apex, scales_a)
    next_b = apex_to_dimensionless(result_b.next_apex, scales_b)
    for field in ("height", "speed", "position", "time"):
        assert getattr(next_b, field) == pytest.approx(getattr(next_a, field), rel=1e-9)
    for ev_a, ev_b in zip(result_a.events, result_b.events, strict=True):
        assert ev_a.kind == ev_b.kind
        assert ev_b.time / scales_b.time == pytest.approx(ev_a.time / scales_a.time, rel=1e-9)


# --- the verified fixed points (physics.md E, D.1) -------------------------------------------

def test_p6_fixed_point_gait_matches_the_table() -> None:
    result = simulate_stride(X_STAR, FIXED_P6, P6)
    d = result.diagnostics  # the table's gait: 26 % compression, 83 ms, 23.7 deg, 6.3 J
    assert d["bottom_compression"] == pytest.approx(0.26, abs=0.005)
    assert d["stance_time"] == pytest.approx(0.083, abs=0.0005)
    assert math.degrees(d["liftoff_angle"]) == pytest.approx(23.7, abs=0.05)
    assert d["energy_injected"] == pytest.approx(6.3, abs=0.05)
    assert d["energy_dissipated"] == pytest.approx(d["energy_injected"], rel=2e-3)


@pytest.mark.parametrize("params, command", [
    (P6, FIXED_P6),
    (P6, Command(math.radians(18.51), L0, 1.068 * L0)),
    (P6, FIXED_SLIP_T),
    (P3, Command(math.radians(28.80), 0.9059 * L0, L0)),
    (P3, Command(math.radians(26.70), L0, 1.083 * L0)),
    (P3, Command(math.radians(33.58), L0, L0, torque=5.51)),
], ids=["P6", "P6_r_lo", "P6_slip_t", "P3", "P3_r_lo", "P3_slip_t"])
def test_every_verified_fixed_point_is_periodic(params: SlipParams, command: Command) -> None:
    result = simulate_stride(X_STAR, command, params)
    assert result.next_apex is not None, result.failure
    assert result.next_apex.height == pytest.approx(X_STAR.height, rel=1e-3)
    assert result.next_apex.speed == pytest.approx(X_STAR.speed, rel=1e-3)
    assert result.next_apex.speed == result.diagnostics["liftoff_y_dot"]


def test_slip_t_gait_is_powered_by_the_hip_torque() -> None:
    result = simulate_stride(X_STAR, FIXED_SLIP_T, P6)
    assert result.next_apex is not None
    assert result.diagnostics["energy_bottom_jump"] == 0.0
    assert result.diagnostics["torque_work"] == pytest.approx(
        result.diagnostics["energy_dissipated"], rel=2e-3)
    # Torque sign: tau > 0 raises psi_dot, so less torque ends the stride slower.
    weaker = simulate_stride(X_STAR, Command(FIXED_SLIP_T.angle, L0, L0, torque=5.0), P6)
    assert weaker.next_apex is not None
    assert weaker.next_apex.speed < result.next_apex.speed - 0.01


def test_passive_damped_slip_loses_energy_every_stride() -> None:
    for angle in np.radians([16.0, 20.0, 24.0, 28.0]):
        result = simulate_stride(X_STAR, Command(float(angle), L0, L0), P6)
        assert result.next_apex is not None
        assert apex_energy(result.next_apex, P6) < 0.95 * apex_energy(X_STAR, P6)


# --- events ----------------------------------------------------------------------------------

@pytest.mark.parametrize("apex, command, params", [
    (X_STAR, FIXED_P6, P6),
    (Apex(height=0.23, speed=1.8, position=1.0, time=3.0), FIXED_SLIP_T, P6),
    (Apex(height=0.21, speed=1.3), Command(0.5, 0.93 * L0, 0.98 * L0, torque=-1.5), P3),
])
def test_event_times_agree_with_a_fine_fixed_step_reference(
        apex: Apex, command: Command, params: SlipParams) -> None:
    result = simulate_stride(apex, command, params)
    assert result.next_apex is not None, result.failure
    times, ref_apex = reference_stride(apex, command, params)
    assert [e.kind for e in result.events] == ["touchdown", "bottom", "liftoff", "apex"]
    for kind, time in event_times(result).items():  # asked: 1e-7 s; measured ~1e-13 s
        assert time == pytest.approx(times[kind], abs=1e-10), kind
    assert result.next_apex.height == pytest.approx(ref_apex.height, rel=1e-9)
    assert result.next_apex.speed == pytest.approx(ref_apex.speed, rel=1e-9)
    assert result.next_apex.position == pytest.approx(ref_apex.position, rel=1e-9)


def test_events_and_next_apex_carry_absolute_time_and_position() -> None:
    base = simulate_stride(X_STAR, FIXED_P6, P6)
    shifted = simulate_stride(Apex(X_STAR.height, X_STAR.speed, position=2.5, time=10.0),
                              FIXED_P6, P6)
    assert base.next_apex is not None and shifted.next_apex is not None
    assert shifted.next_apex.time == pytest.approx(base.next_apex.time + 10.0, abs=1e-12)
    assert shifted.next_apex.position == pytest.approx(base.next_apex.position + 2.5,
                                                       abs=1e-12)
    assert base.next_apex.position > 0.3 and base.next_apex.time > 0.2
    for a, b in zip(base.events, shifted.events, strict=True):
        assert b.time == pytest.approx(a.time + 10.0, abs=1e-12) and b.leg is None
    times = [e.time for e in base.events]
    assert times == sorted(times) and times[-1] == base.next_apex.time


def test_the_lazily_built_fields_are_those_of_an_ordinary_stride_result() -> None:
    result = simulate_stride(Apex(0.195, 1.6, position=2.0, time=3.0), FIXED_SLIP_T, P6)
    assert isinstance(result, StrideResult) and result.trajectory is None and result.contact == ()
    copied = pickle.loads(pickle.dumps(result))  # before its events and diagnostics were built
    events, diagnostics = result.events, result.diagnostics
    assert result.events is events and result.diagnostics is diagnostics  # built once
    assert [e.kind for e in events] == ["touchdown", "bottom", "liftoff", "apex"]
    assert events[-1].time == result.next_apex.time and "flight_time" in diagnostics
    assert copied == result and copied.events == events and copied.diagnostics == diagnostics
    replaced = dataclasses.replace(result, next_apex=None)
    assert replaced.next_apex is None and replaced.events == events
    assert StrideResult(**{f.name: getattr(result, f.name) for f in dataclasses.fields(result)}
                        ).diagnostics == diagnostics


def test_trajectory_does_not_change_the_stride_and_spans_it() -> None:
    plain = simulate_stride(X_STAR, FIXED_SLIP_T, P6)
    dense = simulate_stride(X_STAR, FIXED_SLIP_T, P6, trajectory=True, sample_period=5e-4)
    assert plain.trajectory is None and dense.trajectory is not None
    assert dense.next_apex == plain.next_apex and dense.events == plain.events
    traj, nxt = dense.trajectory, dense.next_apex
    assert nxt is not None
    assert np.all(np.diff(traj.time) > 0.0) and np.diff(traj.time).max() <= 5e-4 + 1e-15
    assert traj.time[0] == X_STAR.time and traj.time[-1] == nxt.time
    assert (traj.z[0], traj.y_dot[0], traj.z_dot[0]) == (X_STAR.height, X_STAR.speed, 0.0)
    assert traj.z[-1] == pytest.approx(nxt.height, abs=1e-15)
    assert traj.y[-1] == pytest.approx(nxt.position, abs=1e-15)
    assert traj.leg_length.shape == traj.hip_torque.shape == (len(traj.time), 1)
    codes = traj.phase[np.r_[True, np.diff(traj.phase) != 0]].tolist()
    assert codes == [Phase.FLIGHT, Phase.COMPRESSION, Phase.DECOMPRESSION, Phase.FLIGHT]
    stance = traj.phase != Phase.FLIGHT
    np.testing.assert_array_equal(traj.hip_torque[stance, 0], FIXED_SLIP_T.torque)
    np.testing.assert_array_equal(traj.hip_torque[~stance, 0], 0.0)
    np.testing.assert_array_equal(traj.pitch, 0.0)
    # During stance the leg is the distance from the fixed toe to the COM.
    t_td = event_times(dense)["touchdown"]
    toe = X_STAR.speed * (t_td - X_STAR.time) + L0 * math.sin(FIXED_SLIP_T.angle)
    np.testing.assert_allclose(np.hypot(traj.y[stance] - toe, traj.z[stance]),
                               traj.leg_length[stance, 0], rtol=1e-12)
    for kind in ("touchdown", "bottom", "liftoff"):  # events are sampled exactly
        assert event_times(dense)[kind] in traj.time


# --- failures --------------------------------------------------------------------------------

@pytest.mark.parametrize("apex, command, kind", [
    (Apex(0.15, 1.6), Command(0.1, L0, L0), FailureKind.NO_TOUCHDOWN),
    (Apex(0.17, 1.6), Command(-0.3, L0, L0), FailureKind.NO_BOTTOM),
    (Apex(0.20, 1.6), Command(0.3, L0, 0.5 * L0), FailureKind.NO_LIFTOFF),
    (Apex(0.20, 0.3), Command(0.05, L0, 0.162), FailureKind.NO_LIFTOFF),
    (Apex(0.07, 0.1), Command(1.2, L0, L0), FailureKind.GROUND_CONTACT),
    (Apex(0.30, 0.5), Command(0.0, 0.21 * L0, 0.21 * L0), FailureKind.LEG_COLLAPSE),
    (Apex(3.00, 0.5), Command(0.0, L0, L0), FailureKind.LEG_COLLAPSE),
    (Apex(0.20, 3.0), Command(0.05, L0, L0), FailureKind.NEGATIVE_LIFTOFF_VELOCITY),
], ids=["no_touchdown", "no_bottom", "no_liftoff_rb", "no_liftoff_stall", "ground_contact",
        "leg_collapse", "leg_collapse_drop", "negative_liftoff_velocity"])
def test_each_failure_kind(apex: Apex, command: Command, kind: FailureKind) -> None:
    result = simulate_stride(apex, command, P6, trajectory=True)
    assert result.failure is kind and result.next_apex is None and not result.ok
    assert result.events[-1].kind == "fall"
    assert all(math.isfinite(v) for v in result.diagnostics.values())
    d, traj = result.diagnostics, result.trajectory
    if kind is FailureKind.NO_TOUCHDOWN:
        assert traj is None and len(result.events) == 1
        return
    assert traj is not None and np.all(np.isfinite(traj.z)) and np.all(np.diff(traj.time) > 0)
    assert traj.time[-1] == pytest.approx(result.events[-1].time, abs=1e-15)
    leg, last = traj.leg_length[-1, 0], len(traj.time) - 1
    if kind is FailureKind.NO_BOTTOM:
        assert "bottom_leg_length" not in d and len(result.events) == 2
    elif kind is FailureKind.NO_LIFTOFF:  # at bottom already at r_lo, or stalled short of it
        extending = traj.phase == Phase.DECOMPRESSION
        assert "liftoff_angle" not in d
        assert (d["bottom_leg_length"] >= command.r_lo
                or traj.leg_length[extending, 0].max() < command.r_lo)
    elif kind is FailureKind.GROUND_CONTACT:
        assert traj.z[last] / leg < 0.05
    elif kind is FailureKind.LEG_COLLAPSE:
        assert leg < 0.2 * L0
    else:
        assert d["liftoff_z_dot"] <= 0.0 and traj.z_dot[last] <= 0.0


# --- properties over random valid inputs ----------------------------------------------------

@settings(max_examples=300, deadline=None)
@given(height=st.floats(0.01, 1.0), speed=st.floats(-3.0, 5.0), angle=st.floats(-1.5, 1.5),
       r_td=st.floats(0.02, 0.35), r_lo=st.floats(0.02, 0.35), torque=st.floats(-40.0, 40.0),
       stiffness=st.floats(300.0, 1e5), damping=st.floats(0.0, 400.0),
       trajectory=st.booleans())
def test_any_valid_input_gives_a_finite_apex_or_a_typed_failure(
        height: float, speed: float, angle: float, r_td: float, r_lo: float, torque: float,
        stiffness: float, damping: float, trajectory: bool) -> None:
    apex = Apex(height=height, speed=speed, position=0.1, time=1.0)
    params = P6.with_changes(stiffness=stiffness, damping=damping)
    result = simulate_stride(apex, Command(angle, r_td, r_lo, torque), params,
                             trajectory=trajectory)
    assert all(math.isfinite(v) for v in result.diagnostics.values())
    times = [e.time for e in result.events]
    assert all(math.isfinite(t) for t in times) and times == sorted(times)
    if result.next_apex is None:
        assert isinstance(result.failure, FailureKind)
        assert result.events[-1].kind == "fall"
    else:
        assert result.failure is None
        assert [e.kind for e in result.events] == ["touchdown", "bottom", "liftoff", "apex"]
        nxt = result.next_apex
        assert nxt.height > 0.0 and nxt.time > apex.time
        assert all(math.isfinite(v) for v in (nxt.height, nxt.speed, nxt.position))
    if result.trajectory is not None:
        traj = result.trajectory
        for name in ("y", "z", "y_dot", "z_dot", "leg_length"):
            assert np.all(np.isfinite(getattr(traj, name))), name


# --- The proportional torque law (the traction input set) -----------------------------------

TRACTION = Command(angle=math.radians(26.69), r_td=L0, r_lo=L0, torque=2.43,
                   torque_law="proportional")


def test_proportional_torque_follows_the_radial_leg_force() -> None:
    """tau(t) = tau_cmd F_r(t) / (m g) along the trajectory; zero torque is the passive SLIP."""
    result = simulate_stride(X_STAR, TRACTION, P6, trajectory=True)
    assert result.next_apex is not None and result.trajectory is not None
    traj = result.trajectory
    stance = traj.phase != Phase.FLIGHT
    r = traj.leg_length[stance, 0]
    r_dot = np.gradient(r, traj.time[stance])
    radial = P6.stiffness * (L0 - r) - P6.damping * r_dot
    expected = TRACTION.torque * radial / (P6.mass * P6.gravity)
    torque = traj.hip_torque[stance, 0]
    assert np.max(np.abs(torque - expected)) < 0.02 * np.max(np.abs(expected))
    assert torque.max() > 3.0 * TRACTION.torque  # the radial force peaks at several m g
    passive = Command(TRACTION.angle, L0, L0)
    zero = simulate_stride(X_STAR, Command(TRACTION.angle, L0, L0, 0.0, "proportional"), P6)
    assert zero.next_apex == simulate_stride(X_STAR, passive, P6).next_apex


def test_proportional_torque_work_closes_the_energy_books() -> None:
    """torque_work from the energy balance equals the integral of tau d(psi) sampled along
    the stance, and a positive torque powers the stride."""
    result = simulate_stride(X_STAR, TRACTION, P6, trajectory=True)
    assert result.trajectory is not None
    traj = result.trajectory
    stance = traj.phase != Phase.FLIGHT
    psi = np.arctan2(traj.y[stance] - traj.y[stance][0] - L0 * math.sin(TRACTION.angle),
                     traj.z[stance])
    torque = traj.hip_torque[stance, 0]
    sampled = float(np.sum(0.5 * (torque[1:] + torque[:-1]) * np.diff(psi)))
    work = result.diagnostics["torque_work"]
    assert work > 0.0
    assert work == pytest.approx(sampled, rel=0.02)


def test_the_compiled_next_apex_is_the_object_apis() -> None:
    """`next_apex_kernel` (what the compiled dead-beat solve calls) gives exactly the next apex
    of `simulate_stride`, or its failure, on completed strides of both torque laws and on
    failed ones."""
    from pronk_ros.core.slip import KERNEL_FAILURES, model_vector, next_apex_kernel

    cases = [(X_STAR, FIXED_P6), (X_STAR, FIXED_SLIP_T), (X_STAR, TRACTION),
             (Apex(0.23, 1.8), FIXED_P6), (Apex(0.15, 1.6), Command(0.1, L0, L0)),
             (Apex(0.20, 1.6), Command(0.3, L0, 0.5 * L0)),
             (Apex(0.20, 3.0), Command(0.05, L0, L0))]
    completed = 0
    for apex, command in cases:
        result = simulate_stride(apex, command, P6)
        z, yd, status = next_apex_kernel(apex.height, apex.speed, command.angle, command.r_td,
                                         command.r_lo, command.torque,
                                         model_vector(P6, command.torque_law))
        assert KERNEL_FAILURES[status] == result.failure
        if result.next_apex is None:
            assert math.isnan(z) and math.isnan(yd)
        else:
            completed += 1
            assert (z, yd) == (result.next_apex.height, result.next_apex.speed)
    assert completed == 4
