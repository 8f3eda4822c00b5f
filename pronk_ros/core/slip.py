"""The damped SLIP / SLIP-T template plant: one apex-to-apex stride (physics.md B, D.1).

Flight is ballistic and solved in closed form. Stance integrates (B1)-(B2) in polar coordinates
about the fixed toe with an adaptive explicit Runge-Kutta method of order 8, Hairer's DOP853
(its coefficients and its 5th/3rd-order error estimate are scipy's), compiled by numba: about
20 steps a stride at the tolerance used, where the Dormand-Prince 5(4) it replaced took 130-140.
The bottom (r_dot = 0, - to +) and lift-off (r = r_lo, upward) events are located by Newton
iteration on the length of the last Runge-Kutta step, so each event is as accurate as the
integration itself (~1e-12 relative), without a separate interpolant.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
from numba import njit
from scipy.integrate._ivp import dop853_coefficients as _dop853

from pronk_ros.core.jit import JIT as _JIT
from pronk_ros.core.parameters import SlipParams
from pronk_ros.core.states import (
    Apex,
    BuiltOnAccess,
    Command,
    FailureKind,
    GaitEvent,
    Phase,
    StrideResult,
    TorqueLaw,
    Trajectory,
)

#: Failure guards of physics.md B.3, as fractions of l0 and as cos(psi).
MIN_LEG_FRACTION = 0.2
MIN_COS_PSI = 0.05
#: Relative local error tolerance of the stance integrator (apex accurate to ~1e-12).
STANCE_RTOL = 1e-12
#: Default sample period of `Trajectory` [s].
SAMPLE_PERIOD = 1e-3

# Kernel status codes; index into KERNEL_FAILURES.
_OK = 0
_NO_TOUCHDOWN = 1
_NO_BOTTOM = 2
_NO_LIFTOFF = 3
_GROUND_CONTACT = 4
_LEG_COLLAPSE = 5
_NEGATIVE_LIFTOFF_VELOCITY = 6
_INTEGRATION = 7
KERNEL_FAILURES: tuple[FailureKind | None, ...] = (
    None, FailureKind.NO_TOUCHDOWN, FailureKind.NO_BOTTOM, FailureKind.NO_LIFTOFF,
    FailureKind.GROUND_CONTACT, FailureKind.LEG_COLLAPSE,
    FailureKind.NEGATIVE_LIFTOFF_VELOCITY, FailureKind.INTEGRATION)

# Layout of the kernel's output vector (times relative to the starting apex, y relative to it).
_T_TD, _T_B, _T_LO, _T_APEX, _T_FAIL = 0, 1, 2, 3, 4
_Y_TOE, _ZD_TD, _R_B, _PSI_B = 5, 6, 7, 8
_PSI_LO, _RD_LO, _PSID_LO, _YD_LO, _ZD_LO = 9, 10, 11, 12, 13
_Z_APEX, _YD_APEX, _Y_APEX = 14, 15, 16
_DISSIPATED, _STEPS, _RECORDS = 17, 18, 19
_N_OUT = 20

# Stance state: r, psi, r_dot, psi_dot and the energy dissipated by the damper so far.
_N_STATE = 5
# Phase codes as plain ints for the compiled kernel.
_COMPRESSION = int(Phase.COMPRESSION)
_DECOMPRESSION = int(Phase.DECOMPRESSION)
# Parameter vector of the stance right-hand side (_P_LAW: 1 for the proportional torque law).
_P_KM, _P_BM, _P_G, _P_TM, _P_RHO, _P_B, _P_LAW = 0, 1, 2, 3, 4, 5, 6
# Layout of the stride kernel's work array: y, p, scale, (t, h), the trial y, the stages k.
_W_Y, _W_P, _W_SCALE, _W_STATE, _W_Y_NEW, _W_K = 0, 5, 12, 17, 19, 24
_N_WORK = _W_K + (_dop853.N_STAGES + 1) * _N_STATE
# Columns of a trajectory record: t, r, psi, r_dot, psi_dot, r_ddot, psi_ddot, phase.
_N_REC_COLS = 8
_MAX_STEPS = 5000
#: A trajectory records every accepted step at this many equal sub-steps (each an RK step from
#: the step's start, so the integration is unchanged), for its cubic Hermite interpolation.
_RECORD_SUBSTEPS = 8

# DOP853: stages 1-11 (row s combines k[0:s]), the 8th-order weights as row 12 (the step's
# end, whose derivative k[12] starts the next step), and the 5th- and 3rd-order error weights.
_STAGES = _dop853.N_STAGES + 1
_LAST = _dop853.N_STAGES
_A = np.zeros((_STAGES, _dop853.N_STAGES))
_A[:_LAST] = _dop853.A[:_LAST, :_LAST]
_A[_LAST] = _dop853.B
_E5 = np.array(_dop853.E5[:_STAGES], dtype=np.float64)
_E3 = np.array(_dop853.E3[:_STAGES], dtype=np.float64)
#: Step-size exponent: -1 / (order of the error estimate + 1).
_EXPONENT = -1.0 / 8.0


#: Largest |psi - psi_0| for which `_cos_sin_near` expands about psi_0 (the series below
#: are then exact to rounding); a step's stages move psi by ~0.1 rad at most.
_NEAR = 0.1
# Their Taylor coefficients: (-1)^(n/2) / n! for cos, (-1)^((n-1)/2) / n! for sin.
_C2, _C4, _C6, _C8, _C10, _C12 = (
    (-1.0) ** (n // 2) / math.factorial(n) for n in (2, 4, 6, 8, 10, 12))
_S3, _S5, _S7, _S9, _S11 = ((-1.0) ** (n // 2) / math.factorial(n) for n in (3, 5, 7, 9, 11))


@njit(**_JIT)
def _cos_sin_near(psi: float, psi0: float, c0: float, s0: float) -> tuple[float, float]:
    """(cos psi, sin psi) from c0 = cos psi0, s0 = sin psi0 by the angle-sum formulas and the
    Taylor series of the small difference: one libm pair per Runge-Kutta step, not per stage."""
    d = psi - psi0
    if abs(d) > _NEAR:
        return math.cos(psi), math.sin(psi)
    d2 = d * d
    cos_d = 1.0 + d2 * (_C2 + d2 * (_C4 + d2 * (_C6 + d2 * (_C8 + d2 * (_C10 + d2 * _C12)))))
    sin_d = d * (1.0 + d2 * (_S3 + d2 * (_S5 + d2 * (_S7 + d2 * (_S9 + d2 * _S11)))))
    return c0 * cos_d - s0 * sin_d, s0 * cos_d + c0 * sin_d


@njit(**_JIT)
def _stance_rhs(y: npt.NDArray[np.float64], p: npt.NDArray[np.float64],
                dy: npt.NDArray[np.float64], cos_psi: float, sin_psi: float) -> None:
    """(B1)-(B2) per unit mass, plus the damper power b r_dot^2 (cos_psi, sin_psi of y[1])."""
    r, rd, psid = y[0], y[2], y[3]
    tm = p[_P_TM]
    if p[_P_LAW] != 0.0:  # tau = torque F_r / (m g), F_r / m = k/m (rho - r) - b/m r_dot
        tm *= (p[_P_KM] * (p[_P_RHO] - r) - p[_P_BM] * rd) / p[_P_G]
    dy[0] = rd
    dy[1] = psid
    dy[2] = r * psid * psid - p[_P_KM] * (r - p[_P_RHO]) - p[_P_BM] * rd - p[_P_G] * cos_psi
    inv_r = 1.0 / r
    dy[3] = (p[_P_G] * sin_psi - 2.0 * rd * psid + tm * inv_r) * inv_r
    dy[4] = p[_P_B] * rd * rd


@njit(**_JIT)
def _trial_step(y: npt.NDArray[np.float64], h: float, p: npt.NDArray[np.float64],
                k: npt.NDArray[np.float64], y_new: npt.NDArray[np.float64],
                scale: npt.NDArray[np.float64], rtol: float) -> float:
    """One DOP853 step of length h from y (k[0] = f(y) on entry); k[_LAST] = f(y_new) on exit.

    Returns DOP853's error estimate relative to the tolerance (<= 1 accepts the step).
    """
    psi0 = y[1]
    c0, s0 = math.cos(psi0), math.sin(psi0)
    for s in range(1, _STAGES):
        y0, y1, y2, y3, y4 = y[0], y[1], y[2], y[3], y[4]  # _N_STATE components
        for j in range(s):
            a = h * _A[s, j]
            if a != 0.0:
                y0 += a * k[j, 0]
                y1 += a * k[j, 1]
                y2 += a * k[j, 2]
                y3 += a * k[j, 3]
                y4 += a * k[j, 4]
        y_new[0], y_new[1], y_new[2], y_new[3], y_new[4] = y0, y1, y2, y3, y4
        cos_psi, sin_psi = _cos_sin_near(y1, psi0, c0, s0)
        _stance_rhs(y_new, p, k[s], cos_psi, sin_psi)
    err5 = err3 = 0.0
    for i in range(_N_STATE):
        e5 = e3 = 0.0
        for j in range(_STAGES):
            e5 += _E5[j] * k[j, i]
            e3 += _E3[j] * k[j, i]
        tol = scale[i] * rtol + rtol * max(abs(y[i]), abs(y_new[i]))
        err5 += (e5 / tol) ** 2
        err3 += (e3 / tol) ** 2
    if err5 == 0.0:
        return 0.0
    return abs(h) * err5 / math.sqrt((err5 + 0.01 * err3) * _N_STATE)


@njit(**_JIT)
def _event_value(y: npt.NDArray[np.float64], phase: int, r_lo: float) -> float:
    """Bottom: r_dot (crosses - to +); lift-off: r - r_lo (crosses upward)."""
    return float(y[2] if phase == _COMPRESSION else y[0] - r_lo)


@njit(**_JIT)
def _event_rate(dy: npt.NDArray[np.float64], phase: int) -> float:
    return float(dy[2] if phase == _COMPRESSION else dy[0])


@njit(**_JIT)
def _locate_event(y: npt.NDArray[np.float64], h: float, p: npt.NDArray[np.float64],
                  k: npt.NDArray[np.float64], y_new: npt.NDArray[np.float64],
                  scale: npt.NDArray[np.float64], rtol: float, phase: int, r_lo: float,
                  g0: float, g1: float) -> float:
    """Length s in (0, h] of the RK step from y that lands on the event; y_new, k[_LAST] at it.

    Safeguarded Newton on the step length: the event value of an RK step is a smooth function
    of its length whose slope is the event rate at the step's end (k[_LAST]). It starts from
    the root of the cubic Hermite of the event value over the step (values and rates at both
    ends, known from the step), and its last correction, below 1e-7 of the step, is applied to
    the state by a first-order Taylor step (error ~1e-17 of it) instead of another RK step.
    """
    r0, r1 = h * _event_rate(k[0], phase), h * _event_rate(k[_LAST], phase)
    u = g0 / (g0 - g1)
    for _ in range(4):  # Newton on the cubic, from the secant, kept in [0, 1]
        value = (g0 * (1.0 + u * u * (2.0 * u - 3.0)) + r0 * u * (1.0 - u) * (1.0 - u)
                 + g1 * u * u * (3.0 - 2.0 * u) + r1 * u * u * (u - 1.0))
        slope = (6.0 * (g1 - g0) * u * (1.0 - u) + r0 * (1.0 - u) * (1.0 - 3.0 * u)
                 + r1 * u * (3.0 * u - 2.0))
        if slope <= 0.0:
            break
        u = min(1.0, max(0.0, u - value / slope))
    lo, hi = 0.0, h
    s = u * h if u > 0.0 else 0.5 * h
    for _ in range(60):
        _trial_step(y, s, p, k, y_new, scale, rtol)
        g = _event_value(y_new, phase, r_lo)
        if g == 0.0:
            break
        if g < 0.0:
            lo = s
        else:
            hi = s
        rate = _event_rate(k[_LAST], phase)
        if rate != 0.0:
            correction = -g / rate
            if abs(correction) <= 1e-7 * h and lo <= s + correction <= hi:
                for i in range(_N_STATE):
                    y_new[i] += correction * k[_LAST, i]
                cos_psi, sin_psi = math.cos(y_new[1]), math.sin(y_new[1])
                _stance_rhs(y_new, p, k[_LAST], cos_psi, sin_psi)
                return s + correction
        s_next = s - g / rate if rate != 0.0 else 0.5 * (lo + hi)
        if abs(s_next - s) <= 1e-14 * h or hi - lo <= 1e-14 * h:
            break
        s = s_next if lo < s_next < hi else 0.5 * (lo + hi)
    return s


@njit(**_JIT)
def _record(rec: npt.NDArray[np.float64], out: npt.NDArray[np.float64], t: float,
            y: npt.NDArray[np.float64], dy: npt.NDArray[np.float64], phase: int) -> None:
    n = int(out[_RECORDS])
    if n < rec.shape[0]:  # numba does not check bounds
        rec[n, 0] = t
        rec[n, 1:5] = y[0:4]
        rec[n, 5] = dy[2]
        rec[n, 6] = dy[3]
        rec[n, 7] = phase
        out[_RECORDS] = n + 1


@njit(**_JIT)
def _record_substeps(rec: npt.NDArray[np.float64], out: npt.NDArray[np.float64], t: float,
                     y: npt.NDArray[np.float64], h: float, p: npt.NDArray[np.float64],
                     k: npt.NDArray[np.float64], scale: npt.NDArray[np.float64], rtol: float,
                     phase: int) -> None:
    """Record the states inside the step of length h from (t, y) (k[0] = f(y)) at the
    _RECORD_SUBSTEPS - 1 interior points, each by one RK step from y (k is left as it was)."""
    k_sub = np.empty((_STAGES, _N_STATE))
    k_sub[0] = k[0]
    y_sub = np.empty(_N_STATE)
    for j in range(1, _RECORD_SUBSTEPS):
        s = h * j / _RECORD_SUBSTEPS
        _trial_step(y, s, p, k_sub, y_sub, scale, rtol)
        _record(rec, out, t + s, y_sub, k_sub[_LAST], phase)


@njit(**_JIT)
def _stance_phase(y: npt.NDArray[np.float64], k: npt.NDArray[np.float64],
                  p: npt.NDArray[np.float64], state: npt.NDArray[np.float64],
                  scale: npt.NDArray[np.float64], rtol: float, phase: int, r_lo: float,
                  r_min: float, t_limit: float, out: npt.NDArray[np.float64],
                  rec: npt.NDArray[np.float64], record: bool,
                  y_new: npt.NDArray[np.float64]) -> int:
    """Integrate one stance phase (compression or decompression) up to its event.

    On entry y is the state, k[0] = f(y), state = (t, h); on a normal exit y is the event state
    and k[0] its derivative (y_new is work space). Returns a kernel status code.
    """
    t, h = state[0], state[1]
    t_end = t + t_limit
    h_min = 1e-12 * t_limit
    grow = 5.0
    while True:
        if out[_STEPS] >= _MAX_STEPS or h < h_min:
            return _INTEGRATION
        err = _trial_step(y, h, p, k, y_new, scale, rtol)
        if not err <= 1.0:  # also rejects NaN from a wild trial step
            h *= max(0.2, 0.9 * err ** _EXPONENT) if err == err else 0.2
            grow = 1.0
            continue
        out[_STEPS] += 1
        g0 = _event_value(y, phase, r_lo)
        g1 = _event_value(y_new, phase, r_lo)
        hit = g1 >= 0.0
        if hit:
            h_taken = _locate_event(y, h, p, k, y_new, scale, rtol, phase, r_lo, g0, g1)
        else:
            h_taken = h
        if record:
            _record_substeps(rec, out, t, y, h_taken, p, k, scale, rtol, phase)
        t += h_taken
        y[:] = y_new
        k[0, :] = k[_LAST, :]
        if record:
            _record(rec, out, t, y, k[0], phase)
        if y[0] < r_min:
            out[_T_FAIL] = t
            return _LEG_COLLAPSE
        if math.cos(y[1]) < MIN_COS_PSI:
            out[_T_FAIL] = t
            return _GROUND_CONTACT
        if hit:
            state[0], state[1] = t, h
            return _OK
        if phase == _DECOMPRESSION and y[2] <= 0.0:  # stopped extending short of r_lo
            out[_T_FAIL] = t
            return _NO_LIFTOFF
        if t > t_end:
            out[_T_FAIL] = t
            return _NO_BOTTOM if phase == _COMPRESSION else _NO_LIFTOFF
        h *= min(grow, max(0.2, 0.9 * err ** _EXPONENT)) if err > 0.0 else grow
        grow = 5.0


@njit(**_JIT)
def _stride_kernel(z_a: float, yd_a: float, theta: float, r_td: float, r_lo: float,
                   tau: float, proportional: bool, m: float, k_leg: float, b: float, g: float,
                   l0: float, rtol: float, out: npt.NDArray[np.float64],
                   rec: npt.NDArray[np.float64], record: bool) -> int:
    """One stride from an apex (times and y relative to it); fills `out`, returns a status
    (_OK only if every output is finite)."""
    out[:] = 0.0
    z_td = r_td * math.cos(theta)
    if z_a <= z_td:
        return _NO_TOUCHDOWN
    t_td = math.sqrt(2.0 * (z_a - z_td) / g)
    zd_td = -g * t_td
    out[_T_TD] = t_td
    out[_ZD_TD] = zd_td
    out[_Y_TOE] = yd_a * t_td + r_td * math.sin(theta)
    out[_T_FAIL] = t_td
    if r_td < MIN_LEG_FRACTION * l0:
        return _LEG_COLLAPSE
    psi = -theta
    if math.cos(psi) < MIN_COS_PSI:
        return _GROUND_CONTACT
    # One allocation for the state, the parameters, the tolerance scales, (t, h), the trial
    # state and the stages (each of them an allocation was ~5 % of a stride).
    work = np.empty(_N_WORK)
    y = work[_W_Y:_W_Y + _N_STATE]
    y[0] = r_td
    y[1] = psi
    y[2] = yd_a * math.sin(psi) + zd_td * math.cos(psi)
    y[3] = (yd_a * math.cos(psi) - zd_td * math.sin(psi)) / r_td
    y[4] = 0.0
    if y[2] >= 0.0:  # the leg is not being compressed at touchdown
        return _NO_BOTTOM
    p = work[_W_P:_W_P + 7]
    p[_P_KM], p[_P_BM], p[_P_G], p[_P_TM], p[_P_RHO], p[_P_B] = (
        k_leg / m, b / m, g, tau / m, r_td, b)
    p[_P_LAW] = 1.0 if proportional else 0.0
    # Absolute tolerance floors per component, so that the step sequence is scale invariant.
    t_spring = math.sqrt(m / k_leg)
    scale = work[_W_SCALE:_W_SCALE + _N_STATE]
    scale[0] = l0
    scale[1] = 1.0
    scale[2] = l0 / t_spring
    scale[3] = 1.0 / t_spring
    scale[4] = k_leg * l0 * l0
    t_limit = 50.0 * (t_spring + math.sqrt(l0 / g))
    kk = work[_W_K:].reshape((_STAGES, _N_STATE))
    _stance_rhs(y, p, kk[0], math.cos(y[1]), math.sin(y[1]))
    state = work[_W_STATE:_W_STATE + 2]
    y_new = work[_W_Y_NEW:_W_Y_NEW + _N_STATE]
    state[0], state[1] = t_td, 0.05 * t_spring
    if record:
        _record(rec, out, t_td, y, kk[0], _COMPRESSION)
    r_min = MIN_LEG_FRACTION * l0
    status = _stance_phase(y, kk, p, state, scale, rtol, _COMPRESSION, r_lo, r_min, t_limit,
                           out, rec, record, y_new)
    if status != _OK:
        return status
    out[_T_B] = state[0]
    out[_R_B] = y[0]
    out[_PSI_B] = y[1]
    out[_T_FAIL] = state[0]
    if y[0] >= r_lo:  # already at or beyond the lift-off length: it cannot re-extend to it
        return _NO_LIFTOFF
    p[_P_RHO] = r_lo
    _stance_rhs(y, p, kk[0], math.cos(y[1]), math.sin(y[1]))
    if record:
        _record(rec, out, state[0], y, kk[0], _DECOMPRESSION)
    status = _stance_phase(y, kk, p, state, scale, rtol, _DECOMPRESSION, r_lo, r_min, t_limit,
                           out, rec, record, y_new)
    if status != _OK:
        return status
    r, psi, rd, psid = r_lo, y[1], y[2], y[3]
    yd_lo = rd * math.sin(psi) + r * psid * math.cos(psi)
    zd_lo = rd * math.cos(psi) - r * psid * math.sin(psi)
    out[_T_LO] = state[0]
    out[_T_FAIL] = state[0]
    out[_PSI_LO], out[_RD_LO], out[_PSID_LO] = psi, rd, psid
    out[_YD_LO], out[_ZD_LO] = yd_lo, zd_lo
    out[_DISSIPATED] = y[4]
    if zd_lo <= 0.0:
        return _NEGATIVE_LIFTOFF_VELOCITY
    t_rise = zd_lo / g
    out[_T_APEX] = state[0] + t_rise
    out[_Z_APEX] = r * math.cos(psi) + 0.5 * zd_lo * t_rise
    out[_YD_APEX] = yd_lo
    out[_Y_APEX] = out[_Y_TOE] + r * math.sin(psi) + yd_lo * t_rise
    for value in out:
        if not math.isfinite(value):
            return _INTEGRATION
    return _OK


@njit(**_JIT)
def next_apex_kernel(height: float, speed: float, angle: float, r_td: float, r_lo: float,
                     torque: float, model: npt.NDArray[np.float64]) -> tuple[float, float, int]:
    """The stride's next apex (height [m], speed [m/s], status) for compiled callers; ``model``
    is (m, k, b, g, l0, proportional torque law 0/1) (`model_vector`). NaN apex unless the
    status is _OK."""
    out = np.empty(_N_OUT)
    status = _stride_kernel(height, speed, angle, r_td, r_lo, torque, model[5] != 0.0,
                            model[0], model[1], model[2], model[3], model[4], STANCE_RTOL, out,
                            np.empty((0, _N_REC_COLS)), False)
    if status != _OK:
        return math.nan, math.nan, status
    return out[_Z_APEX], out[_YD_APEX], _OK


@njit(**_JIT)
def _stride_outputs(z_a: float, yd_a: float, theta: float, r_td: float, r_lo: float,
                    tau: float, proportional: bool, m: float, k_leg: float, b: float, g: float,
                    l0: float) -> tuple[int, tuple[float, ...]]:
    """`_stride_kernel` at STANCE_RTOL without records: (status, its output vector as a tuple of
    floats), which costs less from Python than passing an output array and listing it."""
    out = np.empty(_N_OUT)
    status = _stride_kernel(z_a, yd_a, theta, r_td, r_lo, tau, proportional, m, k_leg, b, g, l0,
                            STANCE_RTOL, out, np.empty((0, _N_REC_COLS)), False)
    return status, (out[0], out[1], out[2], out[3], out[4], out[5], out[6], out[7], out[8],
                    out[9], out[10], out[11], out[12], out[13], out[14], out[15], out[16],
                    out[17], out[18], out[19])  # _N_OUT values


def model_vector(params: SlipParams,
                 torque_law: TorqueLaw = "constant") -> npt.NDArray[np.float64]:
    """The parameter vector of `next_apex_kernel` for commands of the given torque law."""
    return np.array([params.mass, params.stiffness, params.damping, params.gravity,
                     params.rest_length, 1.0 if torque_law == "proportional" else 0.0])


_NO_RECORDS = np.empty((0, _N_REC_COLS))


class SlipStrideResult(StrideResult):
    """The `StrideResult` of `simulate_stride`: its `events` and `diagnostics` are built from
    the kernel's output vector on first access (most callers read only the next apex), the same
    objects as built eagerly; everything else is a `StrideResult`'s."""

    #: The kernel's output (layout _T_TD ... _RECORDS), status, the stride's apex and inputs.
    _kernel: tuple[Sequence[float], int, Apex, Command, SlipParams]

    @BuiltOnAccess
    def events(self) -> tuple[GaitEvent, ...]:
        out, status, apex, _, _ = self._kernel
        t_td, t_b, t_lo, t_apex, t_fail = out[:5]  # (_T_TD ... _T_FAIL)
        t0 = apex.time
        events = [] if status == _NO_TOUCHDOWN else [_event("touchdown", t0 + t_td)]
        if t_b > 0.0:
            events.append(_event("bottom", t0 + t_b))
        if t_lo > 0.0:
            events.append(_event("liftoff", t0 + t_lo))
        events.append(_event("apex", t0 + t_apex) if status == _OK
                      else _event("fall", t0 + t_fail))
        return tuple(events)

    @BuiltOnAccess
    def diagnostics(self) -> dict[str, float]:
        out, _, apex, command, params = self._kernel
        return _diagnostics(apex, command, params, out)


def simulate_stride(apex: Apex, command: Command, params: SlipParams, *,
                    trajectory: bool = False,
                    sample_period: float = SAMPLE_PERIOD) -> StrideResult:
    """Integrate one apex-to-apex stride of the damped SLIP (SLIP-T with a hip torque).

    Parameters
    ----------
    apex : Apex
        Starting apex: height z [m], forward speed y_dot [m/s], position y [m], time [s];
        the pitch fields are ignored (the template is a point mass).
    command : Command
        Touchdown angle theta_td [rad] (toe ahead positive), leg length at touchdown r_td [m]
        (spring rest length until bottom), at lift-off r_lo [m] (rest length after bottom),
        stance hip torque tau [N m] (tau > 0 raises psi_dot), held constant or, with the
        proportional torque law, scaled by the radial leg force F_r = k (rho - r) - b r_dot
        over m g.
    params : SlipParams
        Mass, stiffness, damping, rest length l0 and gravity of the template (SI).
    trajectory : bool
        Also return dense samples (flight, stance, flight) as a `Trajectory`; off by default,
        and then the kernel records nothing.
    sample_period : float
        Sample spacing of the trajectory [s]; events are always sampled exactly.

    Returns
    -------
    StrideResult
        `next_apex` (height, speed, position and time advanced; pitch zero) or a typed
        `failure` (no touchdown, no bottom, no lift-off, COM near the ground cos(psi) < 0.05,
        leg collapse r < 0.2 l0, z_dot <= 0 at lift-off), never NaN. `events` are the
        touchdown, bottom, lift-off and apex (or "fall") in absolute time. `diagnostics`
        (SI; the keys of the phases reached): touchdown_time, touchdown_z_dot,
        compression_time, bottom_leg_length r_b, bottom_angle psi_b, bottom_compression
        (l0 - r_b)/l0, energy_bottom_jump 1/2 k [(r_lo - r_b)^2 - (r_td - r_b)^2],
        stance_time, liftoff_angle psi_lo, liftoff_r_dot, liftoff_psi_dot, liftoff_y_dot,
        liftoff_z_dot, torque_work (tau (psi_lo - psi_td) for a constant torque, from the energy
        balance for the proportional law), energy_injected (jump plus torque
        work), energy_dissipated (integral of b r_dot^2), flight_time, steps (accepted).

    References
    ----------
    Er & Ankarali, "Adaptive control of underactuated planar pronking hexapod", section
    "Model Dynamics and Control", stance equations; physics.md B.2 (B1)-(B2), B.3, D.1.
    """
    o: Sequence[float]
    if trajectory:
        out = np.empty(_N_OUT)
        rec = np.empty((_RECORD_SUBSTEPS * _MAX_STEPS + 2, _N_REC_COLS))
        status = _stride_kernel(apex.height, apex.speed, command.angle, command.r_td,
                                command.r_lo, command.torque,
                                command.torque_law == "proportional", params.mass,
                                params.stiffness, params.damping, params.gravity,
                                params.rest_length, STANCE_RTOL, out, rec, True)
        o = out.tolist()
    else:
        status, o = _stride_outputs(apex.height, apex.speed, command.angle, command.r_td,
                                    command.r_lo, command.torque,
                                    command.torque_law == "proportional", params.mass,
                                    params.stiffness, params.damping, params.gravity,
                                    params.rest_length)
    # Built here once, without validation: the kernel's outputs are finite floats when it
    # returns _OK (the apex height then positive).
    next_apex = None
    if status == _OK:
        next_apex = _NEW(Apex)
        _SET(next_apex, "__dict__", {"height": o[_Z_APEX], "speed": o[_YD_APEX], "pitch": 0.0,
                                     "pitch_rate": 0.0, "position": apex.position + o[_Y_APEX],
                                     "time": apex.time + o[_T_APEX]})
    traj = None
    if trajectory and status != _NO_TOUCHDOWN:
        traj = _trajectory(apex, command, params, o, rec[: int(o[_RECORDS])], sample_period)
    result = _NEW(SlipStrideResult)
    fields: dict[str, object] = {"next_apex": next_apex, "failure": KERNEL_FAILURES[status],
                                 "_kernel": (o, status, apex, command, params)}
    if traj is not None:  # else the class's default (None), as `contact` (())
        fields["trajectory"] = traj
    _SET(result, "__dict__", fields)
    return result


def _event(kind: str, time: float) -> GaitEvent:
    """A GaitEvent of the virtual leg, built as `states.unchecked` does (without its keyword
    arguments)."""
    event = _NEW(GaitEvent)
    _SET(event, "__dict__", {"kind": kind, "time": time, "leg": None})
    return event


_NEW, _SET = object.__new__, object.__setattr__


def _diagnostics(apex: Apex, command: Command, params: SlipParams,
                 out: Sequence[float]) -> dict[str, float]:
    (t_td, t_b, t_lo, t_apex, _, _, zd_td, r_b, psi_b, psi_lo, rd_lo, psid_lo, yd_lo, zd_lo,
     _, _, _, dissipated, steps, _) = out  # the output layout (_T_TD ... _RECORDS)
    diagnostics = {"touchdown_time": t_td, "touchdown_z_dot": zd_td, "steps": steps}
    if t_b > 0.0:
        l0, r_td, r_lo = params.rest_length, command.r_td, command.r_lo
        jump = 0.5 * params.stiffness * ((r_lo - r_b) ** 2 - (r_td - r_b) ** 2)
        diagnostics["compression_time"] = t_b - t_td
        diagnostics["bottom_leg_length"] = r_b
        diagnostics["bottom_angle"] = psi_b
        diagnostics["bottom_compression"] = (l0 - r_b) / l0
        diagnostics["energy_bottom_jump"] = jump
    if t_lo > 0.0:
        if command.torque_law == "constant":
            torque_work = command.torque * (psi_lo + command.angle)
        else:  # the energy balance from the apex to the lift-off
            m, g, r_lo = params.mass, params.gravity, command.r_lo
            lift = 0.5 * m * (yd_lo ** 2 + zd_lo ** 2) + m * g * r_lo * math.cos(psi_lo)
            start = 0.5 * m * apex.speed**2 + m * g * apex.height
            torque_work = lift - start + dissipated - jump
        diagnostics["stance_time"] = t_lo - t_td
        diagnostics["liftoff_angle"] = psi_lo
        diagnostics["liftoff_r_dot"] = rd_lo
        diagnostics["liftoff_psi_dot"] = psid_lo
        diagnostics["liftoff_y_dot"] = yd_lo
        diagnostics["liftoff_z_dot"] = zd_lo
        diagnostics["torque_work"] = torque_work
        diagnostics["energy_injected"] = jump + torque_work
        diagnostics["energy_dissipated"] = dissipated
    if t_apex > 0.0:
        diagnostics["flight_time"] = t_td + t_apex - t_lo
    return diagnostics


def _trajectory(apex: Apex, command: Command, params: SlipParams,
                out: Sequence[float], rec: npt.NDArray[np.float64], sample_period: float,
                ) -> Trajectory:
    """Samples of the stride: ballistic flight in closed form, stance by cubic Hermite
    interpolation between the integrator's accepted steps (each carries state and derivative).
    A failed stride is sampled up to the failure."""
    g, toe = params.gravity, apex.position + out[_Y_TOE]
    stance = [rec[rec[:, 7] == phase] for phase in (Phase.COMPRESSION, Phase.DECOMPRESSION)]
    stance = [seg for seg in stance if len(seg) > 1]
    landed = out[_T_APEX] > 0.0
    pieces = [_flight_samples(_grid(0.0, out[_T_TD], sample_period, last=not stance), 0.0,
                              apex.position, apex.height, apex.speed, 0.0, g, command.r_td)]
    for i, seg in enumerate(stance):
        last = i == len(stance) - 1 and not landed
        pieces.append(_stance_samples(_grid(seg[0, 0], seg[-1, 0], sample_period, last=last),
                                      seg, toe, command, params))
    if landed:
        psi = out[_PSI_LO]
        pieces.append(_flight_samples(_grid(out[_T_LO], out[_T_APEX], sample_period, last=True),
                                      out[_T_LO], toe + command.r_lo * math.sin(psi),
                                      command.r_lo * math.cos(psi), out[_YD_LO], out[_ZD_LO],
                                      g, command.r_lo))
    columns = (np.concatenate(col) for col in zip(*pieces, strict=True))
    t, y, z, y_dot, z_dot, leg, torque, phase = columns
    return Trajectory(time=apex.time + t, y=y, z=z, pitch=np.zeros_like(t), y_dot=y_dot,
                      z_dot=z_dot, pitch_rate=np.zeros_like(t), phase=phase.astype(np.int8),
                      leg_length=leg[:, None], hip_torque=torque[:, None])


def _grid(start: float, stop: float, period: float, *, last: bool,
          ) -> npt.NDArray[np.float64]:
    """Uniform samples of [start, stop) (of [start, stop] when last), at most `period` apart."""
    n = max(1, math.ceil((stop - start) / period))
    return np.linspace(start, stop, n + 1)[: None if last else -1]


def _flight_samples(t: npt.NDArray[np.float64], t0: float, y0: float, z0: float,
                    y_dot: float, z_dot0: float, g: float, leg: float,
                    ) -> list[npt.NDArray[np.float64]]:
    """Ballistic flight from (y0, z0) with velocity (y_dot, z_dot0) at time t0 [s]."""
    dt, ones = t - t0, np.ones_like(t)
    return [t, y0 + y_dot * dt, z0 + z_dot0 * dt - 0.5 * g * dt * dt, y_dot * ones,
            z_dot0 - g * dt, leg * ones, 0.0 * ones, Phase.FLIGHT * ones]


def _stance_samples(t: npt.NDArray[np.float64], seg: npt.NDArray[np.float64], toe: float,
                    command: Command, params: SlipParams) -> list[npt.NDArray[np.float64]]:
    """Cartesian stance samples from the records `seg` of one phase (columns as _record)."""
    i = np.clip(np.searchsorted(seg[:, 0], t, side="right") - 1, 0, len(seg) - 2)
    h = seg[i + 1, 0] - seg[i, 0]
    s = (t - seg[i, 0]) / h
    h00, h10 = (1.0 + 2.0 * s) * (1.0 - s) ** 2, s * (1.0 - s) ** 2
    h01, h11 = s * s * (3.0 - 2.0 * s), s * s * (s - 1.0)

    def hermite(value: int, rate: int) -> npt.NDArray[np.float64]:
        values: npt.NDArray[np.float64] = (h00 * seg[i, value] + h10 * h * seg[i, rate]
                                           + h01 * seg[i + 1, value] + h11 * h * seg[i + 1, rate])
        return values

    r, psi, r_dot, psi_dot = hermite(1, 3), hermite(2, 4), hermite(3, 5), hermite(4, 6)
    sin, cos = np.sin(psi), np.cos(psi)
    ones = np.ones_like(t)
    torque = command.torque * ones
    if command.torque_law == "proportional":
        rho = command.r_td if seg[0, 7] == Phase.COMPRESSION else command.r_lo
        radial = params.stiffness * (rho - r) - params.damping * r_dot
        torque = torque * radial / (params.mass * params.gravity)
    return [t, toe + r * sin, r * cos, r_dot * sin + r * psi_dot * cos,
            r_dot * cos - r * psi_dot * sin, r, torque, seg[0, 7] * ones]
