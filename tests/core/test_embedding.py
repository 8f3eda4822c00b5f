"""Flight leg placement, template gains and the box-constrained least squares (embedding.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import lsq_linear

from pronk_ros.core import slimpod
from pronk_ros.core.closed_loop import run_closed_loop
from pronk_ros.core.embedding import (
    MAX_PLACEMENT_PITCH_BIAS,
    WS_A,
    WS_COLUMNS,
    WS_PENALTY,
    WS_SHIFT,
    EmbeddingMode,
    EmbeddingSettings,
    box_least_squares,
    cone_torque_interval,
    placed_leg_angle,
    touchdown_leg_angle,
    traction_split_penalty,
)
from pronk_ros.core.errors import InvalidParameterError
from pronk_ros.core.experiments import paper_scenario
from pronk_ros.core.parameters import nominal_slimpod


def _objective(a: np.ndarray, b: np.ndarray, w: np.ndarray, lam: float, x: np.ndarray) -> float:
    return float(np.sum((w * (a @ x - b)) ** 2) + lam * np.sum(x**2))


def random_problem(rng: np.random.Generator
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, float, np.ndarray]:
    """A random box least squares (A, b, W, lambda, limit, active columns), ~1 in 5 columns
    inactive."""
    a = rng.normal(size=(3, 3))
    b = 3.0 * rng.normal(size=3)
    w = rng.uniform(0.1, 3.0, size=3)
    lam = 10.0 ** rng.uniform(-6.0, 0.0)
    limit = rng.uniform(0.1, 2.0)
    active = rng.random(3) < 0.8
    return a, b, w, lam, limit, active


def test_box_least_squares_matches_scipy_bounded_solver() -> None:
    """Cross-check against scipy's BVLS on random problems, some columns inactive."""
    rng = np.random.default_rng(7)
    for _ in range(300):
        a, b, w, lam, limit, active = random_problem(rng)
        x = box_least_squares(a, b, w, lam, limit, active)
        assert np.all(x[~active] == 0.0)
        assert np.all(np.abs(x) <= limit * (1.0 + 1e-12))
        cols = np.flatnonzero(active)
        if not cols.size:
            continue
        stacked = np.vstack([w[:, None] * a[:, cols], math.sqrt(lam) * np.eye(cols.size)])
        rhs = np.concatenate([w * b, np.zeros(cols.size)])
        ref = lsq_linear(stacked, rhs, bounds=(-limit, limit), method="bvls", tol=1e-14).x
        got = _objective(a[:, cols], b, w, lam, x[cols])
        best = _objective(a[:, cols], b, w, lam, ref)
        assert got <= best + 1e-10 * (1.0 + best)
        np.testing.assert_allclose(x[cols], ref, atol=1e-6)


def test_box_least_squares_interior_solution_solves_normal_equations() -> None:
    a = np.array([[1.0, 0.2, 0.0], [0.0, 1.0, 0.3], [0.1, 0.0, 1.0]])
    b = np.array([0.3, -0.2, 0.1])
    w = np.array([3.0, 1.0, 3.0])
    lam = 1e-3
    x = box_least_squares(a, b, w, lam, 10.0)
    normal = a.T @ np.diag(w**2) @ a + lam * np.eye(3)
    np.testing.assert_allclose(normal @ x, a.T @ np.diag(w**2) @ b, rtol=1e-12, atol=1e-14)


def test_box_least_squares_saturates_at_the_bound() -> None:
    x = box_least_squares(np.eye(3), [5.0, -5.0, 0.5], [1.0, 1.0, 1.0], 0.0, 1.0)
    np.testing.assert_allclose(x, [1.0, -1.0, 0.5], rtol=1e-12)


def _split_penalty(a: np.ndarray, passive: np.ndarray, active: np.ndarray, weight: float,
                   ratio: float) -> tuple[np.ndarray, np.ndarray]:
    """traction_split_penalty's (P, s) for wrench matrix a and the legs' passive e_i."""
    ws = np.zeros((3, WS_COLUMNS))
    ws[:, WS_A:WS_A + 3] = a
    ws[:, WS_SHIFT] = passive
    traction_split_penalty(ws, active, weight, ratio)
    return ws[:, WS_PENALTY:WS_PENALTY + 3].copy(), ws[:, WS_SHIFT].copy()


def test_traction_split_penalty_is_each_legs_departure_from_the_common_ratio() -> None:
    """x^T P x - 2 s^T x is w^2 |e - mean(e)|^2 over the legs in contact (up to a constant),
    e_i = F_y,i - rho F_z,i: zero when every toe has one ratio, and with one leg in contact."""
    rng = np.random.default_rng(3)
    for _ in range(50):
        a, passive = rng.normal(size=(3, 3)), rng.normal(size=3)
        active = rng.random(3) < 0.8
        weight, ratio = rng.uniform(0.1, 3.0), rng.uniform(-0.8, 0.8)
        p, s = _split_penalty(a, passive, active, weight, ratio)
        np.testing.assert_allclose(p, p.T, atol=1e-15)
        assert np.linalg.eigvalsh(p).min() >= -1e-12

        c = a[0] - ratio * a[1]
        for x in rng.normal(size=(4, 3)):
            x = np.where(active, x, 0.0)
            departure = [(passive + y * c)[active] for y in (x, 0.0 * x)]
            cost = [weight**2 * np.sum((e - e.mean()) ** 2) if e.size else 0.0
                    for e in departure]
            assert x @ p @ x - 2.0 * s @ x == pytest.approx(cost[0] - cost[1], abs=1e-10)
    one = np.array([False, True, False])
    p, s = _split_penalty(rng.normal(size=(3, 3)), rng.normal(size=3), one, 2.0, 0.3)
    assert not p.any() and not s.any()


def test_box_least_squares_with_a_penalty_matches_scipy_bounded_solver() -> None:
    """The split penalty enters the solve as the further rows w (I - J/n) (C x + e_passive)."""
    rng = np.random.default_rng(11)
    for _ in range(100):
        a, b, w, lam, limit, active = random_problem(rng)
        cols = np.flatnonzero(active)
        if not cols.size:
            continue
        passive, weight, ratio = rng.normal(size=3), rng.uniform(0.1, 3.0), rng.uniform(-0.8, 0.8)
        x = box_least_squares(a, b, w, lam, limit, active,
                              penalty=_split_penalty(a, passive, active, weight, ratio))
        centring = np.eye(cols.size) - 1.0 / cols.size
        c = np.diag((a[0] - ratio * a[1])[cols])
        stacked = np.vstack([w[:, None] * a[:, cols], math.sqrt(lam) * np.eye(cols.size),
                             weight * centring @ c])
        rhs = np.concatenate([w * b, np.zeros(cols.size),
                              -weight * centring @ passive[cols]])
        ref = lsq_linear(stacked, rhs, bounds=(-limit, limit), method="bvls", tol=1e-14).x
        np.testing.assert_allclose(x[cols], ref, atol=1e-6)


def test_box_least_squares_rejects_wrong_shape() -> None:
    with pytest.raises(ValueError, match="shape"):
        box_least_squares(np.eye(2), [0.0, 0.0], [1.0, 1.0], 1e-3, 1.0)


@pytest.mark.parametrize("pitch", [0.0, 0.1, -0.2])
@pytest.mark.parametrize("offset", [0.2, 0.0, -0.2])
def test_leg_angle_puts_the_toe_on_the_ground_at_template_touchdown(pitch: float,
                                                                    offset: float) -> None:
    l0, z_td = 0.175, 0.13
    for ahead in (True, False):
        phi = touchdown_leg_angle(z_td, pitch, offset, l0, ahead)
        hip_height = z_td + offset * math.sin(pitch)
        assert hip_height - l0 * math.cos(phi) == pytest.approx(0.0, abs=1e-15)
        assert (phi > 0.0) == ahead


def test_leg_angle_of_an_unreachable_hip_is_vertical_and_of_a_buried_hip_horizontal() -> None:
    assert touchdown_leg_angle(0.3, 0.0, 0.0, 0.175, True) == 0.0
    assert touchdown_leg_angle(-0.01, 0.0, 0.0, 0.175, False) == pytest.approx(-math.pi / 2)


def test_pitch_gains_follow_the_template_stance_frequency() -> None:
    params = nominal_slimpod()
    settings = EmbeddingSettings(pitch_frequency_ratio=2.0, pitch_damping_ratio=0.5)
    omega = 2.0 * math.sqrt(12000.0 / 9.0)
    k_alpha, d_alpha = settings.pitch_gains(params)
    assert k_alpha == pytest.approx(params.inertia * omega**2, rel=1e-12)
    assert d_alpha == pytest.approx(params.inertia * omega, rel=1e-12)


@pytest.mark.parametrize("changes", [
    {"weights": (1.0, 1.0)}, {"weights": (1.0, -1.0, 1.0)}, {"pitch_frequency_ratio": -1.0},
    {"regularisation": math.nan}, {"toe_ahead": (True, True)}, {"mode": 3},
    {"weights": (1.0, 0.0, 1.0), "regularisation": 0.0},
    {"placement_pitch_bias": math.nan}, {"placement_pitch_bias": -1.01 * MAX_PLACEMENT_PITCH_BIAS},
    {"traction_split_weight": -0.5}, {"traction_split_weight": math.inf},
])
def test_settings_reject_invalid_values(changes: dict[str, object]) -> None:
    with pytest.raises(InvalidParameterError):
        EmbeddingSettings(**changes)  # type: ignore[arg-type]


def test_default_settings_are_the_least_squares_embedding_with_all_toes_ahead() -> None:
    settings = EmbeddingSettings()
    assert settings.mode is EmbeddingMode.LEAST_SQUARES
    assert settings.toe_ahead == (True, True, True)
    assert settings.placement_pitch_bias == 0.0
    assert settings.traction_split_weight == 0.0


@pytest.mark.parametrize("bias", [-0.05, -0.01, 0.01, 0.05])
@pytest.mark.parametrize("pitch", [-0.1, 0.0, 0.08])
@pytest.mark.parametrize("offset", [0.2, 0.0, -0.2])
def test_placement_bias_only_ever_lands_a_toe_late(bias: float, pitch: float,
                                                   offset: float) -> None:
    """A biased placement holds the leg at least as far from vertical as the nominal one, so
    its toe is on or above the ground when the COM reaches the template height; it is the
    biased pitch's angle exactly where that one is later, else the nominal."""
    z_td, l0 = 0.16, 0.175
    nominal = touchdown_leg_angle(z_td, pitch, offset, l0, True)
    placed = placed_leg_angle(z_td, pitch, offset, l0, True, bias)
    biased = touchdown_leg_angle(z_td, pitch + bias, offset, l0, True)
    assert placed == (biased if abs(biased) > abs(nominal) else nominal)
    toe_height = z_td + offset * math.sin(pitch) - l0 * math.cos(placed)
    assert toe_height >= -1e-15
    assert placed_leg_angle(z_td, pitch, offset, l0, True, 0.0) == nominal
    if offset == 0.0:
        assert placed == nominal
    elif (offset > 0.0) == (bias < 0.0):  # nose-down bias: the front toe lands late
        assert toe_height > 1e-5
    else:
        assert placed == nominal


def test_a_nose_down_placement_bias_lands_the_front_toe_after_the_template_touchdown() -> None:
    """One Slimpod stride from X* on its dead-beat command (honest contact): with
    beta = -0.5 degrees the middle and rear toes land at the template touchdown, the front toe
    about 2 ms later (its own touchdown event, nothing placed below the ground), and the
    stance spends less of its time with a torque held on a friction-cone bound."""
    scenario = paper_scenario("0")
    record = run_closed_loop(scenario, adaptive=False, strides=1).records[0]
    results = {bias: slimpod.simulate_stride(
        record.apex, record.solution.command, scenario.slimpod_params(0),
        embedding=EmbeddingSettings(placement_pitch_bias=math.radians(bias)),
        options=scenario.slimpod_options()) for bias in (0.0, -0.5)}
    assert all(r.failure is None for r in results.values())

    def touchdowns(bias: float) -> dict[int | None, float]:
        return {e.leg: e.time for e in results[bias].events if e.kind == "touchdown"}

    level, biased = touchdowns(0.0), touchdowns(-0.5)
    assert level[0] == level[1] == level[2] == level[None]
    assert biased[1] == biased[2] == biased[None] == level[None]
    assert 0.5e-3 < biased[0] - biased[None] < 5e-3
    assert all(leg.touched and leg.min_normal_force >= 0.0 for leg in results[-0.5].contact)
    assert (results[-0.5].diagnostics["friction_bound"]
            < results[0.0].diagnostics["friction_bound"] - 0.05)


@pytest.mark.parametrize("phi", [-0.6, -0.2, 0.0, 0.3, 0.7, 1.0])
@pytest.mark.parametrize("mu", [0.3, 0.8, 1.5])
@pytest.mark.parametrize("force", [120.0, 0.0])
def test_cone_torque_interval_is_exactly_the_torques_inside_the_cone(phi: float, mu: float,
                                                                     force: float) -> None:
    length = 0.16
    ny, nz = -math.sin(phi), math.cos(phi)  # toe ahead of the hip by phi
    lo, hi = cone_torque_interval(force, ny, nz, length, mu)

    def inside(tau: float) -> bool:
        fy, fz = force * ny - tau / length * nz, force * nz + tau / length * ny
        return abs(fy) <= mu * fz * (1.0 + 1e-12) + 1e-9

    if math.atan(mu) >= abs(phi):
        assert lo <= 0.0 <= hi  # the passive force is inside: zero torque is allowed
    for tau in np.linspace(-60.0, 60.0, 241):
        assert inside(float(tau)) == (lo - 1e-9 <= tau <= hi + 1e-9)


def test_box_least_squares_with_per_unknown_bounds_matches_bvls() -> None:
    rng = np.random.default_rng(7)
    for _ in range(300):
        a = rng.normal(size=(3, 3))
        b = rng.normal(size=3)
        w = rng.uniform(0.1, 3.0, size=3)
        lam = 10.0 ** rng.uniform(-6.0, 0.0)
        limit = rng.uniform(0.5, 2.0)
        low = rng.uniform(-limit, 0.5 * limit, size=3)
        high = low + rng.uniform(0.0, limit, size=3)
        pinned = rng.random(3) < 0.2
        high[pinned] = low[pinned]  # equal bounds fix the unknown (a toe without normal force)
        x = box_least_squares(a, b, w, lam, limit, bounds=(low, high))
        lower, upper = np.maximum(low, -limit), np.minimum(high, limit)
        assert np.all(x >= lower - 1e-12) and np.all(x <= upper + 1e-12)
        stacked = np.vstack([w[:, None] * a, math.sqrt(lam) * np.eye(3)])
        rhs = np.concatenate([w * b, np.zeros(3)])
        fixed = upper - lower < 1e-12
        free = ~fixed
        if not free.any():
            np.testing.assert_allclose(x, lower, atol=1e-12)
            continue
        shifted = rhs - stacked[:, fixed] @ lower[fixed]
        ref = lsq_linear(stacked[:, free], shifted, bounds=(lower[free], upper[free]),
                         method="bvls", tol=1e-14).x
        np.testing.assert_allclose(x[free], ref, atol=1e-6)
        np.testing.assert_allclose(x[fixed], lower[fixed], atol=1e-12)


def test_box_least_squares_rejects_empty_bounds() -> None:
    with pytest.raises(ValueError, match="empty bounds"):
        box_least_squares(np.eye(3), np.ones(3), np.ones(3), 1e-3, 1.0,
                          bounds=(np.array([0.5, 0.0, 0.0]), np.array([0.2, 1.0, 1.0])))


def test_box_least_squares_warm_start_changes_nothing_but_the_cost() -> None:
    """Any warm-start active set (right, wrong, or naming an inactive column) gives the answer
    of the cold enumeration bit for bit."""
    rng = np.random.default_rng(11)
    statuses = [(a, b, c) for a in (0, 1, -1) for b in (0, 1, -1) for c in (0, 1, -1)]
    for _ in range(200):
        a, b, w, lam, limit, active = random_problem(rng)
        low = rng.uniform(-limit, 0.5 * limit, size=3)
        high = low + rng.uniform(0.0, limit, size=3)
        cold = box_least_squares(a, b, w, lam, limit, active, bounds=(low, high))
        warm = statuses[rng.integers(len(statuses))]
        hot = box_least_squares(a, b, w, lam, limit, active, bounds=(low, high),
                                warm_start=warm)
        assert np.array_equal(hot, cold), (warm, hot, cold)
