"""The approximate analytic stance map: closed form vs its own ODEs, structure, plant accuracy."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pronk_ros.core.approximate_map import (
    ACCURACY_TORQUES,
    ACCURACY_TRACTION_TORQUES,
    VARIANTS,
    AccuracyRow,
    ApproximateMap,
    StancePass,
    StancePhase,
    command_sensitivity,
    format_accuracy_table,
    map_accuracy,
    predict_apex,
    stance_phase_state,
    stiffness_sensitivity,
)
from pronk_ros.core.errors import InvalidParameterError, InvalidStateError
from pronk_ros.core.parameters import SlipParams, nominal_slip
from pronk_ros.core.states import Apex, Command, FailureKind

L0 = 0.175
P6 = nominal_slip("P6")
P3 = nominal_slip("P3")
X_STAR = Apex(height=0.195, speed=1.6)
#: The plant's fixed-point commands at X* (physics.md E, r_lo > r_td rows).
FIXED_P6 = Command(angle=math.radians(19.82), r_td=0.9219 * L0, r_lo=L0)
FIXED_P3 = Command(angle=math.radians(28.80), r_td=0.9059 * L0, r_lo=L0)
#: The SLIP-T plant's fixed-point commands at X* (physics.md D.1, E).
TORQUE_P6 = Command(angle=math.radians(26.17), r_td=L0, r_lo=L0, torque=7.0)
TORQUE_P3 = Command(angle=math.radians(33.58), r_td=L0, r_lo=L0, torque=5.51)

CASES = [
    (P6, X_STAR, FIXED_P6),
    (P3, X_STAR, FIXED_P3),
    (P6, Apex(0.21, 1.45), Command(math.radians(12.0), 0.95 * L0, L0)),
    (P6, Apex(0.186, 1.78), Command(math.radians(38.0), 0.9 * L0, L0)),
    (P3, Apex(0.25, 1.9), Command(math.radians(30.0), L0, 0.97 * L0)),
    (SlipParams(damping=0.0), X_STAR, Command(math.radians(20.0), L0, L0)),
    (P6, X_STAR, TORQUE_P6),
    (P3, X_STAR, TORQUE_P3),
    (P6, Apex(0.2, 1.5), Command(math.radians(20.0), 0.95 * L0, L0, torque=-4.0)),
]
TORQUE_CASES = [i for i, (_, _, command) in enumerate(CASES) if command.torque != 0.0]


def _phase_ode(phase: StancePhase, params: SlipParams, *, compression: bool):
    """The approximate stance ODE of one phase, before its closed-form solution (physics.md C)."""
    k_m = params.stiffness / params.mass
    b_m = params.damping / params.mass
    g = params.gravity
    pi_, r_c, rho, c_g = phase.momentum, phase.centre, phase.rest_length, phase.gravity_factor

    def rhs(_t: float, y: np.ndarray) -> list[float]:
        r, rd, _psi, _area = y
        centrifugal = pi_ * pi_ * (4.0 * r_c - 3.0 * r) / r_c**4  # first-order pi^2/r^3
        rdd = centrifugal - k_m * (r - rho) - b_m * rd - g * c_g
        psid = pi_ * (3.0 * r_c - 2.0 * r) / r_c**3  # first-order pi/r^2
        return [rd, rdd, psid, r]

    if compression:
        def event(_t: float, y: np.ndarray) -> float:
            return y[1]
    else:
        def event(_t: float, y: np.ndarray) -> float:
            return y[0] - rho
    event.terminal = True  # type: ignore[attr-defined]
    event.direction = 1.0  # type: ignore[attr-defined]
    y0 = [phase.start_radius, phase.start_rate, phase.start_angle, 0.0]
    sol = solve_ivp(rhs, (0.0, 1.0), y0, method="DOP853", rtol=1e-13, atol=1e-15,
                    events=event, dense_output=True)
    assert sol.status == 1, "the phase event was not reached"
    return sol


def _close(a: float, b: float, tol: float = 1e-8) -> bool:
    return abs(a - b) <= tol * max(1.0, abs(b))


@pytest.mark.parametrize("variant", sorted(VARIANTS))
@pytest.mark.parametrize("case", range(len(CASES)))
def test_closed_form_matches_integrated_approximate_odes(variant: str, case: int) -> None:
    params, apex, command = CASES[case]
    prediction = predict_apex(apex, command, params, variant=variant)  # type: ignore[arg-type]
    assert prediction.ok, prediction.failure
    assert len(prediction.passes) == VARIANTS[variant][0] + 1
    for stance in prediction.passes:
        for phase, compression in ((stance.compression, True), (stance.decompression, False)):
            sol = _phase_ode(phase, params, compression=compression)
            t_end = sol.t_events[0][0]
            r, rd, psi, area = sol.y_events[0][0]
            scale = phase.duration
            assert abs(t_end - phase.duration) <= 1e-8 * scale
            assert _close(r, phase.end_radius) and _close(rd, phase.end_rate)
            assert _close(psi, phase.end_angle)
            assert _close(area / t_end, phase.mean_radius)
            for t in np.linspace(0.0, t_end, 7):
                expected = sol.sol(t)[:3]
                got = stance_phase_state(phase, float(t), params)
                assert all(_close(x, y) for x, y in zip(got, expected, strict=True))
    # Step 5 on the integrated lift-off state reproduces the predicted apex.
    last = prediction.passes[-1].decompression
    sol = _phase_ode(last, params, compression=False)
    r_lo, rd_lo, psi_lo, _ = sol.y_events[0][0]
    r_psid = prediction.passes[-1].liftoff_momentum / r_lo
    zd = rd_lo * math.cos(psi_lo) - r_psid * math.sin(psi_lo)
    yd = rd_lo * math.sin(psi_lo) + r_psid * math.cos(psi_lo)
    z = r_lo * math.cos(psi_lo) + zd * zd / (2.0 * params.gravity)
    assert prediction.next_apex is not None
    assert _close(prediction.next_apex.height, z) and _close(prediction.next_apex.speed, yd)


def _touchdown_pass_inputs(apex: Apex, command: Command, params: SlipParams):
    z_td = command.r_td * math.cos(command.angle)
    zd = -math.sqrt(2.0 * params.gravity * (apex.height - z_td))
    psi = -command.angle
    rd = apex.speed * math.sin(psi) + zd * math.cos(psi)
    pi_td = command.r_td * (apex.speed * math.cos(psi) - zd * math.sin(psi))
    return psi, rd, pi_td


def _duration(stance: StancePass) -> float:
    return stance.compression.duration + stance.decompression.duration


def _corrected(previous: StancePass, psi0: float, pi_td: float, g: float, tau_m: float = 0.0):
    """Step 4 restated from physics.md C, with the torque impulse of the module docstring:
    the phase momenta of the next pass and gravity's share of its lift-off momentum change."""
    c, d = previous.compression, previous.decompression
    t_s = _duration(previous)
    mean_r = (c.duration * c.mean_radius + d.duration * d.mean_radius) / t_s
    gravity = g * mean_r * t_s * (math.cos(psi0) - math.cos(d.end_angle)) / (d.end_angle - psi0)
    dp = gravity + tau_m * t_s
    dp_c = c.duration / t_s * dp
    dp_d = d.duration / t_s * dp
    return pi_td + dp_c / 2.0, pi_td + dp_c + dp_d / 2.0, gravity


def _mean_cos(a: float, b: float) -> float:
    return (math.sin(b) - math.sin(a)) / (b - a)


@pytest.mark.parametrize("variant", sorted(VARIANTS))
@pytest.mark.parametrize("case", [0, *TORQUE_CASES])
def test_passes_follow_the_recipe_of_each_variant(variant: str, case: int) -> None:
    params, apex, command = CASES[case]
    tau_m = command.torque / params.mass
    prediction = predict_apex(apex, command, params, variant=variant)  # type: ignore[arg-type]
    psi0, rd0, pi_td = _touchdown_pass_inputs(apex, command, params)
    first = prediction.passes[0]
    # The first pass holds p_td; its lift-off momentum has the torque impulse of its stance.
    assert first.liftoff_momentum == pytest.approx(pi_td + tau_m * _duration(first), rel=1e-13)
    assert first.compression.start_angle == pytest.approx(psi0, abs=1e-15)
    assert first.compression.start_rate == pytest.approx(rd0, rel=1e-14)
    for phase, rho in ((first.compression, command.r_td), (first.decompression, command.r_lo)):
        assert phase.momentum == pytest.approx(pi_td, rel=1e-14)
        assert (phase.centre, phase.gravity_factor, phase.rest_length) == (rho, 1.0, rho)
    for previous, current in zip(prediction.passes, prediction.passes[1:], strict=False):
        pi_c, pi_d, gravity = _corrected(previous, psi0, pi_td, params.gravity, tau_m)
        assert current.compression.momentum == pytest.approx(pi_c, rel=1e-12)
        assert current.decompression.momentum == pytest.approx(pi_d, rel=1e-12)
        pi_lo = pi_td + gravity + tau_m * _duration(current)
        assert current.liftoff_momentum == pytest.approx(pi_lo, rel=1e-12)
        pc, pd = previous.compression, previous.decompression
        if variant == "v3":
            assert current.compression.centre == pc.mean_radius
            assert current.decompression.centre == pd.mean_radius
            assert current.compression.gravity_factor == pytest.approx(
                _mean_cos(pc.start_angle, pc.end_angle), rel=1e-12)
            assert current.decompression.gravity_factor == pytest.approx(
                _mean_cos(pd.start_angle, pd.end_angle), rel=1e-12)
        else:
            assert current.compression.centre == command.r_td
            assert current.decompression.centre == command.r_lo
            assert current.compression.gravity_factor == 1.0


def test_gravity_correction_vanishes_for_a_symmetric_stance() -> None:
    # Without damping and with r_td = r_lo the stance of the corrected map is near-symmetric.
    params = SlipParams(damping=0.0)
    prediction = predict_apex(X_STAR, Command(math.radians(20.0), L0, L0), params, variant="v1")
    first, second = prediction.passes
    asymmetry = first.decompression.end_angle + first.compression.start_angle
    change = second.liftoff_momentum - first.liftoff_momentum
    assert abs(change) < 0.05 * abs(first.liftoff_momentum)
    assert math.copysign(1.0, change) == math.copysign(1.0, asymmetry)


def test_undamped_v0_stance_returns_the_touchdown_speed() -> None:
    # Without damping and with r_td = r_lo, V0's radial motion is a conservative linear
    # oscillator and p is constant, so the speed at lift-off equals the speed at touchdown.
    params = SlipParams(damping=0.0)
    command = Command(math.radians(22.0), L0, L0)
    out = predict_apex(X_STAR, command, params, variant="v0")
    assert out.next_apex is not None
    g = params.gravity
    psi_lo = out.passes[-1].decompression.end_angle
    touchdown = X_STAR.speed**2 + 2.0 * g * (X_STAR.height - L0 * math.cos(command.angle))
    liftoff = out.next_apex.speed**2 + 2.0 * g * (out.next_apex.height - L0 * math.cos(psi_lo))
    assert liftoff == pytest.approx(touchdown, rel=1e-12)


def test_scalar_entry_point_matches_object_api_and_applies_bias() -> None:
    fmap = ApproximateMap(P6).with_output_bias(-0.05, X_STAR)
    z, yd, failure = fmap(X_STAR.height, X_STAR.speed, FIXED_P6.angle, FIXED_P6.r_td,
                          FIXED_P6.r_lo)
    plain = ApproximateMap(P6).predict(X_STAR, FIXED_P6).next_apex
    biased = fmap.predict(X_STAR, FIXED_P6).next_apex
    assert failure is None and plain is not None and biased is not None
    assert (z, yd) == (biased.height, biased.speed)
    assert z == pytest.approx(plain.height - 0.05 * X_STAR.height, abs=1e-15)
    assert yd == pytest.approx(plain.speed - 0.05 * X_STAR.speed, abs=1e-15)


@pytest.mark.parametrize("torque", [0.0, 6.0])
def test_map_depends_on_stiffness_and_mass_only_through_their_ratio(torque: float) -> None:
    a = ApproximateMap(P6)(0.2, 1.55, 0.35, 0.16, L0, torque)
    b = ApproximateMap(P6.with_changes(stiffness=2.0 * P6.stiffness, mass=2.0 * P6.mass,
                                       damping=2.0 * P6.damping))(0.2, 1.55, 0.35, 0.16, L0,
                                                                  2.0 * torque)
    assert a[0] == pytest.approx(b[0], rel=1e-13) and a[1] == pytest.approx(b[1], rel=1e-13)


@pytest.mark.parametrize("torque", [0.0, 6.0])
def test_map_is_invariant_under_the_dimensionless_scaling(torque: float) -> None:
    from pronk_ros.core.dimensionless import Scales, to_dimensionless_params

    scales = Scales.of(P6)
    unit = ApproximateMap(to_dimensionless_params(P6))
    si = ApproximateMap(P6)(0.2, 1.55, 0.35, 0.16, L0, torque)
    dl = unit(0.2 / L0, 1.55 / scales.speed, 0.35, 0.16 / L0, 1.0, torque / scales.torque)
    assert dl[0] * L0 == pytest.approx(si[0], rel=1e-12)
    assert dl[1] * scales.speed == pytest.approx(si[1], rel=1e-12)


def test_v0_feels_the_torque_only_through_the_impulse_at_liftoff() -> None:
    passive = predict_apex(X_STAR, Command(TORQUE_P6.angle, L0, L0), P6, variant="v0")
    driven = predict_apex(X_STAR, TORQUE_P6, P6, variant="v0")
    assert passive.ok and driven.ok
    (a,), (b,) = passive.passes, driven.passes
    assert a.compression == b.compression and a.decompression == b.decompression
    impulse = TORQUE_P6.torque / P6.mass * _duration(b)
    assert b.liftoff_momentum - a.liftoff_momentum == pytest.approx(impulse, rel=1e-12)


@pytest.mark.parametrize("variant", ["v1", "v3"])
def test_torque_response_matches_the_slip_t_plant(variant: str) -> None:
    """d(next apex)/d tau at the SLIP-T fixed point: forward torque speeds the robot up, and the
    map's slope is the plant's to a few percent (what the dead-beat solve relies on)."""
    from pronk_ros.core.slip import simulate_stride

    def apex_at(torque: float, predictor: str) -> tuple[float, float]:
        command = Command(TORQUE_P6.angle, L0, L0, torque)
        if predictor == "plant":
            nxt = simulate_stride(X_STAR, command, P6).next_apex
            assert nxt is not None
            return nxt.height, nxt.speed
        z, yd, failure = ApproximateMap(P6, variant)(X_STAR.height, X_STAR.speed,  # type: ignore[arg-type]
                                                     command.angle, L0, L0, torque)
        assert failure is None
        return z, yd

    h = 0.5
    slopes = {}
    for predictor in ("plant", "map"):
        (zu, yu), (zd, yd) = apex_at(7.0 + h, predictor), apex_at(7.0 - h, predictor)
        slopes[predictor] = ((zu - zd) / (2 * h), (yu - yd) / (2 * h))
    assert slopes["plant"][1] > 0.0 and slopes["map"][1] > 0.0
    assert slopes["map"][1] == pytest.approx(slopes["plant"][1], rel=0.05)
    # The height slope is smaller relative to z* than the speed slope relative to ydot*:
    # torque controls speed better than height (physics.md D.1); the map agrees in sign.
    assert abs(slopes["plant"][0]) / 0.195 < slopes["plant"][1] / 1.6
    assert math.copysign(1.0, slopes["map"][0]) == math.copysign(1.0, slopes["plant"][0])


@pytest.mark.parametrize(("apex", "command", "kind"), [
    (Apex(0.15, 1.6), Command(0.1, L0, L0), FailureKind.NO_TOUCHDOWN),
    (Apex(0.18, 1.0), Command(math.radians(5.0), L0, 0.8 * L0), FailureKind.NO_LIFTOFF),
    (Apex(0.195, 0.3), Command(math.radians(40.0), L0, L0),
     FailureKind.NEGATIVE_LIFTOFF_VELOCITY),
    (Apex(0.195, 1.6), Command(math.radians(89.0), L0, L0), FailureKind.GROUND_CONTACT),
    (Apex(0.16, 1.6), Command(-0.5, L0, L0), FailureKind.NO_BOTTOM),
])
def test_failed_strides_are_typed_never_nan(apex: Apex, command: Command,
                                            kind: FailureKind) -> None:
    for variant in VARIANTS:
        out = predict_apex(apex, command, P6, variant=variant)  # type: ignore[arg-type]
        assert out.failure is kind and out.next_apex is None


def test_overdamped_leg_is_reported() -> None:
    params = P6.with_changes(damping=2.5 * math.sqrt(P6.stiffness * P6.mass))
    out = predict_apex(X_STAR, FIXED_P6, params)
    assert out.failure is FailureKind.OVERDAMPED


def test_leg_collapse_is_reported() -> None:
    soft = P6.with_changes(stiffness=800.0, damping=0.0)
    out = predict_apex(Apex(0.5, 1.0), Command(0.05, L0, L0), soft)
    assert out.failure is FailureKind.LEG_COLLAPSE


def test_invalid_map_configuration_is_rejected() -> None:
    with pytest.raises(InvalidParameterError, match="variant"):
        ApproximateMap(P6, "v2")  # type: ignore[arg-type]
    with pytest.raises(InvalidParameterError, match="bias_height"):
        ApproximateMap(P6, bias_height=math.nan)


def test_stiffness_sensitivity_matches_the_verified_value_and_a_fine_difference() -> None:
    # physics.md F: at P6, X* and its dead-beat command, S = (+1.06e-5 m, -2.97e-5 m/s) per N/m;
    # the plant's fixed-point command is within a degree of it.
    fmap = ApproximateMap(P6)
    s = stiffness_sensitivity(fmap, X_STAR, FIXED_P6)
    assert s.height == pytest.approx(1.06e-5, rel=0.1)
    assert s.speed == pytest.approx(-2.97e-5, rel=0.1)
    fine = stiffness_sensitivity(fmap, X_STAR, FIXED_P6, relative_step=1e-6)
    assert fine.height == pytest.approx(s.height, rel=1e-5)
    assert fine.speed == pytest.approx(s.speed, rel=1e-5)


def test_sensitivities_pass_the_hip_torque_through_the_map() -> None:
    fmap = ApproximateMap(P6)
    s = stiffness_sensitivity(fmap, X_STAR, TORQUE_P6)
    k, delta = P6.stiffness, 1e-4 * P6.stiffness
    args = (X_STAR.height, X_STAR.speed, TORQUE_P6.angle, L0, L0, TORQUE_P6.torque)
    up = ApproximateMap(P6.with_changes(stiffness=k + delta))(*args)
    down = ApproximateMap(P6.with_changes(stiffness=k - delta))(*args)
    assert s.height == ((up[0] - down[0]) / (2 * delta))
    assert s.speed == ((up[1] - down[1]) / (2 * delta))
    passive = stiffness_sensitivity(fmap, X_STAR, Command(TORQUE_P6.angle, L0, L0))
    assert abs(s.speed - passive.speed) > 0.05 * abs(s.speed)
    jac = command_sensitivity(fmap, X_STAR, TORQUE_P6).matrix
    h = 1e-6
    plus = fmap(X_STAR.height, X_STAR.speed, TORQUE_P6.angle + h, L0, L0, TORQUE_P6.torque)
    minus = fmap(X_STAR.height, X_STAR.speed, TORQUE_P6.angle - h, L0, L0, TORQUE_P6.torque)
    assert jac[1, 0] == pytest.approx((plus[1] - minus[1]) / (2 * h), rel=1e-12)


def test_command_sensitivity_matches_a_wider_difference() -> None:
    fmap = ApproximateMap(P6)
    a = command_sensitivity(fmap, X_STAR, FIXED_P6).matrix
    b = command_sensitivity(fmap, X_STAR, FIXED_P6, step=1e-4).matrix
    assert a.shape == (2, 3)
    np.testing.assert_allclose(a, b, rtol=1e-5)
    # A steeper touchdown angle slows the robot down.
    assert a[1, 0] < 0.0


def test_sensitivity_at_a_failed_stride_raises_a_typed_error() -> None:
    with pytest.raises(InvalidStateError, match="no_touchdown"):
        command_sensitivity(ApproximateMap(P6), Apex(0.15, 1.6), Command(0.1, L0, L0))


@pytest.fixture(scope="module")
def accuracy() -> dict[str, dict[tuple[str, str], AccuracyRow]]:
    tables = {}
    for reading in ("P6", "P3"):
        rows = map_accuracy(nominal_slip(reading))  # type: ignore[arg-type]
        print("\n" + format_accuracy_table(rows, f"map vs plant, operating point, {reading}"))
        tables[reading] = {(r.variant, r.subset): r for r in rows}
    return tables


@pytest.mark.parametrize(("reading", "bound"), [("P6", 0.01), ("P3", 0.025)])
def test_v3_tracks_the_plant_near_the_operating_point(accuracy, reading: str,
                                                      bound: float) -> None:
    row = accuracy[reading][("v3", "near-periodic")]
    assert row.count >= 50 and row.map_failures == 0
    assert row.mean_height < bound and row.mean_speed < bound


@pytest.mark.parametrize("reading", ["P6", "P3"])
def test_without_gravity_correction_the_map_is_visibly_worse(accuracy, reading: str) -> None:
    table = accuracy[reading]
    v0, v3 = table[("v0", "near-periodic")], table[("v3", "near-periodic")]
    assert v0.mean_height > 2.0 * v3.mean_height and v0.mean_speed > 2.0 * v3.mean_speed
    # physics.md H: V0's worst speed error is 29-37 % on the plausible strides.
    worst_v0 = table[("v0", "all plausible")].max_speed
    assert worst_v0 > 0.25 > table[("v3", "all plausible")].max_speed


def test_source_faithful_v1_sits_between_at_p6(accuracy) -> None:
    table = accuracy["P6"]
    v0, v1, v3 = (table[(v, "near-periodic")] for v in ("v0", "v1", "v3"))
    assert v3.mean_speed < v1.mean_speed < v0.mean_speed
    assert v3.mean_height < v1.mean_height < v0.mean_height


def test_accuracy_table_formats_every_row(accuracy) -> None:
    rows = tuple(accuracy["P6"].values())
    text = format_accuracy_table(rows, "title")
    assert text.splitlines()[0] == "title" and len(text.splitlines()) == len(rows) + 2
    assert "v3      near-periodic" in text


@pytest.fixture(scope="module")
def torque_accuracy() -> dict[str, dict[tuple[str, str], AccuracyRow]]:
    """The map against the SLIP-T plant around its operating point (r_td = r_lo = l0)."""
    tables = {}
    for reading in ("P6", "P3"):
        rows = map_accuracy(nominal_slip(reading),  # type: ignore[arg-type]
                            variants=("v1", "v3"), leg_lengths=((1.0, 1.0),),
                            torques=ACCURACY_TORQUES)
        print("\n" + format_accuracy_table(rows, f"map vs SLIP-T plant, {reading}"))
        tables[reading] = {(r.variant, r.subset): r for r in rows}
    return tables


@pytest.mark.parametrize(("reading", "mean", "worst"), [("P6", 0.0125, 0.02),
                                                        ("P3", 0.025, 0.04)])
def test_v3_tracks_the_slip_t_plant_near_its_operating_point(torque_accuracy, reading: str,
                                                             mean: float,
                                                             worst: float) -> None:
    row = torque_accuracy[reading][("v3", "near-periodic")]
    assert row.count >= 50 and row.map_failures == 0
    assert row.mean_height < mean and row.mean_speed < mean
    assert row.max_height < worst and row.max_speed < worst


def test_v3_beats_v1_on_the_slip_t_speed_and_at_p3(torque_accuracy) -> None:
    p6, p3 = torque_accuracy["P6"], torque_accuracy["P3"]
    assert p6[("v3", "near-periodic")].mean_speed < p6[("v1", "near-periodic")].mean_speed
    assert p6[("v1", "near-periodic")].mean_speed < 0.02
    for subset in ("near-periodic", "all plausible"):
        v1, v3 = p3[("v1", subset)], p3[("v3", subset)]
        assert v3.mean_height < v1.mean_height and v3.mean_speed < v1.mean_speed


def test_v3_tracks_the_proportional_torque_plant_near_its_operating_point() -> None:
    """The traction input set's template (tau = tau_cmd F_r / (m g)), P6, r_td = r_lo = l0.
    Measured: mean/max e_z 1.46/3.46 %, e_ydot 0.28/0.93 % (near-periodic, 155 strides)."""
    rows = map_accuracy(P6, variants=("v3",), leg_lengths=((1.0, 1.0),),
                        torques=ACCURACY_TRACTION_TORQUES, torque_law="proportional")
    print("\n" + format_accuracy_table(rows, "map vs the proportional-torque plant, P6"))
    row = {r.subset: r for r in rows}["near-periodic"]
    assert row.count >= 100 and row.map_failures == 0
    assert row.mean_height < 0.02 and row.max_height < 0.04
    assert row.mean_speed < 0.005 and row.max_speed < 0.015


def test_a_map_refuses_a_command_of_the_other_torque_law() -> None:
    traction = Command(math.radians(26.69), L0, L0, 2.43, "proportional")
    with pytest.raises(InvalidParameterError, match="proportional torque command"):
        ApproximateMap(P6).predict(X_STAR, traction)
    prediction = ApproximateMap(P6, torque_law="proportional").predict(X_STAR, traction)
    assert prediction.ok
    with pytest.raises(InvalidParameterError, match="torque_law"):
        ApproximateMap(P6, torque_law="linear")  # type: ignore[arg-type]
