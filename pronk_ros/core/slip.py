"""The damped SLIP / SLIP-T template plant: one apex-to-apex stride (physics.md B, D.1).

Flight is ballistic and solved in closed form. Stance integrates (B1)-(B2) in polar coordinates
about the fixed toe with an adaptive Dormand-Prince 5(4) integrator compiled by numba; the
bottom (r_dot = 0, - to +) and lift-off (r = r_lo, upward) events are located by Newton
iteration on the length of the last Runge-Kutta step, so each event is as accurate as the
integration itself (~1e-11 relative), without a separate interpolant.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from numba import njit

from pronk_ros.core.jit import JIT as _JIT
from pronk_ros.core.parameters import SlipParams
from pronk_ros.core.states import (
    Apex,
    Command,
    FailureKind,
    GaitEvent,
    Phase,
    StrideResult,
    TorqueLaw,
    Trajectory,
    unchecked,
)

#: Failure guards of physics.md B.3, as fractions of l0 and as cos(psi).
MIN_LEG_FRACTION = 0.2
MIN_COS_PSI = 0.05
#: Relative local error tolerance of the stance integrator (apex accurate to ~1e-10).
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
# Columns of a trajectory record: t, r, psi, r_dot, psi_dot, r_ddot, psi_ddot, phase.
_N_REC_COLS = 8
_MAX_STEPS = 20000

# Dormand-Prince 5(4): stages, 5th-order weights (the last row of A, FSAL) and error weights.
_A = np.array([
    [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [1 / 5, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3 / 40, 9 / 40, 0.0, 0.0, 0.0, 0.0],
    [44 / 45, -56 / 15, 32 / 9, 0.0, 0.0, 0.0],
    [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0.0, 0.0],
    [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656, 0.0],
    [35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84],
])
_E = np.array([35 / 384 - 5179 / 57600, 0.0, 500 / 1113 - 7571 / 16695, 125 / 192 - 393 / 640,
               -2187 / 6784 + 92097 / 339200, 11 / 84 - 187 / 2100, -1 / 40])



@njit(**_JIT)
def _stance_rhs(y: npt.NDArray[np.float64], p: npt.NDArray[np.float64],
                dy: npt.NDArray[np.float64]) -> None:
    """(B1)-(B2) per unit mass, plus the damper power b r_dot^2."""
    r, psi, rd, psid = y[0], y[1], y[2], y[3]
    tm = p[_P_TM]
    if p[_P_LAW] != 0.0:  # tau = torque F_r / (m g), F_r / m = k/m (rho - r) - b/m r_dot
        tm *= (p[_P_KM] * (p[_P_RHO] - r) - p[_P_BM] * rd) / p[_P_G]
    dy[0] = rd
    dy[1] = psid
    dy[2] = r * psid * psid - p[_P_KM] * (r - p[_P_RHO]) - p[_P_BM] * rd - p[_P_G] * math.cos(psi)
    dy[3] = (p[_P_G] * math.sin(psi) - 2.0 * rd * psid + tm / r) / r
    dy[4] = p[_P_B] * rd * rd


@njit(**_JIT)
def _trial_step(y: npt.NDArray[np.float64], h: float, p: npt.NDArray[np.float64],
                k: npt.NDArray[np.float64], y_new: npt.NDArray[np.float64],
                scale: npt.NDArray[np.float64], rtol: float) -> float:
    """One DP5 step of length h from y (k[0] = f(y) on entry); k[6] = f(y_new) on exit.

    Returns the RMS error estimate relative to the tolerance (<= 1 accepts the step).
    """
    for s in range(1, 7):
        for i in range(_N_STATE):
            acc = 0.0
            for j in range(s):
                acc += _A[s, j] * k[j, i]
            y_new[i] = y[i] + h * acc
        _stance_rhs(y_new, p, k[s])
    err = 0.0
    for i in range(_N_STATE):
        e = 0.0
        for j in range(7):
            e += _E[j] * k[j, i]
        tol = scale[i] * rtol + rtol * max(abs(y[i]), abs(y_new[i]))
        err += (h * e / tol) ** 2
    return math.sqrt(err / _N_STATE)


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
    """Length s in (0, h] of the RK step from y that lands on the event; y_new, k[6] at it.

    Safeguarded Newton on the step length: the event value of a DP5 step is a smooth function
    of its length whose slope is the event rate at the step's end (k[6]).
    """
    lo, hi = 0.0, h
    s = h * g0 / (g0 - g1)
    for _ in range(60):
        _trial_step(y, s, p, k, y_new, scale, rtol)
        g = _event_value(y_new, phase, r_lo)
        if g == 0.0:
            break
        if g < 0.0:
            lo = s
        else:
            hi = s
        rate = _event_rate(k[6], phase)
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
def _stance_phase(y: npt.NDArray[np.float64], k: npt.NDArray[np.float64],
                  p: npt.NDArray[np.float64], state: npt.NDArray[np.float64],
                  scale: npt.NDArray[np.float64], rtol: float, phase: int, r_lo: float,
                  r_min: float, t_limit: float, out: npt.NDArray[np.float64],
                  rec: npt.NDArray[np.float64], record: bool) -> int:
    """Integrate one stance phase (compression or decompression) up to its event.

    On entry y is the state, k[0] = f(y), state = (t, h); on a normal exit y is the event state
    and k[0] its derivative. Returns a kernel status code.
    """
    y_new = np.empty(_N_STATE)
    t, h = state[0], state[1]
    t_end = t + t_limit
    h_min = 1e-12 * t_limit
    grow = 5.0
    while True:
        if out[_STEPS] >= _MAX_STEPS or h < h_min:
            return _INTEGRATION
        err = _trial_step(y, h, p, k, y_new, scale, rtol)
        if not err <= 1.0:  # also rejects NaN from a wild trial step
            h *= max(0.2, 0.9 * err ** -0.2) if err == err else 0.2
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
        t += h_taken
        y[:] = y_new
        k[0, :] = k[6, :]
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
        h *= min(grow, max(0.2, 0.9 * err ** -0.2)) if err > 0.0 else grow
        grow = 5.0


@njit(**_JIT)
def _stride_kernel(z_a: float, yd_a: float, theta: float, r_td: float, r_lo: float,
                   tau: float, proportional: bool, m: float, k_leg: float, b: float, g: float,
                   l0: float, rtol: float, out: npt.NDArray[np.float64],
                   rec: npt.NDArray[np.float64], record: bool) -> int:
    """One stride from an apex (times and y relative to it); fills `out`, returns a status."""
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
    y = np.empty(_N_STATE)
    y[0] = r_td
    y[1] = psi
    y[2] = yd_a * math.sin(psi) + zd_td * math.cos(psi)
    y[3] = (yd_a * math.cos(psi) - zd_td * math.sin(psi)) / r_td
    y[4] = 0.0
    if y[2] >= 0.0:  # the leg is not being compressed at touchdown
        return _NO_BOTTOM
    p = np.empty(7)
    p[_P_KM], p[_P_BM], p[_P_G], p[_P_TM], p[_P_RHO], p[_P_B] = (
        k_leg / m, b / m, g, tau / m, r_td, b)
    p[_P_LAW] = 1.0 if proportional else 0.0
    # Absolute tolerance floors per component, so that the step sequence is scale invariant.
    t_spring = math.sqrt(m / k_leg)
    scale = np.empty(_N_STATE)
    scale[0] = l0
    scale[1] = 1.0
    scale[2] = l0 / t_spring
    scale[3] = 1.0 / t_spring
    scale[4] = k_leg * l0 * l0
    t_limit = 50.0 * (t_spring + math.sqrt(l0 / g))
    kk = np.empty((7, _N_STATE))
    _stance_rhs(y, p, kk[0])
    state = np.empty(2)
    state[0], state[1] = t_td, 0.01 * t_spring
    if record:
        _record(rec, out, t_td, y, kk[0], _COMPRESSION)
    r_min = MIN_LEG_FRACTION * l0
    status = _stance_phase(y, kk, p, state, scale, rtol, _COMPRESSION, r_lo, r_min, t_limit,
                           out, rec, record)
    if status != _OK:
        return status
    out[_T_B] = state[0]
    out[_R_B] = y[0]
    out[_PSI_B] = y[1]
    out[_T_FAIL] = state[0]
    if y[0] >= r_lo:  # already at or beyond the lift-off length: it cannot re-extend to it
        return _NO_LIFTOFF
    p[_P_RHO] = r_lo
    _stance_rhs(y, p, kk[0])
    if record:
        _record(rec, out, state[0], y, kk[0], _DECOMPRESSION)
    status = _stance_phase(y, kk, p, state, scale, rtol, _DECOMPRESSION, r_lo, r_min, t_limit,
                           out, rec, record)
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
    if status == _OK:
        for value in out:
            if not math.isfinite(value):
                status = _INTEGRATION
    if status != _OK:
        return math.nan, math.nan, status
    return out[_Z_APEX], out[_YD_APEX], _OK


def model_vector(params: SlipParams,
                 torque_law: TorqueLaw = "constant") -> npt.NDArray[np.float64]:
    """The parameter vector of `next_apex_kernel` for commands of the given torque law."""
    return np.array([params.mass, params.stiffness, params.damping, params.gravity,
                     params.rest_length, 1.0 if torque_law == "proportional" else 0.0])


_NO_RECORDS = np.empty((0, _N_REC_COLS))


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
    out = np.empty(_N_OUT)
    rec = np.empty((_MAX_STEPS + 2, _N_REC_COLS)) if trajectory else _NO_RECORDS
    status = _stride_kernel(apex.height, apex.speed, command.angle, command.r_td,
                            command.r_lo, command.torque, command.torque_law == "proportional",
                            params.mass, params.stiffness,
                            params.damping, params.gravity, params.rest_length, STANCE_RTOL,
                            out, rec, trajectory)
    o = out.tolist()
    total = sum(o)  # finite when every entry is (the common case, checked first)
    if status == _OK and total - total != 0.0 and not all(map(math.isfinite, o)):
        status = _INTEGRATION
    failure = KERNEL_FAILURES[status]
    t0 = apex.time
    events = [] if status == _NO_TOUCHDOWN else [
        unchecked(GaitEvent, kind="touchdown", time=t0 + o[_T_TD], leg=None)]
    if o[_T_B] > 0.0:
        events.append(unchecked(GaitEvent, kind="bottom", time=t0 + o[_T_B], leg=None))
    if o[_T_LO] > 0.0:
        events.append(unchecked(GaitEvent, kind="liftoff", time=t0 + o[_T_LO], leg=None))
    next_apex = None
    if failure is None:
        events.append(unchecked(GaitEvent, kind="apex", time=t0 + o[_T_APEX], leg=None))
        next_apex = Apex.from_kernel(o[_Z_APEX], o[_YD_APEX], position=apex.position + o[_Y_APEX],
                                     time=t0 + o[_T_APEX])
    else:
        events.append(unchecked(GaitEvent, kind="fall", time=t0 + o[_T_FAIL], leg=None))
    traj = None
    if trajectory and status != _NO_TOUCHDOWN:
        traj = _trajectory(apex, command, params, o, rec[: int(o[_RECORDS])], sample_period)
    return unchecked(StrideResult, next_apex=next_apex, failure=failure, events=tuple(events),
                     trajectory=traj, diagnostics=_diagnostics(apex, command, params, o),
                     contact=())


def _diagnostics(apex: Apex, command: Command, params: SlipParams,
                 out: list[float]) -> dict[str, float]:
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
                out: list[float], rec: npt.NDArray[np.float64], sample_period: float,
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
