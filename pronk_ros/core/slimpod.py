"""The Slimpod anchor plant: one apex-to-apex stride of the planar three-legged body.

A planar rigid body (y, z, alpha nose-up positive; mass m, pitch inertia I) carries three
massless prismatic spring-damper legs with hip motors at offsets d_i along its axis. A stride
runs from an apex through the flight controller's leg placement (embedding.py), the stance with
per-leg touchdown and lift-off events under the embedding controller's hip torques, and the
flight to the next apex (z_dot = 0), which carries pitch and pitch rate.

Flight is ballistic and solved in closed form. Stance is integrated by the embedded
Bogacki-Shampine 3(2) pair with step-size control (the default, `SlimpodOptions.tolerance`
3e-7), events located by an Illinois (safeguarded secant) iteration on the step's cubic Hermite
interpolant (third order as the step); the whole stride is one numba-compiled kernel. Its
right-hand side contains the active-set least-squares solve of the stance embedding, smooth
within every step: the active set (each torque free, at its motor limit or at its friction-cone
bound) and the unclipped leg forces are frozen from step to step, and each leg's distance to
its next switch (a free torque reaching a bound, a bound's multiplier reaching zero, the cone
and limit bounds crossing, the cone closing: a slip) is a guard. A switch is located by two
secant steps (a fixed number, so that the stride map stays smooth; the right-hand side is
continuous across it) and the new set is the exact solve's just after it (at the switch both
sets solve the problem), or at the state itself where switches cluster within that look-ahead.
The next apex is then a smooth function of the apex (second differences over 1e-7 m <= 1.1e-13;
with the active set chosen at every evaluation they were up to 1e-6, which stalled Newton);
the torque limit and the cone hold up to the switch location (measured <= 5e-7 of the limit,
7.5e-5 of mu). At 3e-7 the apex is within 3.7e-6 relative in height and 2.7e-6 in speed of the
stride at 1e-10 (the 49 Table 2 targets x 3 input sets, both contacts).

`SlimpodOptions(tolerance=None)` is the fixed-step classical Runge-Kutta of the earlier
sessions (the ablation): the active set is chosen at every evaluation, the right-hand side is
continuous but only piecewise smooth, the apex ~1e-6..3e-5 relative under the embedding (first
order in the step, from the active-set kinks), events located by the same iteration on the
length of the last step.

Template stance (the virtual leg from the COM to the virtual toe) runs from the template
touchdown (COM at r_td cos theta_td) through the virtual bottom (r_v_dot = 0, where the
template rest length switches r_td -> r_lo) to the virtual lift-off (r_v = r_lo upward, or all
legs off the ground). A leg that lifts off swings to its next placement (RHex-style
recirculation) and does not touch down again within the stride; legs still on the ground after
the virtual lift-off stay there, passive (zero hip torque: the template is airborne and has no
wrench to track), until they lift off before the apex.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from numba import njit

from pronk_ros.core.embedding import (
    IW_STATUS,
    NO_WARM_START,
    WS_A,
    WS_COLUMNS,
    WS_G,
    WS_H,
    WS_PENALTY,
    WS_SHIFT,
    WS_TARGET,
    WS_X,
    EmbeddingMode,
    EmbeddingSettings,
    _box_least_squares,
    cone_torque_interval,
    normal_equations,
    placed_leg_angle,
    solve_on_active_set,
    traction_split_penalty,
)
from pronk_ros.core.errors import InvalidParameterError
from pronk_ros.core.jit import JIT as _JIT
from pronk_ros.core.jit import unmanaged_view
from pronk_ros.core.parameters import SlimpodParams
from pronk_ros.core.slip import MIN_LEG_FRACTION
from pronk_ros.core.states import (
    Apex,
    BuiltOnAccess,
    Command,
    ContactExtremes,
    FailureKind,
    GaitEvent,
    Phase,
    StrideResult,
    Trajectory,
    unchecked,
)


@dataclass(frozen=True)
class SlimpodOptions:
    """Failure limits, body outline and integration accuracy of the Slimpod plant.

    Attributes
    ----------
    pitch_limit : float
        |alpha| beyond which the robot has fallen over [rad].
    body_length, body_height : float
        Outline L x H of the body rectangle centred on the COM [m] (the default inertia's L, H);
        a bottom corner or a hip at z <= 0 is a ground contact.
    unilateral : bool
        Lift a leg off when its radial force would pull (k (l0 - r) - b r_dot = 0) instead of
        when it re-extends to l0, and keep every toe's normal force >= 0. False is the
        bilateral ablation: a leg stays on the ground, and may pull on it, until r = l0.
    friction : float or None
        Coulomb coefficient mu of every toe. The stance embedding's least squares takes the
        cone |F_t| <= mu F_n as a bound on each hip torque (an interval per leg, exact), so
        the wrench is fitted by priority within the cones. A toe that no torque within the
        motor limit keeps in its cone ends the stride as a `slip` failure (located as the
        event of the cone closing; fixed-step RK4: detected at the step where it first
        happens, ~1 ms): with massless legs a sliding toe has no dynamics of its own,
        and a gait that needs more friction than mu is not one the robot can run. None: no
        cone (the ablation).
    step_fraction : float
        Fixed Runge-Kutta step (tolerance None) as a fraction of the fastest natural time
        scale of the stance.
    tolerance : float or None
        Relative tolerance of the adaptive Bogacki-Shampine 3(2) integrator (default 3e-7;
        absolute: times the state's scales l0, 1 rad, sqrt(g l0), sqrt(g / l0), m g l0), steps
        of at most 0.2 over the fastest natural frequency and the least squares' active-set
        switches located as events (module docstring). None: fixed-step classical Runge-Kutta
        (the ablation of the earlier sessions).
    """

    pitch_limit: float = math.radians(60.0)
    body_length: float = 0.5
    body_height: float = 0.1
    unilateral: bool = True
    friction: float | None = 0.8
    step_fraction: float = 0.05
    tolerance: float | None = 3e-7

    def __post_init__(self) -> None:
        if not 0.0 < self.pitch_limit < 0.5 * math.pi:
            raise InvalidParameterError(f"SlimpodOptions.pitch_limit must lie in (0, pi/2) rad, "
                                        f"got {self.pitch_limit!r}")
        for name in ("body_length", "body_height"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise InvalidParameterError(f"SlimpodOptions.{name} must be finite and >= 0, "
                                            f"got {value!r}")
        if self.friction is not None and not (math.isfinite(self.friction)
                                              and self.friction >= 0.0):
            raise InvalidParameterError(f"SlimpodOptions.friction must be finite and >= 0 or "
                                        f"None, got {self.friction!r}")
        if self.tolerance is not None and not 0.0 < self.tolerance <= 1e-2:
            raise InvalidParameterError(f"SlimpodOptions.tolerance must lie in (0, 1e-2], "
                                        f"got {self.tolerance!r}")
        if not 0.0 < self.step_fraction <= 0.2:
            raise InvalidParameterError(f"SlimpodOptions.step_fraction must lie in (0, 0.2], "
                                        f"got {self.step_fraction!r}")


DEFAULT_EMBEDDING = EmbeddingSettings()
DEFAULT_OPTIONS = SlimpodOptions()
#: The contact models: physically honest (the default) and the bilateral, frictionless ablation
#: of the earlier sessions (legs may pull on the ground, toes never slip).
CONTACT_MODELS: dict[str, SlimpodOptions] = {
    "honest": DEFAULT_OPTIONS,
    "bilateral": SlimpodOptions(unilateral=False, friction=None),
}

# Kernel status codes; index into _FAILURES.
_OK = 0
_NO_TOUCHDOWN = 1
_NO_BOTTOM = 2
_NO_LIFTOFF = 3
_GROUND_CONTACT = 4
_LEG_COLLAPSE = 5
_NEGATIVE_LIFTOFF_VELOCITY = 6
_FELL_OVER = 7
_INTEGRATION = 8
_SLIP = 9
_FAILURES: tuple[FailureKind | None, ...] = (
    None, FailureKind.NO_TOUCHDOWN, FailureKind.NO_BOTTOM, FailureKind.NO_LIFTOFF,
    FailureKind.GROUND_CONTACT, FailureKind.LEG_COLLAPSE,
    FailureKind.NEGATIVE_LIFTOFF_VELOCITY, FailureKind.FELL_OVER, FailureKind.INTEGRATION,
    FailureKind.SLIP)

# Parameter vector of the kernel.
_M, _INERTIA, _G, _L0 = 0, 1, 2, 3
_K, _B, _D = 4, 7, 10  # three entries each
_TAU_MAX, _KV, _BV, _K_ALPHA, _D_ALPHA = 13, 14, 15, 16, 17
_W = 18  # three entries
_LAMBDA, _MODE, _UNILATERAL, _HALF_L, _HALF_H, _PITCH_LIMIT = 21, 22, 23, 24, 25, 26
_STEP, _T_LIMIT, _THETA, _R_TD, _R_LO, _TAU_CMD = 27, 28, 29, 30, 31, 32
_AHEAD = 33  # three entries
_MU = 36  # Coulomb coefficient, < 0 for no friction cone
_LAW = 37  # SLIP-T torque law: 0 constant, 1 proportional to the template's radial force
_RTOL = 38  # relative tolerance of the step-size control
_BIAS = 39  # EmbeddingSettings.placement_pitch_bias [rad]
_STANCE_LEG = 40  # three entries: SlimpodParams.stance_legs
_SPLIT = 43  # EmbeddingSettings.traction_split_weight
_N_PAR = 44

# Mode of the hybrid system: per-leg contact state, then the template phase (a Phase code).
_WAITING, _CONTACT, _RETIRED = 0, 1, 2
_TPHASE = 3
_FLIGHT, _COMPRESSION, _DECOMPRESSION = (int(Phase.FLIGHT), int(Phase.COMPRESSION),
                                         int(Phase.DECOMPRESSION))
_LEAST_SQUARES, _IDEAL = int(EmbeddingMode.LEAST_SQUARES), int(EmbeddingMode.IDEAL)
# Mode geometry: toe positions (3), world leg angles (3), virtual toe, template rest length.
_TOE, _PHI, _CVY, _RHO = 0, 3, 6, 7
# Body state: y, z, alpha, their rates, motor work and damper loss so far.
_N_STATE = 8
# Auxiliary outputs of the right-hand side.
_AUX_SAT, _AUX_FERR, _AUX_MERR, _AUX_R = 0, 1, 2, 3  # leg lengths: three entries
# Per-leg ground reaction on the toe (normal, tangential) [N]; friction-bound and slip flags.
_AUX_FN, _AUX_FT, _AUX_CONE, _AUX_SLIP = 6, 9, 12, 13
# Per-leg distance to the next active-set switch.
_AUX_MARGIN = 14
_N_AUX = 17
# Right-hand side scratch sc (3, _N_SC), one row per leg: the embedding solve's workspace
# (embedding.WS_*), then the joint rate, the torque bounds (limit and cone intersected), the
# cone's torque interval, the frozen bounds and the leg load over m g. Indexed in place (a
# view costs a reference count in compiled code). Its integer scratch (3, 3): the solve's
# (embedding.IW_*), then row _IW_SOURCE: each bound's source (1 the cone, 0 the limit).
_SC_RATE, _SC_LO, _SC_HI, _SC_CONE_LO, _SC_CONE_HI = range(WS_COLUMNS, WS_COLUMNS + 5)
_SC_FROZEN_LO, _SC_FROZEN_HI, _SC_LOAD = range(WS_COLUMNS + 5, WS_COLUMNS + 8)
_N_SC = WS_COLUMNS + 8
_IW_SOURCE = 2
# Guards, event when a value goes from >= 0 to < 0: legs (3), bottom, virtual lift-off, apex,
# the adaptive integrator's active-set switches per leg (3; _rhs's margins).
_G_BOTTOM, _G_LIFTOFF, _G_APEX, _G_SWITCH = 3, 4, 5, 6
_N_GUARDS = 9
# Event kinds.
_EV_TOUCHDOWN, _EV_BOTTOM, _EV_LIFTOFF, _EV_APEX = 0, 1, 2, 3
_EVENT_NAMES = ("touchdown", "bottom", "liftoff", "apex")
_MAX_EVENTS = 16
# Output vector.
(_O_Z, _O_YD, _O_AL, _O_ALD, _O_Y, _O_T, _O_T_FAIL, _O_SAT_TIME, _O_STANCE_TIME, _O_TAU_MAX,
 _O_FERR, _O_MERR, _O_W_MOTOR, _O_W_DAMP, _O_RHS, _O_RECORDS, _O_EVENTS, _O_AL_MIN,
 _O_AL_MAX, _O_STEPS, _O_CONE_TIME, _O_W_RELEASE) = range(22)
# Per-leg contact extremes over the leg's contact: min normal force, max |tangential| / normal,
# peak |hip torque|, contact flag.
_O_FN_MIN, _O_RATIO, _O_TAU_PEAK, _O_TOUCHED = 22, 25, 28, 31
_N_OUT = 34
# Normal force below which the friction ratio of a sample is not taken (lift-off) [m g].
_RATIO_FLOOR = 1e-6
# Trajectory record: t, y, z, alpha, y_dot, z_dot, alpha_dot, phase, r (3), tau (3), phi (3).
_C_PHASE, _C_R, _C_TAU, _C_PHI = 7, 8, 11, 14
_N_COLS = 17
# A toe this high [l0] at the template touchdown waits for its own touchdown (placed late).
_LATE_TOE = 1e-9
_FLIGHT_SAMPLES = 200
_FLIGHT_CHECKS = 16
_MAX_STANCE_STEPS = 20000
# Bogacki-Shampine 3(2), first same as last: stages (the last row holds the third-order
# weights), the error weights (third- minus second-order) and the error's order.
_TABLEAU = np.array([[0.0, 0.0, 0.0, 0.0],
                     [1 / 2, 0.0, 0.0, 0.0],
                     [0.0, 3 / 4, 0.0, 0.0],
                     [2 / 9, 1 / 3, 4 / 9, 0.0]])
_ERROR = np.array([-5 / 72, 1 / 12, 1 / 9, -1 / 8])
_ERROR_ORDER = 3
# Rows of the stage array k: the stages (RK4: f(s) and its three), then one for a right-hand
# side whose derivative is not needed.
_K_SCRATCH = max(_TABLEAU.shape[0], 4)
_K_ROWS = _K_SCRATCH + 1
# After an active-set switch the new set is chosen this many largest steps ahead; margins
# this far below zero at a step's start count as zero.
_SWITCH_LOOKAHEAD = 1e-3
_SWITCH_ITERATIONS = 2  # secant steps that locate a switch (a fixed number: smooth)
_MARGIN_ROUNDING = 1e-9
_SWITCHED_ROUNDING = 1e-6
_MAX_REDOS = 3  # redone steps per step, each with the length its predecessor's error asks
_ADAPTIVE_MAX_STEP = 0.2  # largest adaptive step over the fastest natural frequency
# The kernel's float work array: offsets of its arrays (states, stages, guards, scratch).
_W_S, _W_GEO, _W_K = 0, _N_STATE, _N_STATE + 8
_W_TMP = _W_K + _K_ROWS * _N_STATE
_W_S_NEW, _W_S_TRY, _W_S_HI, _W_AHEAD, _W_SCALE = (_W_TMP + i * _N_STATE for i in range(1, 6))
_W_TAU = _W_SCALE + _N_STATE
_W_AUX = _W_TAU + 3
_W_SC = _W_AUX + _N_AUX
_W_G_OLD, _W_G_FULL, _W_G_TRY, _W_G_HI = (_W_SC + 3 * _N_SC + i * _N_GUARDS for i in range(4))
_N_WORK = _W_G_HI + _N_GUARDS
_N_INT_WORK = 4 + 9  # the legs' modes, the least squares' integer scratch


@njit(inline="always", **_JIT)
def _switch_margins(sc: npt.NDArray[np.float64], iw: npt.NDArray[np.int64],
                    active: npt.NDArray[np.bool_], fitted: bool, limit: float,
                    constrained: bool, aux: npt.NDArray[np.float64]) -> None:
    """Each leg's distance to the next switch of its active set into aux (_rhs's margins).

    sc's x, iw's status and source are the solution on the frozen set; fitted: the torques fit
    the wrench (multipliers from sc's normal equations), else they are the torques nearest zero
    (multiplier x).
    """
    for i in range(3):
        if not active[i]:
            continue
        st = iw[IW_STATUS, i]
        x = sc[i, WS_X]
        cone_lo, cone_hi = sc[i, _SC_CONE_LO], sc[i, _SC_CONE_HI]
        if st == 0:
            margin = min(x - sc[i, _SC_LO], sc[i, _SC_HI] - x)
        else:
            grad = x
            if fitted:
                grad = -sc[i, WS_G]
                for j in range(3):
                    grad += sc[i, WS_H + j] * sc[j, WS_X]
            margin = -st * grad
            if st > 0:
                other = limit - cone_hi if iw[_IW_SOURCE, i] != 0 else cone_hi - limit
            else:
                other = cone_lo + limit if iw[_IW_SOURCE, i] != 0 else -limit - cone_lo
            margin = min(margin, other)
        load = sc[i, _SC_LOAD]
        if constrained and load > 0.0:
            # The cone closes (it shrinks to {0} with the load: measured relative to it).
            width = (min(limit, cone_hi) - max(-limit, cone_lo)) / load
            margin = min(margin, width)
        aux[_AUX_MARGIN + i] = margin


@njit(inline="always", **_JIT)
def _predict_switch(sc: npt.NDArray[np.float64], iw: npt.NDArray[np.int64], flips: int) -> None:
    """The active set after the switch of the legs in flips (bits) as the exact solve's warm
    start: a free torque at the bound it neared, a bound torque free. The solve's answer is the
    unique minimiser whichever set it tries first; a right guess spares it the enumeration."""
    for i in range(3):
        if not flips & (1 << i):
            continue
        if iw[IW_STATUS, i] == 0:
            x = sc[i, WS_X]
            iw[IW_STATUS, i] = -1 if x - sc[i, _SC_LO] < sc[i, _SC_HI] - x else 1
        else:
            iw[IW_STATUS, i] = 0


@njit(**_JIT)
def _rhs(s: npt.NDArray[np.float64], legs: npt.NDArray[np.int64],
         geo: npt.NDArray[np.float64], par: npt.NDArray[np.float64],
         ds: npt.NDArray[np.float64], row: int, tau: npt.NDArray[np.float64],
         aux: npt.NDArray[np.float64], sc: npt.NDArray[np.float64],
         active: npt.NDArray[np.bool_], iw: npt.NDArray[np.int64], select: bool) -> None:
    """Body accelerations under the leg forces and the embedding controller's hip torques
    into ds[row].

    sc (3, _N_SC) and iw (3, 3) are scratch (their layout at _SC_RATE): the scaled wrench
    matrix, target and solve, the bounds and loads; iw's active set (per leg 0 free, +1 at the
    upper bound, -1 at the lower) and each bound's source. tau receives the
    hip torques [N m], aux the diagnostics listed at _AUX_*. With constrained contact
    (unilateral or a friction cone) each leg's torque is bounded by its motor limit and by the
    interval that keeps its toe in the cone; after the virtual lift-off the legs hold the
    torque nearest zero in that interval.

    select: the active set is chosen by the exact solve (the previous one tried first), the
    unilateral leg force is clipped at 0 and a toe no torque keeps in its cone is a slip.
    Otherwise the active set and the bound sources are frozen: the torques solve the least
    squares on that set, the leg forces are not clipped, and aux[_AUX_MARGIN + i] is leg i's
    distance to its next switch (free torque to a bound, a bound's multiplier to 0, the cone
    and limit bounds crossing, the cone closing): a smooth
    right-hand side whose switches are located as events (margins are computed either way).
    """
    y, z, al, yd, zd, ald = s[0], s[1], s[2], s[3], s[4], s[5]
    m, g, l0 = par[_M], par[_G], par[_L0]
    ca, sa = math.cos(al), math.sin(al)
    tphase = legs[_TPHASE]
    # Template (virtual leg) force and desired pitch moment, physics.md D.4.
    vy = y - geo[_CVY]
    rv = math.sqrt(vy * vy + z * z)
    nvy, nvz = vy / rv, z / rv
    rdv = nvy * yd + nvz * zd
    gy = gz = 0.0
    if tphase != _FLIGHT:
        fv = par[_KV] * (geo[_RHO] - rv) - par[_BV] * rdv
        tau_t = par[_TAU_CMD]
        if par[_LAW] != 0.0:
            tau_t *= fv / (m * g)
        ft = tau_t / rv  # SLIP-T torque pushes along e_psi = (n_z, -n_y)
        gy = fv * nvy + ft * nvz
        gz = fv * nvz - ft * nvy
    moment_star = -par[_K_ALPHA] * al - par[_D_ALPHA] * ald
    mode = int(par[_MODE])
    fy = fz = mm = power = loss = 0.0
    saturated = False
    mg = m * g
    mgl = mg * l0
    mu = par[_MU]
    # The traction ratio every toe is asked for (EmbeddingSettings.traction_split_weight).
    split = par[_SPLIT] if tphase != _FLIGHT and gz > 0.0 else 0.0
    ratio = gy / gz if split != 0.0 else 0.0
    if mu >= 0.0:
        ratio = min(mu, max(-mu, ratio))
    constrained = par[_UNILATERAL] != 0.0 or mu >= 0.0
    torque_free = mode == _LEAST_SQUARES and (tphase != _FLIGHT or constrained)
    limit = par[_TAU_MAX] / mgl if torque_free else 0.0
    slip = False
    aux[_AUX_CONE] = 0.0
    n_contact = 0
    for i in range(3):
        aux[_AUX_MARGIN + i] = 1.0
        tau[i] = 0.0
        aux[_AUX_FN + i] = aux[_AUX_FT + i] = 0.0
        sc[i, WS_PENALTY] = sc[i, WS_PENALTY + 1] = sc[i, WS_PENALTY + 2] = 0.0
        sc[i, WS_SHIFT] = 0.0
        d = par[_D + i]
        ey, ez = d * ca, d * sa  # hip relative to the COM
        hy, hz = y + ey, z + ez
        if legs[i] != _CONTACT:
            active[i] = False
            sc[0, WS_A + i] = sc[1, WS_A + i] = sc[2, WS_A + i] = 0.0
            aux[_AUX_R + i] = l0
            continue
        ly, lz = hy - geo[_TOE + i], hz
        r = math.sqrt(ly * ly + lz * lz)
        aux[_AUX_R + i] = r
        if mode == _IDEAL:
            active[i] = False
            continue
        active[i] = True
        n_contact += 1
        ny, nz = ly / r, lz / r
        hyd, hzd = yd - ez * ald, zd + ey * ald
        rd = ny * hyd + nz * hzd
        f = par[_K + i] * (l0 - r) - par[_B + i] * rd
        if par[_UNILATERAL] != 0.0 and f < 0.0 and select:
            f = 0.0
        fy += f * ny
        fz += f * nz
        mm += (ey * nz - ez * ny) * f
        loss += par[_B + i] * rd * rd
        ty, tz = -nz, ny
        # Wrench per unit torque, scaled: forces in m g, moment in m g l0, torque in m g l0.
        sc[0, WS_A + i] = ty / r * l0
        sc[1, WS_A + i] = tz / r * l0
        sc[2, WS_A + i] = (ey * tz - ez * ty) / r - 1.0
        sc[i, _SC_RATE] = (ty * hyd + tz * hzd) / r - ald  # leg rotation minus body's
        aux[_AUX_FN + i] = f * nz
        aux[_AUX_FT + i] = f * ny
        sc[i, WS_SHIFT] = f * (ny - ratio * nz) / mg  # traction_split_penalty's passive e_i
        lower, upper = -limit, limit
        sc[i, _SC_CONE_LO], sc[i, _SC_CONE_HI] = -math.inf, math.inf
        if constrained:
            c_lo, c_hi = cone_torque_interval(f, ny, nz, r, mu)
            sc[i, _SC_CONE_LO], sc[i, _SC_CONE_HI] = c_lo / mgl, c_hi / mgl
            lower = max(lower, c_lo / mgl)
            upper = min(upper, c_hi / mgl)
            if select and lower > upper + 1e-12 * (limit + 1e-3):
                slip = True  # the stride ends at this step; keep a torque within the limit
                lower = upper = min(limit, max(-limit, lower))
            if select:
                upper = max(upper, lower)
        sc[i, _SC_LO], sc[i, _SC_HI] = lower, upper
        sc[i, _SC_LOAD] = f / mg  # the leg's load, for the cone's margin
    if mode == _IDEAL:
        fy, fz, mm = gy, gz, moment_star
    elif torque_free and n_contact > 0:
        if not select:  # the frozen bounds: each bound from its source
            for i in range(3):
                cone = iw[_IW_SOURCE, i] != 0
                sc[i, _SC_FROZEN_LO] = sc[i, _SC_CONE_LO] if cone else -limit
                sc[i, _SC_FROZEN_HI] = sc[i, _SC_CONE_HI] if cone else limit
        if tphase != _FLIGHT:
            if split != 0.0:
                traction_split_penalty(sc, active, split, ratio)
            else:
                sc[0, WS_SHIFT] = sc[1, WS_SHIFT] = sc[2, WS_SHIFT] = 0.0
            sc[0, WS_TARGET] = (gy - fy) / mg
            sc[1, WS_TARGET] = (gz - fz) / mg
            sc[2, WS_TARGET] = (moment_star - mm) / mgl
            if select:
                _box_least_squares(sc, par, _W, par[_LAMBDA], _SC_LO, _SC_HI, active, iw)
            else:
                normal_equations(sc, par, _W, par[_LAMBDA])
                solve_on_active_set(iw, sc, _SC_FROZEN_LO, _SC_FROZEN_HI, active)
        else:
            for i in range(3):
                st = iw[IW_STATUS, i]
                if not select:
                    sc[i, WS_X] = 0.0 if st == 0 else (sc[i, _SC_FROZEN_HI] if st > 0
                                                       else sc[i, _SC_FROZEN_LO])
                    continue
                lower, upper = sc[i, _SC_LO], sc[i, _SC_HI]
                sc[i, WS_X] = min(upper, max(lower, 0.0)) if active[i] else 0.0
                iw[IW_STATUS, i] = 0 if not active[i] or lower <= 0.0 <= upper else (
                    1 if upper < 0.0 else -1)
        if select:
            for i in range(3):
                st = iw[IW_STATUS, i]
                iw[_IW_SOURCE, i] = 1 if ((st > 0 and sc[i, _SC_HI] < limit)
                                          or (st < 0 and sc[i, _SC_LO] > -limit)) else 0
        _switch_margins(sc, iw, active, tphase != _FLIGHT, limit, constrained, aux)
        cone_bound = False
        for i in range(3):
            if active[i]:
                x = sc[i, WS_X]
                lower, upper = sc[i, _SC_LO], sc[i, _SC_HI]
                fy += mg * sc[0, WS_A + i] * x
                fz += mg * sc[1, WS_A + i] * x
                mm += mgl * sc[2, WS_A + i] * x
                tau[i] = mgl * x
                power += tau[i] * sc[i, _SC_RATE]
                aux[_AUX_FN + i] += tau[i] * sc[1, WS_A + i] / l0
                aux[_AUX_FT + i] += tau[i] * sc[0, WS_A + i] / l0
                tol = 1e-12 * limit
                saturated = saturated or abs(x) >= limit - tol
                cone_bound = cone_bound or (x >= upper - tol and upper < limit - tol) \
                    or (x <= lower + tol and lower > tol - limit)
        aux[_AUX_CONE] = 1.0 if cone_bound else 0.0
    aux[_AUX_SLIP] = 1.0 if slip else 0.0
    aux[_AUX_SAT] = 1.0 if saturated else 0.0
    aux[_AUX_FERR] = (fy - gy) ** 2 + (fz - gz) ** 2
    aux[_AUX_MERR] = (mm - moment_star) ** 2
    ds[row, 0], ds[row, 1], ds[row, 2] = yd, zd, ald
    ds[row, 3] = fy / m
    ds[row, 4] = fz / m - g
    ds[row, 5] = mm / par[_INERTIA]
    ds[row, 6] = power
    ds[row, 7] = loss


@njit(**_JIT)
def _guards(s: npt.NDArray[np.float64], legs: npt.NDArray[np.int64],
            geo: npt.NDArray[np.float64], par: npt.NDArray[np.float64],
            out: npt.NDArray[np.float64]) -> None:
    """Event functions; an event fires when one goes from >= 0 to < 0 (inactive ones are 1)."""
    y, z, al, yd, zd, ald = s[0], s[1], s[2], s[3], s[4], s[5]
    l0 = par[_L0]
    ca, sa = math.cos(al), math.sin(al)
    ideal = par[_MODE] == _IDEAL
    for i in range(3):
        out[i] = 1.0
        if ideal:
            continue
        d = par[_D + i]
        hy, hz = y + d * ca, z + d * sa
        if legs[i] == _WAITING:
            out[i] = hz - l0 * math.cos(geo[_PHI + i])  # toe height of the held leg
        elif legs[i] == _CONTACT:
            ly = hy - geo[_TOE + i]
            r = math.sqrt(ly * ly + hz * hz)
            if par[_UNILATERAL] != 0.0:
                rd = (ly * (yd - d * sa * ald) + hz * (zd + d * ca * ald)) / r
                out[i] = par[_K + i] * (l0 - r) - par[_B + i] * rd
            else:
                out[i] = l0 - r
    tphase = legs[_TPHASE]
    vy = y - geo[_CVY]
    rv = math.sqrt(vy * vy + z * z)
    out[_G_BOTTOM] = -(vy * yd + z * zd) / rv if tphase == _COMPRESSION else 1.0
    out[_G_LIFTOFF] = par[_R_LO] - rv if tphase == _DECOMPRESSION else 1.0
    out[_G_APEX] = zd if tphase == _FLIGHT else 1.0
    for i in range(3):
        out[_G_SWITCH + i] = 1.0  # the adaptive kernel sets the active-set margins


@njit(**_JIT)
def _rk4(s: npt.NDArray[np.float64], h: float, k: npt.NDArray[np.float64],
         legs: npt.NDArray[np.int64], geo: npt.NDArray[np.float64],
         par: npt.NDArray[np.float64], out: npt.NDArray[np.float64],
         tmp: npt.NDArray[np.float64], tau: npt.NDArray[np.float64],
         aux: npt.NDArray[np.float64], sc: npt.NDArray[np.float64],
         active: npt.NDArray[np.bool_], iw: npt.NDArray[np.int64],
         stats: npt.NDArray[np.float64]) -> None:
    """One classical Runge-Kutta step of length h from s (k[0] = f(s) given; stages into k[1:4])
    into out."""
    for stage in range(1, 4):
        c = 0.5 * h if stage < 3 else h
        for j in range(_N_STATE):
            tmp[j] = s[j] + c * k[stage - 1, j]
        _rhs(tmp, legs, geo, par, k, stage, tau, aux, sc, active, iw, True)
    for j in range(_N_STATE):
        out[j] = s[j] + h / 6.0 * (k[0, j] + 2.0 * k[1, j] + 2.0 * k[2, j] + k[3, j])
    stats[_O_RHS] += 3.0


@njit(**_JIT)
def _trial_step(s: npt.NDArray[np.float64], h: float, k: npt.NDArray[np.float64],
                legs: npt.NDArray[np.int64], geo: npt.NDArray[np.float64],
                par: npt.NDArray[np.float64], out: npt.NDArray[np.float64],
                tmp: npt.NDArray[np.float64], tau: npt.NDArray[np.float64],
                aux: npt.NDArray[np.float64], sc: npt.NDArray[np.float64],
                active: npt.NDArray[np.bool_], iw: npt.NDArray[np.int64],
                scale: npt.NDArray[np.float64], stats: npt.NDArray[np.float64]) -> float:
    """One embedded Runge-Kutta step (_TABLEAU) of length h from s (k[0] = f(s) given) into out.

    On exit k[-1] = f(out) (the first stage of the next step) and tau, aux are out's. Returns
    the RMS error estimate over the tolerance rtol (scale_i + |s_i|) (<= 1 accepts the step).
    """
    n = _TABLEAU.shape[0]
    for stage in range(1, n):
        for j in range(_N_STATE):
            acc = 0.0
            for i in range(stage):
                acc += _TABLEAU[stage, i] * k[i, j]
            tmp[j] = s[j] + h * acc
        if stage == n - 1:
            for j in range(_N_STATE):
                out[j] = tmp[j]
        _rhs(tmp, legs, geo, par, k, stage, tau, aux, sc, active, iw, False)
        stats[_O_RHS] += 1.0
    err = 0.0
    for j in range(_N_STATE):
        e = 0.0
        for i in range(n):
            e += _ERROR[i] * k[i, j]
        err += (h * e / (scale[j] + max(abs(s[j]), abs(out[j])))) ** 2
    return float(math.sqrt(err / _N_STATE) / par[_RTOL])


@njit(**_JIT)
def _dense(s: npt.NDArray[np.float64], s_new: npt.NDArray[np.float64],
           f: npt.NDArray[np.float64], f_new: npt.NDArray[np.float64], h: float, dt: float,
           out: npt.NDArray[np.float64]) -> None:
    """The state dt into a step of length h from s to s_new (derivatives f, f_new): the cubic
    Hermite interpolant, third order as the step."""
    th = dt / h
    h00 = (1.0 + 2.0 * th) * (1.0 - th) ** 2
    h10 = th * (1.0 - th) ** 2 * h
    h01 = th * th * (3.0 - 2.0 * th)
    h11 = th * th * (th - 1.0) * h
    for j in range(_N_STATE):
        out[j] = h00 * s[j] + h10 * f[j] + h01 * s_new[j] + h11 * f_new[j]


@njit(**_JIT)
def _body_clearance(z: float, al: float, par: npt.NDArray[np.float64]) -> float:
    """Height of the lowest bottom corner or hip above the ground [m]."""
    ca, sa = math.cos(al), math.sin(al)
    low: float = z - par[_HALF_H] * ca - par[_HALF_L] * abs(sa)
    for i in range(3):
        low = min(low, z + par[_D + i] * sa)
    return low


@njit(**_JIT)
def _flight_failure(y0: float, z0: float, zd0: float, al0: float, ald: float, duration: float,
                    par: npt.NDArray[np.float64]) -> float:
    """First sampled time of a ballistic flight with the body down or over, else -1."""
    for j in range(_FLIGHT_CHECKS + 1):
        t = duration * j / _FLIGHT_CHECKS
        al = al0 + ald * t
        z = z0 + zd0 * t - 0.5 * par[_G] * t * t
        if abs(al) > par[_PITCH_LIMIT] or _body_clearance(z, al, par) <= 0.0:
            return t
    return -1.0


@njit(**_JIT)
def _record_flight(rec: npt.NDArray[np.float64], out: npt.NDArray[np.float64], t0: float,
                   y0: float, z0: float, al0: float, yd: float, zd0: float, ald: float,
                   duration: float, geo: npt.NDArray[np.float64], l0: float,
                   with_start: bool, with_end: bool, g: float) -> None:
    """Closed-form samples of a ballistic flight; legs at rest length and their held angles.

    A sample shared with the stance (the flight's start or end) is left to the stance record.
    """
    n_seg = max(1, min(_FLIGHT_SAMPLES, int(math.ceil(duration / 1e-3))))
    for j in range(0 if with_start else 1, n_seg + 1 if with_end else n_seg):
        n = int(out[_O_RECORDS])
        if n >= rec.shape[0]:
            return
        t = duration * j / n_seg
        row = rec[n]
        row[0] = t0 + t
        row[1] = y0 + yd * t
        row[2] = z0 + zd0 * t - 0.5 * g * t * t
        row[3] = al0 + ald * t
        row[4] = yd
        row[5] = zd0 - g * t
        row[6] = ald
        row[_C_PHASE] = 0.0
        for i in range(3):
            row[_C_R + i] = l0
            row[_C_TAU + i] = 0.0
            row[_C_PHI + i] = geo[_PHI + i]
        out[_O_RECORDS] = n + 1


@njit(**_JIT)
def _record_stance(rec: npt.NDArray[np.float64], out: npt.NDArray[np.float64], t: float,
                   s: npt.NDArray[np.float64], legs: npt.NDArray[np.int64],
                   geo: npt.NDArray[np.float64], par: npt.NDArray[np.float64],
                   tau: npt.NDArray[np.float64], aux: npt.NDArray[np.float64]) -> None:
    n = int(out[_O_RECORDS])
    if n >= rec.shape[0]:
        return
    row = rec[n]
    row[0] = t
    row[1:7] = s[0:6]
    tphase = legs[_TPHASE]
    row[_C_PHASE] = float(tphase)
    ca, sa = math.cos(s[2]), math.sin(s[2])
    for i in range(3):
        row[_C_R + i] = aux[_AUX_R + i]
        row[_C_TAU + i] = tau[i]
        if legs[i] == _CONTACT:
            hy, hz = s[0] + par[_D + i] * ca, s[1] + par[_D + i] * sa
            row[_C_PHI + i] = math.atan2(geo[_TOE + i] - hy, hz)
        else:
            row[_C_PHI + i] = geo[_PHI + i]
    out[_O_RECORDS] = n + 1


@njit(**_JIT)
def _contact_extremes(legs: npt.NDArray[np.int64], tau: npt.NDArray[np.float64],
                      aux: npt.NDArray[np.float64], par: npt.NDArray[np.float64],
                      out: npt.NDArray[np.float64]) -> None:
    """Fold one sample of the legs in contact into the per-leg extremes (_O_FN_MIN ...)."""
    floor = _RATIO_FLOOR * par[_M] * par[_G]
    for i in range(3):
        if legs[i] != _CONTACT:
            continue
        normal, tangential = aux[_AUX_FN + i], aux[_AUX_FT + i]
        if out[_O_TOUCHED + i] == 0.0:
            out[_O_TOUCHED + i] = 1.0
            out[_O_FN_MIN + i] = normal
        out[_O_FN_MIN + i] = min(out[_O_FN_MIN + i], normal)
        if normal > floor:
            out[_O_RATIO + i] = max(out[_O_RATIO + i], abs(tangential) / normal)
        out[_O_TAU_PEAK + i] = max(out[_O_TAU_PEAK + i], abs(tau[i]))


@njit(**_JIT)
def _leg_length(i: int, s: npt.NDArray[np.float64], geo: npt.NDArray[np.float64],
                par: npt.NDArray[np.float64]) -> float:
    """Hip-to-toe distance of leg i in contact [m]."""
    d = par[_D + i]
    ly = s[0] + d * math.cos(s[2]) - geo[_TOE + i]
    hz = s[1] + d * math.sin(s[2])
    return math.sqrt(ly * ly + hz * hz)


@njit(**_JIT)
def _finite(s: npt.NDArray[np.float64]) -> bool:
    """Whether every entry of s is finite (without the temporary of np.isfinite)."""
    for value in s:
        if not math.isfinite(value):
            return False
    return True


@njit(**_JIT)
def _add_event(events: npt.NDArray[np.float64], out: npt.NDArray[np.float64], kind: int,
               t: float, leg: int) -> None:
    n = int(out[_O_EVENTS])
    if n < events.shape[0]:
        events[n, 0] = kind
        events[n, 1] = t
        events[n, 2] = leg
        out[_O_EVENTS] = n + 1


@njit(**_JIT)
def _leg_touchdown(i: int, s: npt.NDArray[np.float64], legs: npt.NDArray[np.int64],
                   geo: npt.NDArray[np.float64], par: npt.NDArray[np.float64]) -> bool:
    """Put leg i's toe down under its held angle; False if the hip is moving away (a graze)."""
    d, phi, l0 = par[_D + i], geo[_PHI + i], par[_L0]
    ca, sa = math.cos(s[2]), math.sin(s[2])
    hyd, hzd = s[3] - d * sa * s[5], s[4] + d * ca * s[5]
    geo[_TOE + i] = s[0] + d * ca + l0 * math.sin(phi)
    if -math.sin(phi) * hyd + math.cos(phi) * hzd > 0.0:
        legs[i] = _RETIRED
        return False
    legs[i] = _CONTACT
    return True


@njit(**_JIT)
def _stride_kernel(z_a: float, yd_a: float, al_a: float, ald_a: float,
                   par: npt.NDArray[np.float64], out: npt.NDArray[np.float64],
                   events: npt.NDArray[np.float64], rec: npt.NDArray[np.float64],
                   record: bool, work: npt.NDArray[np.float64],
                   int_work: npt.NDArray[np.int64], flags: npt.NDArray[np.bool_]) -> int:
    """One stride from an apex at y = 0, t = 0; fills out, events, rec; returns a status.

    work, int_work and flags (zeros, at least _N_WORK, _N_INT_WORK, 3 entries) hold every array
    of the stride, taken as unmanaged views (jit.unmanaged_view), as are par and out: the
    kernel's calls pass ~10 arrays each ~10^3 times a stride.
    """
    par = unmanaged_view(par, 0, _N_PAR)
    out = unmanaged_view(out, 0, _N_OUT)
    out[:] = 0.0
    g, l0 = par[_G], par[_L0]
    theta, r_td = par[_THETA], par[_R_TD]
    ideal = par[_MODE] == _IDEAL
    z_td = r_td * math.cos(theta)
    out[_O_AL_MIN] = out[_O_AL_MAX] = al_a
    if z_a <= z_td:
        return _NO_TOUCHDOWN
    # Flight to the template touchdown.
    t = math.sqrt(2.0 * (z_a - z_td) / g)
    s = unmanaged_view(work, _W_S, _N_STATE)
    s[0], s[1], s[2], s[3], s[4], s[5] = yd_a * t, z_td, al_a + ald_a * t, yd_a, -g * t, ald_a
    geo = unmanaged_view(work, _W_GEO, 8)
    legs = unmanaged_view(int_work, 0, 4)
    for i in range(3):
        geo[_PHI + i] = placed_leg_angle(z_td, s[2], par[_D + i], l0,
                                         par[_AHEAD + i] != 0.0, par[_BIAS])
    out[_O_AL_MIN] = min(al_a, s[2])
    out[_O_AL_MAX] = max(al_a, s[2])
    t_fail = _flight_failure(0.0, z_a, 0.0, al_a, ald_a, t, par)
    if record:
        _record_flight(rec, out, 0.0, 0.0, z_a, al_a, yd_a, 0.0, ald_a,
                       t if t_fail < 0.0 else t_fail, geo, l0, True, t_fail >= 0.0, g)
    if t_fail >= 0.0:
        out[_O_T_FAIL] = t_fail
        return _FELL_OVER if abs(al_a + ald_a * t_fail) > par[_PITCH_LIMIT] else _GROUND_CONTACT
    out[_O_T_FAIL] = t
    _add_event(events, out, _EV_TOUCHDOWN, t, -1)
    geo[_CVY] = s[0] + r_td * math.sin(theta)
    geo[_RHO] = r_td
    legs[_TPHASE] = _COMPRESSION
    for i in range(3):
        if ideal:  # the legs carry no force: placed only to be drawn
            _leg_touchdown(i, s, legs, geo, par)
            legs[i] = _CONTACT
        elif par[_STANCE_LEG + i] == 0.0:
            legs[i] = _RETIRED  # held clear of the ground
        elif (s[1] + par[_D + i] * math.sin(s[2]) - l0 * math.cos(geo[_PHI + i])
              < _LATE_TOE * l0):  # else the toe is still above the ground: it waits
            _add_event(events, out, _EV_TOUCHDOWN, t, i)
            if not _leg_touchdown(i, s, legs, geo, par):
                _add_event(events, out, _EV_LIFTOFF, t, i)
    # Stance.
    k = unmanaged_view(work, _W_K, (_K_ROWS, _N_STATE))
    tmp = unmanaged_view(work, _W_TMP, _N_STATE)
    s_new = unmanaged_view(work, _W_S_NEW, _N_STATE)
    s_try = unmanaged_view(work, _W_S_TRY, _N_STATE)
    tau = unmanaged_view(work, _W_TAU, 3)
    aux = unmanaged_view(work, _W_AUX, _N_AUX)
    sc = unmanaged_view(work, _W_SC, (3, _N_SC))
    active = unmanaged_view(flags, 0, 3)
    iw = unmanaged_view(int_work, 4, (3, 3))  # least-squares scratch, active set, sources
    iw[IW_STATUS, 0] = NO_WARM_START
    g_old = unmanaged_view(work, _W_G_OLD, _N_GUARDS)
    g_full = unmanaged_view(work, _W_G_FULL, _N_GUARDS)
    g_try = unmanaged_view(work, _W_G_TRY, _N_GUARDS)
    s_hi = unmanaged_view(work, _W_S_HI, _N_STATE)
    ahead = unmanaged_view(work, _W_AHEAD, _N_STATE)
    g_hi_all = unmanaged_view(work, _W_G_HI, _N_GUARDS)
    t_stance0 = t
    t_end = t + par[_T_LIMIT]
    # Step size: error-controlled, at most par[_STEP]; error scales per state component.
    h = h_max = par[_STEP]
    adaptive = par[_RTOL] > 0.0
    h_min = 1e-10 * h_max
    v, e = math.sqrt(g * l0), par[_M] * g * l0
    scale = unmanaged_view(work, _W_SCALE, _N_STATE)
    scale[0], scale[1], scale[2], scale[3] = l0, l0, 1.0, v
    scale[4], scale[5], scale[6], scale[7] = v, v / l0, e, e
    r_min = MIN_LEG_FRACTION * l0
    fresh = False  # whether k[0], tau and aux hold f(s) in the current mode
    # Adaptive: the active set is chosen at the stance's start and after each contact or
    # phase event, and frozen in between; its switches are events (flipped, not chosen: at a
    # switch both sets solve the problem).
    select = True
    switched = False  # the last step ended at an active-set switch
    while True:
        if not fresh:
            _rhs(s, legs, geo, par, k, 0, tau, aux, sc, active, iw, select or not adaptive)
            select = False
            out[_O_RHS] += 1.0
            worst = min(aux[_AUX_MARGIN], aux[_AUX_MARGIN + 1], aux[_AUX_MARGIN + 2])
            if adaptive and worst < (-_SWITCHED_ROUNDING if switched else -_MARGIN_ROUNDING):
                # The set chosen ahead of a switch is already wrong here (after a switch: by
                # more than the switch's location leaves; a cluster of switches within the
                # look-ahead): choose it here, before the state's torques are used.
                _rhs(s, legs, geo, par, k, 0, tau, aux, sc, active, iw, True)
                out[_O_RHS] += 1.0
        if record:
            _record_stance(rec, out, t, s, legs, geo, par, tau, aux)
        for i in range(3):
            if legs[i] == _CONTACT and aux[_AUX_R + i] < r_min and not ideal:
                out[_O_T_FAIL] = t
                return _LEG_COLLAPSE
        if not ideal:
            _contact_extremes(legs, tau, aux, par, out)
        if aux[_AUX_SLIP] != 0.0:
            out[_O_T_FAIL] = t
            return _SLIP
        if abs(s[2]) > par[_PITCH_LIMIT]:
            out[_O_T_FAIL] = t
            return _FELL_OVER
        if _body_clearance(s[1], s[2], par) <= 0.0:
            out[_O_T_FAIL] = t
            return _GROUND_CONTACT
        # Stride over once the template is airborne and no leg is on the ground.
        on_ground = False
        waiting = False
        for i in range(3):
            on_ground = on_ground or legs[i] == _CONTACT
            waiting = waiting or legs[i] == _WAITING
        if legs[_TPHASE] != _FLIGHT and not ideal and not on_ground and not waiting:
            if legs[_TPHASE] == _COMPRESSION:
                out[_O_T_FAIL] = t
                return _NO_BOTTOM
            legs[_TPHASE] = _FLIGHT  # every leg is off before the virtual leg reached r_lo
            _add_event(events, out, _EV_LIFTOFF, t, -1)
            out[_O_STANCE_TIME] = t - t_stance0
            if s[4] <= 0.0:
                out[_O_T_FAIL] = t
                return _NEGATIVE_LIFTOFF_VELOCITY
        if legs[_TPHASE] == _FLIGHT and (ideal or not (on_ground or waiting)):
            break
        if t > t_end or out[_O_STEPS] >= _MAX_STANCE_STEPS:
            out[_O_T_FAIL] = t
            return _NO_LIFTOFF
        if not _finite(s):
            out[_O_T_FAIL] = t
            return _INTEGRATION
        # Diagnostics of the template stance: rectangle rule on the step-start values.
        in_stance = legs[_TPHASE] != _FLIGHT
        sat0, ferr0, merr0 = aux[_AUX_SAT], aux[_AUX_FERR], aux[_AUX_MERR]
        cone0 = aux[_AUX_CONE]
        if in_stance:
            for i in range(3):
                out[_O_TAU_MAX] = max(out[_O_TAU_MAX], abs(tau[i]))
        if fresh:
            g_old[:] = g_full  # the guards of the last step's end, in the same mode
        else:
            _guards(s, legs, geo, par, g_old)
            if adaptive:
                for i in range(3):
                    # A margin rounded below zero at its switch still fires when it crosses.
                    # (After a switch the step may start a little before it: at zero too.)
                    margin = aux[_AUX_MARGIN + i]
                    rounded = switched or -_MARGIN_ROUNDING < margin
                    g_old[_G_SWITCH + i] = 0.0 if rounded and margin < 0.0 else margin
        fresh = False
        switched = False
        if not adaptive:
            _rk4(s, h, k, legs, geo, par, s_new, tmp, tau, aux, sc, active, iw, out)
            h_try = h_next = h
        else:
            # A step over the tolerance is redone with h err^(-1/3), which tends to h as err
            # tends to 1 (a redo does not jump); the last redo is kept whatever its error.
            h_try = h
            err = _trial_step(s, h, k, legs, geo, par, s_new, tmp, tau, aux, sc, active, iw,
                              scale, out)
            for _ in range(_MAX_REDOS):
                if err <= 1.0 or h < h_min:
                    break
                h *= max(0.2, err ** (-1.0 / _ERROR_ORDER)) if err == err else 0.2
                err = _trial_step(s, h, k, legs, geo, par, s_new, tmp, tau, aux, sc, active,
                                  iw, scale, out)
            if not (err == err and h >= h_min):
                out[_O_T_FAIL] = t
                return _INTEGRATION
            h_next = min(h_max, h * min(5.0, 0.9 * max(err, 1e-12) ** (-1.0 / _ERROR_ORDER)))
        out[_O_STEPS] += 1.0
        _guards(s_new, legs, geo, par, g_full)
        switching = False
        if adaptive:
            g_full[_G_SWITCH:] = aux[_AUX_MARGIN:_AUX_MARGIN + 3]  # s_new's (FSAL stage)
            for j in range(_G_SWITCH, _N_GUARDS):
                switching = switching or (g_old[j] >= 0.0 and g_full[j] < 0.0)
        # Earliest crossing: locate each crossing guard on the step's cubic interpolant, keep
        # the first. The state and guards at the earliest crossing so far are kept (s_hi,
        # g_hi_all), so that a later guard's check does not interpolate again.
        step = h
        first = -1
        have_hi = False
        for j in range(_N_GUARDS):
            if not (g_old[j] >= 0.0 and g_full[j] < 0.0):
                continue
            lo, hi, g_lo, g_hi = 0.0, step, g_old[j], g_full[j]
            if first >= 0:
                # Does guard j cross before the current earliest event? Only then refine it.
                g_hi = g_hi_all[j] if have_hi else g_full[j]
                if not g_hi < 0.0:
                    continue
            side = 0
            switch = j >= _G_SWITCH
            n_iterations = _SWITCH_ITERATIONS if switch else 60
            # The margins at a point are the right-hand side's: a switch's iterations need them,
            # another event's only at the point it ends the step (filled in after its loop).
            margins = switching and switch
            moved = False
            for iteration in range(n_iterations):
                if hi - lo <= 1e-13 * h_max:
                    break
                mid = (lo * g_hi - hi * g_lo) / (g_hi - g_lo)
                if not lo < mid < hi:
                    mid = 0.5 * (lo + hi)
                if adaptive:
                    _dense(s, s_new, k[0], k[_TABLEAU.shape[0] - 1], h, mid, s_try)
                    if margins:  # the right-hand side into k's scratch row (unused)
                        _rhs(s_try, legs, geo, par, k, _K_SCRATCH, tau, aux, sc, active, iw,
                             False)
                        out[_O_RHS] += 1.0
                else:
                    _rk4(s, mid, k, legs, geo, par, s_try, tmp, tau, aux, sc, active, iw, out)
                _guards(s_try, legs, geo, par, g_try)
                if margins:
                    g_try[_G_SWITCH:] = aux[_AUX_MARGIN:_AUX_MARGIN + 3]
                gm = g_try[j]
                if gm < 0.0:
                    hi, g_hi = mid, gm
                    s_hi[:] = s_try
                    g_hi_all[:] = g_try
                    have_hi = moved = True
                    if side == -1:
                        g_lo *= 0.5  # Illinois: keep the secant from stalling on one side
                    side = -1
                else:
                    lo, g_lo = mid, gm
                    if side == 1:
                        g_hi *= 0.5
                    side = 1
                    if iteration == n_iterations - 1 and j >= _G_SWITCH:
                        # A switch ends the step at the last secant point, either side of its
                        # margin's zero (the right-hand side is continuous across it).
                        hi = mid
                        s_hi[:] = s_try
                        g_hi_all[:] = g_try
                        have_hi = True
            if moved and switching and not switch:
                _rhs(s_hi, legs, geo, par, k, _K_SCRATCH, tau, aux, sc, active, iw, False)
                out[_O_RHS] += 1.0
                g_hi_all[_G_SWITCH:] = aux[_AUX_MARGIN:_AUX_MARGIN + 3]
            step = hi
            first = j
            # The secant's next estimate of the zero, where a switch's new set is chosen.
            zero = (lo * g_hi - hi * g_lo) / (g_hi - g_lo) if g_hi < g_lo else hi
            zero = zero if lo <= zero <= hi else hi
        if first >= _G_SWITCH:  # the state just after the switch, where the new set is chosen
            _dense(s, s_new, k[0], k[_TABLEAU.shape[0] - 1], h,
                   max(step, zero) + _SWITCH_LOOKAHEAD * h_max, ahead)
        if have_hi:
            s_new[:] = s_hi
            g_full[:] = g_hi_all
        t += step
        s[:] = s_new
        if in_stance:
            out[_O_SAT_TIME] += step * sat0
            out[_O_CONE_TIME] += step * cone0
            out[_O_FERR] += step * ferr0
            out[_O_MERR] += step * merr0
        out[_O_AL_MIN] = min(out[_O_AL_MIN], s[2])
        out[_O_AL_MAX] = max(out[_O_AL_MAX], s[2])
        # After an event at the fraction theta of the step, the next step's length moves from
        # the step's own (theta -> 0: as if the event began the next step) to h_next.
        h = h_try + step / h * (h_next - h_try) if first >= 0 else h_next
        if first < 0 and adaptive:
            # First same as last: the step's last stage is f(s), and tau, aux are s's.
            k[0, :] = k[_TABLEAU.shape[0] - 1]
            fresh = True
        if first < 0:
            continue
        # Apply every event that has fired at this instant (simultaneous legs by symmetry).
        status = _OK
        flips = 0  # legs whose active-set margin crossed, as bits
        for j in range(_N_GUARDS):
            if not (j == first or (g_old[j] > 0.0 and g_full[j] < 1e-12 * l0)):
                continue
            if j >= _G_SWITCH:
                flips |= 1 << (j - _G_SWITCH)
                continue
            select = True  # a contact or phase event: the active set is chosen anew
            if j < 3:
                if legs[j] == _WAITING:
                    _add_event(events, out, _EV_TOUCHDOWN, t, j)
                    if not _leg_touchdown(j, s, legs, geo, par):
                        _add_event(events, out, _EV_LIFTOFF, t, j)
                elif legs[j] == _CONTACT:
                    legs[j] = _RETIRED
                    _add_event(events, out, _EV_LIFTOFF, t, j)
                    # A unilateral leg leaves still compressed (its damper held it); the
                    # massless leg's spring energy is released off the body.
                    squeeze = l0 - _leg_length(j, s, geo, par)
                    out[_O_W_RELEASE] += 0.5 * par[_K + j] * squeeze * squeeze
            elif j == _G_BOTTOM:
                _add_event(events, out, _EV_BOTTOM, t, -1)
                legs[_TPHASE] = _DECOMPRESSION
                geo[_RHO] = par[_R_LO]
                vy = s[0] - geo[_CVY]
                if math.sqrt(vy * vy + s[1] * s[1]) >= par[_R_LO]:
                    status = _NO_LIFTOFF  # bottom at or beyond r_lo: it cannot re-extend to it
                    break
            elif j == _G_LIFTOFF:
                _add_event(events, out, _EV_LIFTOFF, t, -1)
                legs[_TPHASE] = _FLIGHT
                out[_O_STANCE_TIME] = t - t_stance0
                for i in range(3):
                    if legs[i] == _WAITING or ideal:
                        legs[i] = _RETIRED
                if s[4] <= 0.0:
                    status = _NEGATIVE_LIFTOFF_VELOCITY
                    break
            else:
                status = _NO_LIFTOFF  # the apex came with a leg still on the ground
                break
        if status == _OK and flips and not select:
            # An active-set switch: at it both sets solve the problem, so the new set is the
            # exact solve's a little ahead; a cone closed if no torque keeps its toe in it there.
            _predict_switch(sc, iw, flips)
            _rhs(ahead, legs, geo, par, k, _K_SCRATCH, tau, aux, sc, active, iw, True)
            out[_O_RHS] += 1.0
            switched = True
            if aux[_AUX_SLIP] != 0.0:
                status = _SLIP
        if status != _OK:
            out[_O_T_FAIL] = t
            if record:
                _rhs(s, legs, geo, par, k, 0, tau, aux, sc, active, iw, True)
                _record_stance(rec, out, t, s, legs, geo, par, tau, aux)
            return status
    # Flight to the next apex.
    t_rise = s[4] / g
    t_fail = _flight_failure(s[0], s[1], s[4], s[2], s[5], t_rise, par)
    if record:
        _record_flight(rec, out, t, s[0], s[1], s[2], s[3], s[4], s[5],
                       t_rise if t_fail < 0.0 else t_fail, geo, l0, False, True, g)
    if t_fail >= 0.0:
        out[_O_T_FAIL] = t + t_fail
        fell = abs(s[2] + s[5] * t_fail) > par[_PITCH_LIMIT]
        return _FELL_OVER if fell else _GROUND_CONTACT
    out[_O_Z] = s[1] + 0.5 * s[4] * t_rise
    out[_O_YD] = s[3]
    out[_O_AL] = s[2] + s[5] * t_rise
    out[_O_ALD] = s[5]
    out[_O_Y] = s[0] + s[3] * t_rise
    out[_O_T] = t + t_rise
    out[_O_W_MOTOR] = s[6]
    out[_O_W_DAMP] = s[7]
    out[_O_AL_MIN] = min(out[_O_AL_MIN], out[_O_AL])
    out[_O_AL_MAX] = max(out[_O_AL_MAX], out[_O_AL])
    _add_event(events, out, _EV_APEX, out[_O_T], -1)
    return _OK


@functools.lru_cache(maxsize=64)
def _plant_parameters(params: SlimpodParams, embedding: EmbeddingSettings,
                      options: SlimpodOptions) -> npt.NDArray[np.float64]:
    """The parameter vector's entries that do not depend on the command (cached: a sweep or a
    closed loop calls the kernel with the same plant stride after stride)."""
    template = params.template()
    k_alpha, d_alpha = embedding.pitch_gains(params)
    par = np.zeros(_N_PAR)
    par[_M], par[_INERTIA], par[_G], par[_L0] = (params.mass, params.inertia, params.gravity,
                                                 params.rest_length)
    par[_K:_K + 3] = params.leg_stiffness
    par[_B:_B + 3] = params.leg_damping
    par[_D:_D + 3] = params.hip_offsets
    par[_TAU_MAX], par[_KV], par[_BV] = (params.torque_limit, template.stiffness,
                                         template.damping)
    par[_K_ALPHA], par[_D_ALPHA] = k_alpha, d_alpha
    par[_W:_W + 3] = embedding.weights
    par[_LAMBDA], par[_MODE] = embedding.regularisation, float(embedding.mode)
    par[_UNILATERAL] = float(options.unilateral)
    par[_HALF_L], par[_HALF_H] = 0.5 * options.body_length, 0.5 * options.body_height
    par[_PITCH_LIMIT] = options.pitch_limit
    # Fastest time scale: the template's bounce, the legs' pitch stiffness, the pitch PD.
    d_max = max(abs(d) for d in params.hip_offsets)
    omega = max(math.sqrt(template.stiffness / params.mass),
                math.sqrt(template.stiffness * d_max**2 / params.inertia),
                math.sqrt(k_alpha / params.inertia), d_alpha / params.inertia)
    par[_STEP] = options.step_fraction / omega
    par[_RTOL] = 0.0
    if options.tolerance is not None:
        par[_STEP] = _ADAPTIVE_MAX_STEP / omega
        par[_RTOL] = options.tolerance
    bounce = math.pi * math.sqrt(params.mass / template.stiffness)
    par[_T_LIMIT] = 20.0 * bounce
    par[_AHEAD:_AHEAD + 3] = embedding.toe_ahead
    par[_MU] = -1.0 if options.friction is None else options.friction
    par[_BIAS] = embedding.placement_pitch_bias
    par[_STANCE_LEG:_STANCE_LEG + 3] = params.stance_legs
    par[_SPLIT] = embedding.traction_split_weight
    par.flags.writeable = False
    return par


_NO_RECORDS = np.empty((0, _N_COLS))
# The one output vector of _stride_outputs: the status, the kernel's out, its events (rows of
# kind, time, leg).
_R_STATUS, _R_OUT, _R_EVENTS = 0, 1, 1 + _N_OUT
_N_RESULT = _R_EVENTS + 3 * _MAX_EVENTS


@njit(**_JIT)
def _stride_outputs(z_a: float, yd_a: float, al_a: float, ald_a: float, theta: float,
                    r_td: float, r_lo: float, torque: float, proportional: bool,
                    plant: npt.NDArray[np.float64], record: bool,
                    rec: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """`_stride_kernel` from the apex's and the command's scalars and the plant's parameter
    vector (_plant_parameters): the one output vector (_R_*), a non-finite output an
    integration failure. Called from Python with few arguments and one result, it costs less
    than filling the parameters, out and events there."""
    par = plant.copy()
    par[_THETA], par[_R_TD], par[_R_LO], par[_TAU_CMD] = theta, r_td, r_lo, torque
    par[_LAW] = 1.0 if proportional else 0.0
    out = np.empty(_N_OUT)
    events = np.empty((_MAX_EVENTS, 3))
    status = _stride_kernel(z_a, yd_a, al_a, ald_a, par, out, events, rec, record,
                            np.zeros(_N_WORK), np.zeros(_N_INT_WORK, dtype=np.int64),
                            np.zeros(3, dtype=np.bool_))
    if status == _OK and not _finite(out):
        status = _INTEGRATION
    result = np.empty(_N_RESULT)
    result[_R_STATUS] = status
    result[_R_OUT:_R_EVENTS] = out
    for n in range(_MAX_EVENTS):
        for j in range(3):
            result[_R_EVENTS + 3 * n + j] = events[n, j]
    return result


def simulate_stride(apex: Apex, command: Command, params: SlimpodParams, *,
                    trajectory: bool = False, embedding: EmbeddingSettings = DEFAULT_EMBEDDING,
                    options: SlimpodOptions = DEFAULT_OPTIONS) -> StrideResult:
    """Simulate one apex-to-apex stride of the Slimpod under the embedded template command.

    Parameters
    ----------
    apex : Apex
        Starting apex: height z [m], forward speed y_dot [m/s], pitch alpha (nose up positive)
        [rad], pitch rate [rad/s], position y [m], time [s].
    command : Command
        The template's decision: touchdown angle theta_td [rad] (virtual toe ahead of the COM
        positive), virtual leg length at touchdown r_td [m] (template rest length until the
        virtual bottom), at lift-off r_lo [m] (rest length after it), SLIP-T hip torque tau
        [N m] (tau > 0 pushes forward).
    params : SlimpodParams
        Body mass and inertia, leg stiffness, damping and rest length, hip offsets, hip torque
        limit, gravity (SI).
    trajectory : bool
        Also return a `Trajectory` with 3 legs: every integrator step and event in stance,
        1 ms closed-form samples in flight; leg_length [m], hip_torque [N m] (motor torque on
        the leg, counter-clockwise positive) and leg_angle [rad] (world, from vertical, toe
        ahead of the hip positive); in the ideal embedding the legs carry no force and are
        drawn from their placed toes. Off by default, and then nothing is recorded.
    embedding : EmbeddingSettings
        Stance controller (least-squares embedding, ideal embedding, or passive legs).
    options : SlimpodOptions
        Pitch limit, body outline, contact model (default unilateral with friction cones,
        mu = 0.8; `CONTACT_MODELS["bilateral"]` is the ablation), integration step.

    Returns
    -------
    StrideResult
        `next_apex` (height, speed, pitch, pitch rate, position, time) or a typed `failure`
        (no touchdown, no bottom, no lift-off, ground contact of a hip or body corner, leg
        collapse below 0.2 l0, z_dot <= 0 at the virtual lift-off, fell over beyond the pitch
        limit, integration, slip out of a friction cone), never NaN. `events`: template
        touchdown, bottom, lift-off and the apex (leg None), per-leg touchdown and lift-off
        (leg 0 front, 1 middle, 2 rear; none in the ideal embedding), in time order, or
        "fall" last. `diagnostics` (SI):
        torque_saturation (fraction of the template stance with a hip torque at its limit),
        friction_bound (fraction with a torque held at a friction-cone bound), max_torque
        [N m], force_error_rms [N] and moment_error_rms [N m] (achieved minus template
        wrench), motor_work, damping_loss and release_loss (spring energy of unilateral legs
        that lift off still compressed) [J], stance_time [s], pitch_min and pitch_max
        [rad] over the stride, rhs_evaluations. `contact`: per-leg `ContactExtremes` (min
        normal force, max friction ratio, peak hip torque; empty in the ideal embedding).

    References
    ----------
    Er & Ankarali, "Adaptive control of underactuated planar pronking hexapod", section
    "Dynamics of Slimpod Model"; physics.md D.2 (body and leg forces), D.3 (flight
    controller), D.4 (stance embedding), B.3 (events and guards).
    """
    if trajectory:
        rows = 2 * (_FLIGHT_SAMPLES + 1) + _MAX_STANCE_STEPS + 2 * _MAX_EVENTS + 8
        rec = np.empty((rows, _N_COLS))
    else:
        rec = _NO_RECORDS
    values = _stride_outputs(apex.height, apex.speed, apex.pitch, apex.pitch_rate,
                             float(command.angle), float(command.r_td), float(command.r_lo),
                             float(command.torque), command.torque_law == "proportional",
                             _plant_parameters(params, embedding, options), trajectory,
                             rec).tolist()
    out = values[_R_OUT:_R_EVENTS]
    status = int(values[_R_STATUS])
    failure = _FAILURES[status]
    next_apex = None
    if failure is None:
        next_apex = Apex.from_kernel(out[_O_Z], out[_O_YD], out[_O_AL], out[_O_ALD],
                                     apex.position + out[_O_Y], apex.time + out[_O_T])
    traj = None
    if trajectory and out[_O_RECORDS] > 0:
        traj = _trajectory(rec[: int(out[_O_RECORDS])], apex.time, apex.position)
    return unchecked(SlimpodStrideResult, next_apex=next_apex, failure=failure,
                     trajectory=traj,
                     _kernel=(values, apex, embedding.mode == EmbeddingMode.IDEAL))


class SlimpodStrideResult(StrideResult):
    """The `StrideResult` of `simulate_stride`: its `events`, `diagnostics` and `contact` are
    built from the kernel's output vector on first access (most callers read only the next
    apex), the same objects as built eagerly; everything else is a `StrideResult`'s."""

    #: The kernel's output vector (_R_*), the stride's apex, whether the embedding is ideal.
    _kernel: tuple[list[float], Apex, bool]

    @BuiltOnAccess
    def events(self) -> tuple[GaitEvent, ...]:
        values, apex, _ = self._kernel
        out = values[_R_OUT:_R_EVENTS]
        t0 = apex.time
        n = int(out[_O_EVENTS])
        rows = values[_R_EVENTS:_R_EVENTS + 3 * n]
        events = [unchecked(GaitEvent, kind=_EVENT_NAMES[int(kind)], time=t0 + time,
                            leg=None if leg < 0 else int(leg))
                  for kind, time, leg in zip(rows[0::3], rows[1::3], rows[2::3], strict=True)]
        if int(values[_R_STATUS]) != _OK:
            events.append(unchecked(GaitEvent, kind="fall", time=t0 + out[_O_T_FAIL],
                                    leg=None))
        return tuple(events)

    @BuiltOnAccess
    def diagnostics(self) -> dict[str, float]:
        return _diagnostics(self._kernel[0][_R_OUT:_R_EVENTS])

    @BuiltOnAccess
    def contact(self) -> tuple[ContactExtremes, ...]:
        values, _, ideal = self._kernel
        if ideal:
            return ()
        out = values[_R_OUT:_R_EVENTS]
        return tuple(unchecked(ContactExtremes, touched=out[_O_TOUCHED + i] != 0.0,
                               min_normal_force=out[_O_FN_MIN + i],
                               max_friction_ratio=out[_O_RATIO + i],
                               peak_hip_torque=out[_O_TAU_PEAK + i])
                     for i in range(3))


def _diagnostics(out: list[float]) -> dict[str, float]:
    stance = out[_O_STANCE_TIME]
    if stance > 0.0:
        saturation, cone = out[_O_SAT_TIME] / stance, out[_O_CONE_TIME] / stance
        force_rms, moment_rms = math.sqrt(out[_O_FERR] / stance), math.sqrt(out[_O_MERR] / stance)
    else:
        saturation = cone = force_rms = moment_rms = 0.0
    return {"torque_saturation": saturation, "friction_bound": cone,
            "max_torque": out[_O_TAU_MAX],
            "force_error_rms": force_rms, "moment_error_rms": moment_rms,
            "motor_work": out[_O_W_MOTOR], "damping_loss": out[_O_W_DAMP],
            "release_loss": out[_O_W_RELEASE],
            "stance_time": stance, "pitch_min": out[_O_AL_MIN], "pitch_max": out[_O_AL_MAX],
            "rhs_evaluations": out[_O_RHS]}


def _trajectory(rec: npt.NDArray[np.float64], t0: float, y0: float) -> Trajectory:
    phase = rec[:, _C_PHASE].astype(np.int8)
    return Trajectory(time=t0 + rec[:, 0], y=y0 + rec[:, 1], z=rec[:, 2].copy(),
                      pitch=rec[:, 3].copy(), y_dot=rec[:, 4].copy(), z_dot=rec[:, 5].copy(),
                      pitch_rate=rec[:, 6].copy(), phase=phase,
                      leg_length=rec[:, _C_R:_C_R + 3].copy(),
                      hip_torque=rec[:, _C_TAU:_C_TAU + 3].copy(),
                      leg_angle=rec[:, _C_PHI:_C_PHI + 3].copy())

