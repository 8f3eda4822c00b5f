"""Embedding of the SLIP template decision into the Slimpod anchor (physics.md D.3, D.4).

Two low-level controllers realise a gait-level command (theta_td, r_td, r_lo [, tau]) on the
three-legged rigid body:

* the flight controller places every leg so that its toe meets the ground exactly when the COM
  reaches the template touchdown height;
* the stance controller asks for the damped-SLIP force about the virtual toe plus a pitch PD
  moment, and picks the hip torques by a box-constrained, weighted, damped least-squares fit of
  that wrench (an exact active-set solve, at most 27 tiny systems, cheap enough for every
  right-hand-side evaluation).

Placement default, by measurement (it departs from physics.md D.3's splayed proposal): a toe
placed behind its hip meets the ground with the hip moving perpendicular to the leg (at the
nominal fixed point r_dot = -0.003 m/s against -1.6 m/s for a toe ahead), so it lifts off
within 0.2 ms. The splayed robot then stands on its two forward legs only, whose passive
nose-up moment the hip torques must fight: at 30 N m it reverses to -0.38 m/s in one stride
and falls within three. All toes ahead keeps the three legs loaded and their passive moments
balanced. The
price is that parallel legs give the torques a rank-2 wrench map (the tangential forces share
one direction): the radial force is passive, and the pitch authority of opposed torques
vanishes as the legs pass vertical.

The numerical functions are numba-compiled so that the Slimpod's stance kernel can call them;
they are plain-Python callable too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

import numpy as np
import numpy.typing as npt
from numba import njit

from pronk_ros.core.errors import InvalidParameterError
from pronk_ros.core.jit import JIT as _JIT
from pronk_ros.core.parameters import SlimpodParams


class EmbeddingMode(IntEnum):
    """How the stance wrench on the body is produced."""

    LEAST_SQUARES = 0  # passive leg forces plus hip torques from the box-constrained fit
    IDEAL = 1  # the COM force is exactly the template's G*, the pitch moment exactly M*
    PASSIVE = 2  # passive leg forces only, zero hip torque


#: Largest |EmbeddingSettings.placement_pitch_bias| [rad] (10 degrees).
MAX_PLACEMENT_PITCH_BIAS = math.radians(10.0)


@dataclass(frozen=True)
class EmbeddingSettings:
    """Stance embedding controller of physics.md D.4 (defaults chosen by measurement).

    Attributes
    ----------
    mode : EmbeddingMode
        Least-squares embedding (the deliverable), the ideal embedding (test oracle), or
        passive legs (energy checks).
    pitch_frequency_ratio : float
        Natural frequency of the desired pitch dynamics over the template stance frequency
        sqrt(k_v/m): K_alpha = I w^2, D_alpha = 2 zeta I w.
    pitch_damping_ratio : float
        Damping ratio zeta of the desired pitch dynamics.
    weights : tuple of float
        Priority weights (w_Fy, w_Fz, w_M) of the wrench residual, with forces in units of m g
        and the moment in m g l0.
    regularisation : float
        Damping lambda on (tau / (m g l0))^2 of the least-squares fit.
    toe_ahead : tuple of bool
        Splay of the flight placement, front to rear: toe ahead of its hip (True) or behind.
    placement_pitch_bias : float
        beta [rad]: the flight controller places every leg for the pitch alpha_td + beta
        instead of alpha_td, where that holds the leg further from vertical (its toe meets the
        ground after the template touchdown); the others keep their nominal angle, so no toe
        lands before the template touchdown (`placed_leg_angle`). beta < 0 makes the front leg
        land late and the rear leg carry more of the stance load: the passive radial forces
        then give the nose-down moment that the template's forward push (nose-up about the
        COM) would otherwise take opposing hip torques to cancel. 0: every toe lands at the
        template touchdown.
    traction_split_weight : float
        w_s: weight of the friction-aware allocation term w_s^2 sum_i (F_y,i - rho F_z,i)^2
        (forces in m g; rho = G*_y / G*_z, the template force's traction ratio, within +-mu)
        added to the least squares (`traction_split_penalty`): it asks every toe for the same
        ratio of tangential to normal force, the cone-optimal split of the traction, against
        the internal tangential force of opposed hip torques. 0: off.
    """

    mode: EmbeddingMode = EmbeddingMode.LEAST_SQUARES
    pitch_frequency_ratio: float = 1.5
    pitch_damping_ratio: float = 0.7
    weights: tuple[float, float, float] = (3.0, 1.0, 3.0)
    regularisation: float = 3e-3
    toe_ahead: tuple[bool, bool, bool] = (True, True, True)
    placement_pitch_bias: float = 0.0
    traction_split_weight: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.mode, EmbeddingMode):
            raise InvalidParameterError(f"EmbeddingSettings.mode must be an EmbeddingMode, "
                                        f"got {self.mode!r}")
        for name in ("pitch_frequency_ratio", "pitch_damping_ratio", "regularisation",
                     "traction_split_weight"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise InvalidParameterError(f"EmbeddingSettings.{name} must be finite and >= 0, "
                                            f"got {value!r}")
        weights = tuple(self.weights)
        if len(weights) != 3 or not all(math.isfinite(w) and w >= 0.0 for w in weights):
            raise InvalidParameterError(f"EmbeddingSettings.weights must be three finite numbers "
                                        f">= 0, got {self.weights!r}")
        if len(self.toe_ahead) != 3 or not all(isinstance(v, bool) for v in self.toe_ahead):
            raise InvalidParameterError(f"EmbeddingSettings.toe_ahead must be three bools, "
                                        f"got {self.toe_ahead!r}")
        if not (math.isfinite(self.placement_pitch_bias)
                and abs(self.placement_pitch_bias) <= MAX_PLACEMENT_PITCH_BIAS):
            raise InvalidParameterError(f"EmbeddingSettings.placement_pitch_bias must be finite "
                                        f"with |beta| <= {MAX_PLACEMENT_PITCH_BIAS} rad, got "
                                        f"{self.placement_pitch_bias!r}")
        if self.regularisation == 0.0 and min(weights) == 0.0:
            raise InvalidParameterError("EmbeddingSettings: a zero weight needs regularisation "
                                        "> 0 to keep the least-squares problem well posed")

    def pitch_gains(self, params: SlimpodParams) -> tuple[float, float]:
        """(K_alpha [N m/rad], D_alpha [N m s/rad]) of M* = -K_alpha alpha - D_alpha alpha_dot."""
        template = params.template()
        omega = self.pitch_frequency_ratio * math.sqrt(template.stiffness / template.mass)
        return (params.inertia * omega**2,
                2.0 * self.pitch_damping_ratio * params.inertia * omega)


@njit(**_JIT)
def touchdown_leg_angle(z_td: float, pitch: float, hip_offset: float, rest_length: float,
                        ahead: bool) -> float:
    """World leg angle that puts a toe on the ground when the COM reaches the template height.

    Parameters
    ----------
    z_td : float
        Template touchdown height r_td cos(theta_td) of the COM [m].
    pitch : float
        Body pitch alpha at that instant [rad] (it evolves ballistically in flight).
    hip_offset : float
        Signed hip position d_i along the body axis [m].
    rest_length : float
        Leg rest length l0 [m].
    ahead : bool
        Splay sign: toe ahead of the hip (front and middle legs) or behind (rear).

    Returns
    -------
    float
        phi_i from vertical, toe ahead of the hip positive [rad], from
        cos(phi_i) = (z_td + d_i sin(alpha)) / l0. A hip that is then higher than l0 gets a
        vertical leg (it touches down later); a hip at or below the ground gets pi/2.

    References
    ----------
    Er & Ankarali, section "Dynamics of Slimpod Model" (flight controller); physics.md D.3.
    """
    c = (z_td + hip_offset * math.sin(pitch)) / rest_length
    phi = math.acos(min(1.0, max(0.0, c)))
    return phi if ahead else -phi


@njit(**_JIT)
def placed_leg_angle(z_td: float, pitch: float, hip_offset: float, rest_length: float,
                     ahead: bool, bias: float) -> float:
    """Flight placement of one leg under `EmbeddingSettings.placement_pitch_bias`.

    The `touchdown_leg_angle` for the pitch ``pitch + bias`` where it is further from vertical
    than the one for ``pitch`` (that toe is then above the ground at the template touchdown and
    lands later), else the one for ``pitch``: a toe never lands before the template touchdown.
    """
    nominal = touchdown_leg_angle(z_td, pitch, hip_offset, rest_length, ahead)
    if bias == 0.0:
        return nominal
    late = touchdown_leg_angle(z_td, pitch + bias, hip_offset, rest_length, ahead)
    return late if abs(late) > abs(nominal) else nominal


@njit(inline="always", **_JIT)
def _tighten(lo: float, hi: float, c: float, e: float, length: float) -> tuple[float, float]:
    """(lo, hi) intersected with c tau <= e."""
    if c * length > 1e-12:
        return lo, min(hi, e / c)
    if c * length < -1e-12:
        return max(lo, e / c), hi
    return (lo, hi) if e >= 0.0 else (math.inf, hi)


@njit(inline="always", **_JIT)
def cone_torque_interval(force: float, ny: float, nz: float, length: float,
                         friction: float) -> tuple[float, float]:
    """Hip torques that keep a toe's ground reaction inside its Coulomb friction cone.

    Parameters
    ----------
    force : float
        Radial leg force f along n [N] (>= 0 with unilateral contact).
    ny, nz : float
        Unit leg vector n from the toe to the hip (nz > 0 for a hip above the ground).
    length : float
        Leg length r [m].
    friction : float
        Coulomb coefficient mu; < 0 for no cone (then only F_z >= 0 is imposed).

    Returns
    -------
    (float, float)
        (lo, hi) [N m]: the toe force F = f n + (tau / r) t, t = (-nz, ny), satisfies
        |F_y| <= mu F_z exactly for lo <= tau <= hi, two linear inequalities in tau. lo > hi
        when no torque can keep the toe in its cone (it would slip). With f = 0 the interval
        is {0}: a leg without normal force transmits no torque.

    References
    ----------
    physics.md D.4 (stance embedding, its constraints).
    """
    lo, hi = -math.inf, math.inf
    if friction >= 0.0:
        # F_y - mu F_z <= 0 and -F_y - mu F_z <= 0.
        lo, hi = _tighten(lo, hi, -(nz + friction * ny) / length,
                          -force * (ny - friction * nz), length)
        lo, hi = _tighten(lo, hi, (nz - friction * ny) / length,
                          force * (ny + friction * nz), length)
    else:
        lo, hi = _tighten(lo, hi, -ny / length, force * nz, length)  # -F_z <= 0
    return lo, hi


# Workspace of the compiled solve: one row per unknown, the columns below (a caller may keep
# columns of its own after WS_COLUMNS). The functions index it in place: a view of an array
# costs a reference count (an atomic) in compiled code, which in the stance right-hand side
# cost more than its arithmetic.
WS_A = 0  # A (3 columns): row r, column i is wrench component r per unit of unknown i
WS_TARGET = 3  # b: the wrench to match (one component per row)
WS_H = 4  # H = A^T W^2 A + lambda I (3 columns)
WS_CHOL = 7  # Cholesky factor of H's free block (3 columns)
WS_G = 10  # g = A^T W^2 b
WS_RHS = 11  # right-hand side of the free block
WS_X = 12  # the solution
WS_PENALTY = 13  # a further quadratic term of H (3 columns; a penalty's curvature, 0 for none)
WS_SHIFT = 16  # a further term of g (that penalty's pull)
WS_COLUMNS = 17
# Integer workspace (3, 3): row IW_FREE the free unknowns' indices, IW_STATUS the active set
# (per unknown 0 free, +1 at the upper bound, -1 at the lower; the warm start), row 2 the
# caller's.
IW_FREE, IW_STATUS = 0, 1


@njit(inline="always", **_JIT)
def _cholesky_solve(ws: npt.NDArray[np.float64], iw: npt.NDArray[np.int64], n: int) -> None:
    """Solve H[free, free] x[free] = rhs[free] (SPD, n <= 3) in place of x[free] (ws, iw's
    layout)."""
    for a in range(n):
        for b in range(a + 1):
            acc = ws[iw[IW_FREE, a], WS_H + iw[IW_FREE, b]]
            for c in range(b):
                acc -= ws[a, WS_CHOL + c] * ws[b, WS_CHOL + c]
            ws[a, WS_CHOL + b] = math.sqrt(acc) if a == b else acc / ws[b, WS_CHOL + b]
    for a in range(n):
        acc = ws[iw[IW_FREE, a], WS_RHS]
        for c in range(a):
            acc -= ws[a, WS_CHOL + c] * ws[iw[IW_FREE, c], WS_X]
        ws[iw[IW_FREE, a], WS_X] = acc / ws[a, WS_CHOL + a]
    for a in range(n - 1, -1, -1):
        acc = ws[iw[IW_FREE, a], WS_X]
        for c in range(a + 1, n):
            acc -= ws[c, WS_CHOL + a] * ws[iw[IW_FREE, c], WS_X]
        ws[iw[IW_FREE, a], WS_X] = acc / ws[a, WS_CHOL + a]


def _active_set_table() -> npt.NDArray[np.int64]:
    """Every status triple (0 free, +1 at the upper bound, -1 at the lower), fewest bounds
    first."""
    triples = [(a, b, c) for a in (0, 1, -1) for b in (0, 1, -1) for c in (0, 1, -1)]
    triples.sort(key=lambda s: sum(v != 0 for v in s))
    return np.array(triples, dtype=np.int64)


_STATUS = _active_set_table()


#: A warm-start status with this first entry holds no previous solution.
NO_WARM_START = 2


@njit(inline="always", **_JIT)
def _solve_on(table: npt.NDArray[np.int64], row: int, ws: npt.NDArray[np.float64],
              lower: int, upper: int, active: npt.NDArray[np.bool_],
              iw: npt.NDArray[np.int64], scale: float, slack: float) -> bool:
    """Solve the box least squares on one active set (table[row], per unknown: 0 free, +1 at
    the upper bound, -1 at the lower; bounds in ws's columns lower and upper) into ws's x;
    whether it satisfies the KKT conditions."""
    for i in range(3):
        if table[row, i] != 0 and not active[i]:
            return False
    n_free = 0
    for i in range(3):
        if table[row, i] == 0 and active[i]:
            iw[IW_FREE, n_free] = i
            n_free += 1
            ws[i, WS_X] = 0.0
        elif table[row, i] == 0:
            ws[i, WS_X] = 0.0
        else:
            ws[i, WS_X] = ws[i, upper] if table[row, i] > 0 else ws[i, lower]
    for f in range(n_free):
        i = iw[IW_FREE, f]
        acc = ws[i, WS_G]
        for j in range(3):
            if not (table[row, j] == 0 and active[j]):
                acc -= ws[i, WS_H + j] * ws[j, WS_X]
        ws[i, WS_RHS] = acc
    _cholesky_solve(ws, iw, n_free)
    for f in range(n_free):
        i = iw[IW_FREE, f]
        if ws[i, WS_X] > ws[i, upper] + slack or ws[i, WS_X] < ws[i, lower] - slack:
            return False
    for i in range(3):
        if table[row, i] == 0:
            continue
        grad = -ws[i, WS_G]
        for j in range(3):
            grad += ws[i, WS_H + j] * ws[j, WS_X]
        if table[row, i] * grad > scale:  # pushing further past the bound would not help
            return False
    return True


@njit(inline="always", **_JIT)
def normal_equations(ws: npt.NDArray[np.float64], weights: npt.NDArray[np.float64],
                     first_weight: int, regularisation: float) -> None:
    """H = A^T W^2 A + lambda I + P and g = A^T W^2 b + s into ws (its layout: P and s are its
    WS_PENALTY and WS_SHIFT; W's diagonal is weights[first_weight:first_weight + 3])."""
    for i in range(3):
        for j in range(i, 3):
            acc = 0.0
            for r in range(3):
                w = weights[first_weight + r]
                acc += ws[r, WS_A + i] * w * w * ws[r, WS_A + j]
            acc += ws[i, WS_PENALTY + j]
            ws[i, WS_H + j] = acc
            ws[j, WS_H + i] = acc
        ws[i, WS_H + i] += regularisation
        acc = ws[i, WS_SHIFT]
        for r in range(3):
            w = weights[first_weight + r]
            acc += ws[r, WS_A + i] * w * w * ws[r, WS_TARGET]
        ws[i, WS_G] = acc


@njit(inline="always", **_JIT)
def traction_split_penalty(ws: npt.NDArray[np.float64], active: npt.NDArray[np.bool_],
                           weight: float, ratio: float) -> None:
    """The friction-aware allocation term w^2 |e - mean(e)|^2 into ws's WS_PENALTY and
    WS_SHIFT (its layout), e_i = F_y,i - rho F_z,i over the legs in contact (forces in m g).

    On entry ws's WS_SHIFT holds each leg's passive e_i (torque 0); a torque x_i adds
    x_i (A[0, i] - rho A[1, i]) (A's force rows). rho is the traction ratio F_y / F_z of the
    wrench asked of all legs together. Every toe at one common ratio is the split of the
    tangential force in proportion to the normal forces, the one that keeps every toe furthest
    inside its cone; the term penalises each leg's departure from the legs' mean, which is
    internal tangential force (opposed legs), and leaves the total to the wrench fit. With one
    leg in contact it is zero.
    """
    n = 0
    mean_p = 0.0
    for i in range(3):
        if active[i]:
            n += 1
            mean_p += ws[i, WS_SHIFT]
    mean_p = mean_p / n if n > 0 else 0.0
    w2 = weight * weight
    for i in range(3):
        c_i = ws[0, WS_A + i] - ratio * ws[1, WS_A + i] if active[i] else 0.0
        p_i = ws[i, WS_SHIFT] - mean_p if active[i] else 0.0
        for j in range(3):
            c_j = ws[0, WS_A + j] - ratio * ws[1, WS_A + j] if active[j] else 0.0
            # (I - J / n) restricted to the legs in contact.
            centring = (1.0 if i == j else 0.0) - 1.0 / n if active[i] and active[j] else 0.0
            ws[i, WS_PENALTY + j] = w2 * c_i * centring * c_j
        ws[i, WS_SHIFT] = -w2 * c_i * p_i


@njit(inline="always", **_JIT)
def solve_on_active_set(iw: npt.NDArray[np.int64], ws: npt.NDArray[np.float64], lower: int,
                        upper: int, active: npt.NDArray[np.bool_]) -> None:
    """The box least squares of ws's normal equations (normal_equations) on the active set
    iw[IW_STATUS] (bounds in ws's columns lower and upper) into ws's x, whether or not that
    set satisfies the KKT conditions: a smooth function of H, g and the bounds."""
    _solve_on(iw, IW_STATUS, ws, lower, upper, active, iw, math.inf, math.inf)


@njit(**_JIT)
def _box_least_squares(ws: npt.NDArray[np.float64], weights: npt.NDArray[np.float64],
                       first_weight: int, regularisation: float, lower: int, upper: int,
                       active: npt.NDArray[np.bool_], iw: npt.NDArray[np.int64]) -> bool:
    """Exact minimiser of |W (A x - b)|^2 + lambda |x|^2 + x^T P x - 2 s^T x over
    lower_i <= x_i <= upper_i (P, s: ws's WS_PENALTY and WS_SHIFT, P symmetric >= 0).

    ws (3, >= WS_COLUMNS) holds A and b and receives x (its layout); the bounds are its
    columns lower and upper (lower_i <= upper_i; equal bounds fix x_i); W's diagonal is
    weights[first_weight:first_weight + 3]. Inactive columns are fixed at x_i = 0. Tries the
    active set iw[IW_STATUS] of the previous solution first (the warm start, or NO_WARM_START),
    then enumerates active sets, fewest bounds first, and returns at the first that satisfies
    the KKT conditions (for this strictly convex problem it is the unique minimiser, so the
    warm start changes the cost, not the answer); iw[IW_STATUS] receives the set found. The
    rest of ws and iw is scratch, so that the stance right-hand side allocates nothing.
    Returns whether any bound is active.
    """
    n_active = 0
    for i in range(3):
        if active[i]:
            n_active += 1
    normal_equations(ws, weights, first_weight, regularisation)
    scale = 1e-12 * (1.0 + abs(ws[0, WS_G]) + abs(ws[1, WS_G]) + abs(ws[2, WS_G]))
    slack = 0.0
    for i in range(3):
        slack = max(slack, abs(ws[i, lower]), abs(ws[i, upper]))
    slack *= 1e-12
    found = iw[IW_STATUS, 0] != NO_WARM_START and _solve_on(iw, IW_STATUS, ws, lower, upper,
                                                             active, iw, scale, slack)
    row = 0
    while not found and row < _STATUS.shape[0]:
        found = _solve_on(_STATUS, row, ws, lower, upper, active, iw, scale, slack)
        if found:
            for i in range(3):
                iw[IW_STATUS, i] = _STATUS[row, i]
        row += 1
    if found:
        n_free = 0
        for i in range(3):
            if iw[IW_STATUS, i] == 0 and active[i]:
                n_free += 1
        return n_free < n_active
    # Unreachable in exact arithmetic; keep a feasible answer if rounding defeats every test.
    iw[IW_STATUS, 0] = NO_WARM_START
    for i in range(3):
        ws[i, WS_X] = 0.0 if not active[i] else min(ws[i, upper], max(ws[i, lower],
                                                                       ws[i, WS_X]))
    return True


def box_least_squares(matrix: npt.ArrayLike, target: npt.ArrayLike, weights: npt.ArrayLike,
                      regularisation: float, limit: float,
                      active: npt.ArrayLike | None = None, *,
                      bounds: tuple[npt.ArrayLike, npt.ArrayLike] | None = None,
                      warm_start: tuple[int, int, int] | None = None,
                      penalty: tuple[npt.ArrayLike, npt.ArrayLike] | None = None
                      ) -> npt.NDArray[np.float64]:
    """Box-constrained weighted damped least squares for three unknowns.

    Parameters
    ----------
    matrix : array_like, shape (3, 3)
        A: column i is the wrench (F_y, F_z, M) per unit of unknown i.
    target : array_like, shape (3,)
        Wrench b to match.
    weights : array_like, shape (3,)
        Row weights W (diagonal).
    regularisation : float
        lambda >= 0 on |x|^2 (strictly positive unless A has full column rank on the active
        columns).
    limit : float
        Bound |x_i| <= limit, > 0.
    active : array_like of bool, shape (3,), optional
        Columns that may be non-zero (legs in contact); the others are fixed at 0.
    bounds : (lower, upper) of array_like, shape (3,), optional
        Further per-unknown bounds lower_i <= x_i <= upper_i (the friction cones of the stance
        embedding), intersected with the limit; an empty intersection is an error.
    warm_start : (int, int, int), optional
        Active set to try first (per unknown 0 free, +1 at the upper bound, -1 at the lower),
        as the stance kernel passes the previous step's; it changes the cost, not the answer.
    penalty : (curvature, pull) of array_like, shapes (3, 3) and (3,), optional
        A further quadratic x^T P x - 2 s^T x, P symmetric positive semi-definite (as
        `traction_split_penalty` writes it).

    Returns
    -------
    ndarray, shape (3,)
        argmin over the box of |W (A x - b)|^2 + lambda |x|^2 (+ the penalty).

    References
    ----------
    physics.md D.4 (prioritised, torque-limited embedding).
    """
    a = np.ascontiguousarray(matrix, dtype=np.float64)
    if a.shape != (3, 3):
        raise ValueError(f"matrix must have shape (3, 3), got {a.shape}")
    mask = np.ones(3, dtype=np.bool_) if active is None else np.asarray(active, dtype=np.bool_)
    lower = np.full(3, -float(limit))
    upper = np.full(3, float(limit))
    if bounds is not None:
        lower = np.maximum(lower, np.asarray(bounds[0], dtype=np.float64))
        upper = np.minimum(upper, np.asarray(bounds[1], dtype=np.float64))
        if np.any(lower > upper):
            raise ValueError(f"empty bounds: lower {lower} above upper {upper}")
    ws = np.zeros((3, WS_COLUMNS + 2))
    ws[:, WS_A:WS_A + 3] = a
    ws[:, WS_TARGET] = np.asarray(target, dtype=np.float64)
    ws[:, WS_COLUMNS], ws[:, WS_COLUMNS + 1] = lower, upper
    if penalty is not None:
        ws[:, WS_PENALTY:WS_PENALTY + 3] = np.asarray(penalty[0], dtype=np.float64)
        ws[:, WS_SHIFT] = np.asarray(penalty[1], dtype=np.float64)
    iw = np.zeros((3, 3), dtype=np.int64)
    iw[IW_STATUS] = NO_WARM_START
    if warm_start is not None:
        iw[IW_STATUS] = warm_start
    _box_least_squares(ws, np.asarray(weights, dtype=np.float64), 0, float(regularisation),
                       WS_COLUMNS, WS_COLUMNS + 1, mask, iw)
    return ws[:, WS_X].copy()
