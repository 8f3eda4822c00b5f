"""The approximate analytic stance map f_hat: apex -> next apex in closed form (physics.md C).

The stance dynamics of the damped SLIP are made linear by dropping gravity from the angular
equation, taking cos(psi) ~ c_g in the radial equation and expanding the centrifugal term and
1/r^2 to first order about a centre radius r_c. Each stance phase (compression, decompression)
is then a damped linear oscillator with a closed-form solution; only the lift-off time needs a
1-D root. A gravity correction re-runs the stance with the angular momentum changed by the
gravity torque estimated from the previous pass.

A constant SLIP-T hip torque tau (``Command.torque``, forward positive) enters the same way.
The angular equation (physics.md B2) with the torque reads, per unit mass,

    d(pi)/dt = g r sin(psi) + tau/m ,    pi = p/m = r^2 psi_dot ,

so over a stance of duration t_s the momentum changes by

    Delta pi = g r_bar t_s <sin psi> + (tau/m) t_s ,

the first term being the gravity estimate of step 4 (linear-in-time psi, mean radius r_bar)
and the second exact for a constant torque. As for gravity, Delta pi is split between
compression and decompression in proportion to their durations (for the torque part this is
exact: (tau/m) t_b in compression), and each phase of the next pass holds its mean momentum,
pi_c = pi_td + Delta pi_c/2 and pi_d = pi_td + Delta pi_c + Delta pi_d/2; within a phase the
equations are the constant-momentum ones of step 1, unchanged. At lift-off the torque impulse
is taken over the stance of the pass being evaluated, pi_lo = pi_td + Delta pi_gravity +
(tau/m) (t_b + t_l), with gravity's share from the previous pass (zero in the first); against
the SLIP-T plant this is slightly better for V3 than the previous pass's stance time. So every
variant feels the torque: V0, which has no correction pass, only through its lift-off
momentum; V1 and V3 also through the phases' mean momenta. With tau = 0 the map is unchanged
bit for bit.

With the proportional torque law (``torque_law="proportional"``: tau(t) = tau_cmd F_r(t)/(m g),
F_r = k (rho - r) - b r_dot the radial leg force) the torque impulse of a phase is
(tau_cmd/(m g)) times the radial impulse per unit mass, which the linear oscillator gives in
closed form: integral of F_r/m dt = (k/m) [(rho - r_eq) t - I(t)] - (b/m) (r(t) - r_s), with
I(t) the swept integral the angle already uses. The split between compression and
decompression is then each phase's own radial impulse instead of its duration.

Variants (physics.md C, "Variants"):

* ``"v0"``: one pass, no gravity correction.
* ``"v1"``: source-faithful, one gravity-corrected pass, r_c = rest length, c_g = 1.
* ``"v3"``: improved (default), two corrected passes, r_c = each phase's mean radius and c_g =
  its mean cos(psi), both from the previous pass.

The map has its own (possibly miscalibrated) parameters: a `SlipParams` holding k_hat, b_hat,
m_hat, and an output bias added to the predicted apex (the seed's +-5 % experiments). It depends
on (k, b, m, tau) only through k/m, b/m and tau/m. Everything is SI.

The closed form is compiled with numba (`map_kernel`, cached next to the source like the
plants' kernels; `stiffness_kernel` for d f_hat / d k_hat), and the dead-beat solver calls the
kernel from its own compiled iteration. `ApproximateMap.next_apex` is the scalar hot path from
Python (floats in, a 3-tuple out); `predict_apex` and `ApproximateMap.predict` are the object
API, the latter reading the stance passes from the kernel's trace.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal, Protocol

import numpy as np
import numpy.typing as npt
from numba import njit

from pronk_ros.core.errors import InvalidParameterError, InvalidStateError, require_finite
from pronk_ros.core.jit import JIT as _JIT
from pronk_ros.core.parameters import SlipParams
from pronk_ros.core.states import TORQUE_LAWS, Apex, Command, FailureKind, TorqueLaw

Variant = Literal["v0", "v1", "v3"]

#: Variant -> (gravity-correction passes, centre and gravity factor from the previous pass).
VARIANTS: dict[str, tuple[int, bool]] = {"v0": (0, False), "v1": (1, False), "v3": (2, True)}

#: Output of a return map's scalar entry point: next apex height [m], speed [m/s], and the
#: failure (None for a completed stride; height and speed are NaN when it failed).
MapOutput = tuple[float, float, FailureKind | None]

#: Same failure guards as the plant (physics.md B.3).
MIN_LEG_FRACTION = 0.2  # leg collapse below 0.2 l0
MIN_COS_ANGLE = 0.05  # COM too close to the ground

_HALF_PI = 0.5 * math.pi
_NAN = math.nan


class ReturnMap(Protocol):
    """Any apex-to-apex predictor (analytic map or plant); the dead-beat solver inverts the two
    it has compiled, `ApproximateMap` and `deadbeat.plant_return_map`.

    Arguments are SI: apex height and speed, then the command (angle, r_td, r_lo, torque).
    Callers pass ``torque`` only for commands that have one (the SLIP-T input set), so a
    predictor of the passive SLIP may omit the argument.
    """

    def __call__(self, height: float, speed: float, angle: float, r_td: float, r_lo: float,
                 torque: float = 0.0) -> MapOutput: ...


@dataclass(frozen=True)
class StancePhase:
    """One closed-form stance phase of a pass, enough to re-evaluate it at any time.

    Lengths [m], rates [m/s], angles [rad], time [s]; ``momentum`` is the specific angular
    momentum p/m [m^2/s] the phase holds constant.
    """

    rest_length: float
    momentum: float
    centre: float
    gravity_factor: float
    start_radius: float
    start_rate: float
    start_angle: float
    duration: float
    end_radius: float
    end_rate: float
    end_angle: float
    mean_radius: float


@dataclass(frozen=True)
class StancePass:
    """Compression and decompression of one pass and the lift-off momentum p/m [m^2/s]."""

    compression: StancePhase
    decompression: StancePhase
    liftoff_momentum: float


@dataclass(frozen=True)
class MapPrediction:
    """The map's predicted next apex (bias included), or why the stride is predicted to fail.

    ``passes`` holds every stance pass, the last one being the prediction.
    """

    next_apex: Apex | None
    failure: FailureKind | None
    passes: tuple[StancePass, ...] = ()

    @property
    def ok(self) -> bool:
        return self.failure is None


@dataclass(frozen=True)
class StiffnessSensitivity:
    """d f_hat / d k_hat: height [m per N/m] and speed [(m/s) per N/m]."""

    height: float
    speed: float


@dataclass(frozen=True)
class CommandSensitivity:
    """d f_hat / d u, rows (height [m], speed [m/s]), columns (angle [1/rad], r_td, r_lo [1/m])."""

    matrix: npt.NDArray[np.float64]


# Failure codes of the compiled map; index into KERNEL_FAILURES.
_OK = 0
_NO_TOUCHDOWN = 1
_GROUND_CONTACT = 2
_NO_BOTTOM = 3
_OVERDAMPED = 4
_LEG_COLLAPSE = 5
_NO_LIFTOFF = 6
_NEGATIVE_LIFTOFF_VELOCITY = 7
KERNEL_FAILURES: tuple[FailureKind | None, ...] = (
    None, FailureKind.NO_TOUCHDOWN, FailureKind.GROUND_CONTACT, FailureKind.NO_BOTTOM,
    FailureKind.OVERDAMPED, FailureKind.LEG_COLLAPSE, FailureKind.NO_LIFTOFF,
    FailureKind.NEGATIVE_LIFTOFF_VELOCITY)

# The model vector of a map (`ApproximateMap.model`): k/m, b/(2m), g, l0, correction passes,
# adaptive centre (0/1), output bias (height, speed), mass, stiffness and the torque law
# (1: proportional).
_M_KM, _M_SIGMA, _M_G, _M_L0, _M_PASSES, _M_ADAPTIVE = 0, 1, 2, 3, 4, 5
_M_BIAS_Z, _M_BIAS_YD, _M_MASS, _M_K, _M_LAW = 6, 7, 8, 9, 10
MODEL_SIZE = 11
# A trace row per stance pass: the compression's and the decompression's StancePhase fields,
# then the lift-off momentum.
_PHASE_FIELDS = 12
_TRACE_WIDTH = 2 * _PHASE_FIELDS + 1
_MAX_PASSES = 1 + max(passes for passes, _ in VARIANTS.values())
_NO_TRACE = np.empty((0, _TRACE_WIDTH))



@njit(**_JIT)
def _sinc(h: float) -> float:
    return math.sin(h) / h if abs(h) > 1e-8 else 1.0 - h * h / 6.0


@njit(**_JIT)
def _phase(r_s: float, rd_s: float, rho: float, pi_: float, r_c: float, c_g: float,
           k_m: float, sigma: float, g: float) -> tuple[float, float, float, float, float]:
    """(r_eq, omega0^2, omega_d, A, B) of r'' + 2 sigma r' + omega0^2 r = C; omega_d = -1
    when the phase is overdamped."""
    pi_rc2 = pi_ * pi_ / (r_c * r_c * r_c)
    w0sq = k_m + 3.0 * pi_rc2 / r_c
    r_eq = (k_m * rho + 4.0 * pi_rc2 - g * c_g) / w0sq
    wd2 = w0sq - sigma * sigma
    if wd2 <= 0.0:
        return r_eq, w0sq, -1.0, _NAN, _NAN
    wd = math.sqrt(wd2)
    a = r_s - r_eq
    return r_eq, w0sq, wd, a, (rd_s + sigma * a) / wd


@njit(**_JIT)
def _evaluate(t: float, r_eq: float, w0sq: float, wd: float, sigma: float, a: float, b: float,
              rd_s: float) -> tuple[float, float, float]:
    """r(t), r_dot(t) and I(t) = integral of r - r_eq over [0, t], for one phase."""
    e = math.exp(-sigma * t)
    c = math.cos(wd * t)
    s = math.sin(wd * t)
    return (r_eq + e * (a * c + b * s),
            e * (rd_s * c - (w0sq * a + sigma * rd_s) / wd * s),
            (a * (e * (wd * s - sigma * c) + sigma) + b * (wd - e * (sigma * s + wd * c))) / w0sq)


@njit(**_JIT)
def _angle(t: float, psi_s: float, pi_: float, r_c: float, r_eq: float, swept: float) -> float:
    """psi(t) from psi_dot = pi (3 r_c - 2 r)/r_c^3 integrated in closed form."""
    return psi_s + pi_ / (r_c * r_c) * ((3.0 - 2.0 * r_eq / r_c) * t - 2.0 / r_c * swept)


@njit(**_JIT)
def _liftoff(r_lo: float, period: float, r_eq: float, w0sq: float, wd: float, sigma: float,
             a: float, b: float) -> tuple[float, float, float]:
    """(t_l, r_dot, I) at the root of r(t) = r_lo in (0, pi/omega_d].

    The phase starts at rest below r_eq, so r(t) rises monotonically to its first maximum at
    pi/omega_d and the root is unique. The first guess solves the damped cosine with its decay
    frozen; Halley's method (r_ddot comes free from the ODE), safeguarded by bisection,
    converges from it in about two evaluations, fewer than Brent's method on the bracket.
    The last step, below 1e-6 of the bracket, is applied to r_dot and I by Taylor expansion,
    so the result is accurate and smooth in the inputs to rounding.
    """
    # r - r_eq = -R exp(-sigma t) cos(omega_d t - beta), R > 0; two passes on the decay.
    q = sigma / wd
    beta = math.atan(q)
    y = (r_lo - r_eq) / (-a * math.sqrt(1.0 + q * q))
    t = (beta + math.pi - math.acos(max(-1.0, min(1.0, y)))) / wd
    t = (beta + math.pi - math.acos(max(-1.0, min(1.0, y * math.exp(sigma * t))))) / wd
    lo, hi = 0.0, period
    small = 1e-6 * period
    t_eval, rd, swept = t, 0.0, 0.0
    for _ in range(200):
        r, rd, swept = _evaluate(t, r_eq, w0sq, wd, sigma, a, b, 0.0)
        t_eval = t
        f = r - r_lo
        if f < 0.0:
            lo = t
        else:
            hi = t
        if hi - lo <= 1e-15 * period:
            return t, rd, swept
        dev = r - r_eq
        rdd = -2.0 * sigma * rd - w0sq * dev
        if rd > 0.0:
            step = -f / rd
            step /= 1.0 + 0.5 * step * rdd / rd
            if abs(step) <= small and lo <= t + step <= hi:
                jerk = -2.0 * sigma * rdd - w0sq * rd
                return (t + step, rd + (rdd + 0.5 * jerk * step) * step,
                        swept + (dev + (0.5 * rd + rdd * step / 6.0) * step) * step)
            t = t + step if lo < t + step < hi else 0.5 * (lo + hi)
        else:
            t = 0.5 * (lo + hi)
    return t_eval, rd, swept


@njit(**_JIT)
def _trace_phase(row: npt.NDArray[np.float64], at: int, rest_length: float, momentum: float,
                 centre: float, gravity_factor: float, start_radius: float, start_rate: float,
                 start_angle: float, duration: float, end_radius: float, end_rate: float,
                 end_angle: float, mean_radius: float) -> None:
    """Write one StancePhase's fields (in their order) into row[at:at + 12]."""
    row[at], row[at + 1], row[at + 2], row[at + 3] = rest_length, momentum, centre, gravity_factor
    row[at + 4], row[at + 5], row[at + 6] = start_radius, start_rate, start_angle
    row[at + 7], row[at + 8], row[at + 9] = duration, end_radius, end_rate
    row[at + 10], row[at + 11] = end_angle, mean_radius


@njit(**_JIT)
def _stride(z_a: float, yd_a: float, theta: float, r_td: float, r_lo: float, tau_m: float,
            proportional: bool, k_m: float, sigma: float, g: float, l0: float,
            corrections: int, adaptive: bool,
            trace: npt.NDArray[np.float64]) -> tuple[float, float, int, int]:
    """The closed-form stride of physics.md C, steps 0-5 (no bias), with hip torque tau_m
    (tau/m, constant or, ``proportional``, at a radial force of m g).

    Returns (height, speed, failure code, passes); the passes are written to the rows of
    ``trace`` it has (none for a (0, _TRACE_WIDTH) array).
    """
    z_td = r_td * math.cos(theta)
    if z_a <= z_td:
        return _NAN, _NAN, _NO_TOUCHDOWN, 0
    if math.cos(theta) < MIN_COS_ANGLE:
        return _NAN, _NAN, _GROUND_CONTACT, 0
    # Step 0: touchdown.
    zd0 = -math.sqrt(2.0 * g * (z_a - z_td))
    psi0 = -theta
    sin0 = math.sin(psi0)
    cos0 = math.cos(psi0)
    rd0 = yd_a * sin0 + zd0 * cos0
    if rd0 >= 0.0:
        return _NAN, _NAN, _NO_BOTTOM, 0
    pi_td = r_td * (yd_a * cos0 - zd0 * sin0)
    pi_c = pi_d = pi_td
    pi_gravity = 0.0  # gravity's momentum change estimated from the previous pass
    rc_c, rc_d, cg_c, cg_d = r_td, r_lo, 1.0, 1.0
    r_min = MIN_LEG_FRACTION * l0
    psi_lo = rd_lo = pi_lo = 0.0
    for n in range(corrections + 1):
        # Step 2: compression, touchdown -> bottom (first zero of r_dot).
        r_eq, w0sq, wd, a, b = _phase(r_td, rd0, r_td, pi_c, rc_c, cg_c, k_m, sigma, g)
        if wd < 0.0:
            return _NAN, _NAN, _OVERDAMPED, n
        phi = math.atan2((w0sq * a + sigma * rd0) / wd, rd0)
        t_b = ((_HALF_PI - phi) % math.pi) / wd
        r_b, _, swept = _evaluate(t_b, r_eq, w0sq, wd, sigma, a, b, rd0)
        psi_b = _angle(t_b, psi0, pi_c, rc_c, r_eq, swept)
        mean_c = r_eq + swept / t_b
        if r_b < r_min:
            return _NAN, _NAN, _LEG_COLLAPSE, n
        if r_b >= r_lo:
            return _NAN, _NAN, _NO_LIFTOFF, n
        if math.cos(psi_b) < MIN_COS_ANGLE:
            return _NAN, _NAN, _GROUND_CONTACT, n
        # Step 3: decompression, bottom -> lift-off (r = r_lo).
        r_eq_d, w0sq_d, wd_d, a_d, b_d = _phase(r_b, 0.0, r_lo, pi_d, rc_d, cg_d, k_m, sigma, g)
        if wd_d < 0.0:
            return _NAN, _NAN, _OVERDAMPED, n
        period = math.pi / wd_d
        if r_eq_d - math.exp(-sigma * period) * a_d < r_lo:
            return _NAN, _NAN, _NO_LIFTOFF, n
        t_l, rd_lo, swept_d = _liftoff(r_lo, period, r_eq_d, w0sq_d, wd_d, sigma, a_d, b_d)
        psi_lo = _angle(t_l, psi_b, pi_d, rc_d, r_eq_d, swept_d)
        mean_d = r_eq_d + swept_d / t_l
        t_s = t_b + t_l
        # The torque's time base per phase: its duration, or its radial impulse over m g.
        if proportional:
            j_c = (k_m * ((r_td - r_eq) * t_b - swept) - 2.0 * sigma * (r_b - r_td)) / g
            j_d = (k_m * ((r_lo - r_eq_d) * t_l - swept_d) - 2.0 * sigma * (r_lo - r_b)) / g
        else:
            j_c, j_d = t_b, t_l
        # The torque impulse is exact over this pass's stance; gravity's needs a psi(t) model.
        pi_lo = pi_td + pi_gravity + tau_m * (j_c + j_d)
        if n < trace.shape[0]:
            row = trace[n]
            _trace_phase(row, 0, r_td, pi_c, rc_c, cg_c, r_td, rd0, psi0, t_b, r_b, 0.0, psi_b,
                         mean_c)
            _trace_phase(row, _PHASE_FIELDS, r_lo, pi_d, rc_d, cg_d, r_b, 0.0, psi_b, t_l,
                         r_lo, rd_lo, psi_lo, mean_d)
            row[2 * _PHASE_FIELDS] = pi_lo
        if n == corrections:
            break
        # Step 4: gravity correction from this pass, the integral of g r sin(psi) over a
        # linear-in-time psi, plus the torque impulse; the momentum change is split between
        # the phases by duration and each phase holds its mean.
        mean_r = (t_b * mean_c + t_l * mean_d) / t_s
        half = 0.5 * (psi_lo - psi0)
        pi_gravity = g * mean_r * t_s * math.sin(psi0 + half) * _sinc(half)
        dpi = pi_gravity + tau_m * (j_c + j_d)
        if proportional:
            dpi_c = t_b / t_s * pi_gravity + tau_m * j_c
        else:
            dpi_c = t_b / t_s * dpi
        pi_c = pi_td + 0.5 * dpi_c
        pi_d = pi_td + dpi_c + 0.5 * (dpi - dpi_c)
        if adaptive:
            rc_c, rc_d = mean_c, mean_d
            half = 0.5 * (psi_b - psi0)
            cg_c = math.cos(psi0 + half) * _sinc(half)
            half = 0.5 * (psi_lo - psi_b)
            cg_d = math.cos(psi_b + half) * _sinc(half)
    passes = corrections + 1
    # Step 5: lift-off -> apex.
    if math.cos(psi_lo) < MIN_COS_ANGLE:
        return _NAN, _NAN, _GROUND_CONTACT, passes
    r_psid = pi_lo / r_lo
    s = math.sin(psi_lo)
    c = math.cos(psi_lo)
    zd_lo = rd_lo * c - r_psid * s
    if zd_lo <= 0.0:
        return _NAN, _NAN, _NEGATIVE_LIFTOFF_VELOCITY, passes
    return r_lo * c + zd_lo * zd_lo / (2.0 * g), rd_lo * s + r_psid * c, _OK, passes


@njit(inline="always", **_JIT)
def map_kernel(height: float, speed: float, angle: float, r_td: float, r_lo: float,
               torque: float, model: npt.NDArray[np.float64],
               trace: npt.NDArray[np.float64]) -> tuple[float, float, int, int]:
    """The compiled map: (height [m], speed [m/s], failure code, passes) with the bias of
    ``model`` (an `ApproximateMap.model`); passes are written to ``trace`` (see `_stride`)."""
    z, yd, code, passes = _stride(height, speed, angle, r_td, r_lo, torque / model[_M_MASS],
                                  model[_M_LAW] != 0.0, model[_M_KM], model[_M_SIGMA],
                                  model[_M_G], model[_M_L0], int(model[_M_PASSES]),
                                  model[_M_ADAPTIVE] != 0.0, trace)
    return z + model[_M_BIAS_Z], yd + model[_M_BIAS_YD], code, passes


@njit(inline="always", **_JIT)
def next_apex_kernel(height: float, speed: float, angle: float, r_td: float, r_lo: float,
                     torque: float, model: npt.NDArray[np.float64]) -> tuple[float, float, int]:
    """`map_kernel` without the trace: (height [m], speed [m/s], failure code)."""
    no_trace = model[:0].reshape((0, _TRACE_WIDTH))  # an empty view: nothing allocated
    z, yd, code, _ = map_kernel(height, speed, angle, r_td, r_lo, torque, model, no_trace)
    return z, yd, code


@njit(**_JIT)
def stiffness_kernel(height: float, speed: float, angle: float, r_td: float, r_lo: float,
                     torque: float, model: npt.NDArray[np.float64],
                     relative_step: float) -> tuple[float, float, int]:
    """Central difference d f_hat / d k_hat (height, speed, failure code of either side)."""
    k, m = model[_M_K], model[_M_MASS]
    delta = relative_step * k
    shifted = model.copy()
    no_trace = np.empty((0, _TRACE_WIDTH))
    shifted[_M_KM] = (k + delta) / m
    zu, yu, fu, _ = map_kernel(height, speed, angle, r_td, r_lo, torque, shifted, no_trace)
    shifted[_M_KM] = (k - delta) / m
    zd, yd, fd, _ = map_kernel(height, speed, angle, r_td, r_lo, torque, shifted, no_trace)
    return (zu - zd) / (2.0 * delta), (yu - yd) / (2.0 * delta), fu if fu != _OK else fd


@dataclass(frozen=True)
class ApproximateMap:
    """f_hat(X, u; k_hat, b_hat, m_hat) with an output bias, for one variant.

    Attributes
    ----------
    params : SlipParams
        The map's own model parameters (k_hat, b_hat, m_hat, l0, g); not the plant's.
    variant : {"v0", "v1", "v3"}
        Closed-form variant (module docstring).
    bias_height : float
        Constant added to every predicted apex height [m].
    bias_speed : float
        Constant added to every predicted apex speed [m/s].
    torque_law : {"constant", "proportional"}
        How the SLIP-T hip torque of the commands it predicts follows the torque input
        (`states.TORQUE_LAWS`); `predict` refuses a command of the other law.

    References
    ----------
    Er & Ankarali, "Adaptive control of underactuated planar pronking hexapod", eq. (f_hat);
    Saranli et al. 2010, Nonlinear Dyn 62:729-742; physics.md section C.
    """

    params: SlipParams = field(default_factory=SlipParams)
    variant: Variant = "v3"
    bias_height: float = 0.0
    bias_speed: float = 0.0
    torque_law: TorqueLaw = "constant"
    #: The compiled kernel's parameter vector (`map_kernel`), built from the fields above.
    model: npt.NDArray[np.float64] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.variant not in VARIANTS:
            raise InvalidParameterError(f"ApproximateMap.variant must be one of "
                                        f"{sorted(VARIANTS)}, got {self.variant!r}")
        try:
            require_finite("ApproximateMap", bias_height=self.bias_height,
                           bias_speed=self.bias_speed)
        except InvalidStateError as exc:
            raise InvalidParameterError(str(exc)) from None
        corrections, adaptive = VARIANTS[self.variant]
        p = self.params
        model = np.empty(MODEL_SIZE)
        model[_M_KM] = p.stiffness / p.mass
        model[_M_SIGMA] = 0.5 * p.damping / p.mass
        model[_M_G], model[_M_L0] = p.gravity, p.rest_length
        model[_M_PASSES], model[_M_ADAPTIVE] = corrections, float(adaptive)
        model[_M_BIAS_Z], model[_M_BIAS_YD] = self.bias_height, self.bias_speed
        model[_M_MASS], model[_M_K] = p.mass, p.stiffness
        if self.torque_law not in TORQUE_LAWS:
            raise InvalidParameterError(f"ApproximateMap.torque_law must be one of "
                                        f"{TORQUE_LAWS}, got {self.torque_law!r}")
        model[_M_LAW] = 1.0 if self.torque_law == "proportional" else 0.0
        object.__setattr__(self, "model", model)

    def next_apex(self, height: float, speed: float, angle: float, r_td: float, r_lo: float,
                  torque: float = 0.0) -> MapOutput:
        """Scalar hot path: predicted (height [m], speed [m/s], failure) from plain floats.

        ``torque`` is the constant SLIP-T stance hip torque [N m]. Inputs are not validated
        (the object API does that); height and speed are NaN when the stride is predicted to
        fail.
        """
        z, yd, code, _ = map_kernel(height, speed, angle, r_td, r_lo, torque, self.model,
                                    _NO_TRACE)
        return z, yd, KERNEL_FAILURES[code]

    __call__ = next_apex

    def predict(self, apex: Apex, command: Command) -> MapPrediction:
        """The predicted next apex with every stance pass (see `predict_apex`)."""
        if command.torque != 0.0 and command.torque_law != self.torque_law:
            raise InvalidParameterError(f"a {command.torque_law} torque command on a map of "
                                        f"the {self.torque_law} torque law")
        trace = np.empty((_MAX_PASSES, _TRACE_WIDTH))
        z, yd, code, count = map_kernel(apex.height, apex.speed, command.angle, command.r_td,
                                        command.r_lo, command.torque, self.model, trace)
        passes = tuple(StancePass(StancePhase(*row[:_PHASE_FIELDS]),
                                  StancePhase(*row[_PHASE_FIELDS:2 * _PHASE_FIELDS]),
                                  row[2 * _PHASE_FIELDS])
                       for row in trace[:count].tolist())
        if code != _OK:
            return MapPrediction(None, KERNEL_FAILURES[code], passes)
        return MapPrediction(Apex(height=z, speed=yd), None, passes)

    def with_params(self, params: SlipParams) -> ApproximateMap:
        """The same variant and bias with other model parameters (e.g. an adapted k_hat)."""
        return ApproximateMap(params, self.variant, self.bias_height, self.bias_speed,
                              self.torque_law)

    def with_output_bias(self, fraction: float, target: Apex) -> ApproximateMap:
        """The same map whose output is offset by ``fraction`` of the target apex (e.g. -0.05)."""
        return ApproximateMap(self.params, self.variant, fraction * target.height,
                              fraction * target.speed, self.torque_law)


def predict_apex(apex: Apex, command: Command, params: SlipParams | None = None, *,
                 variant: Variant = "v3") -> MapPrediction:
    """Predict the next apex of the damped SLIP (or SLIP-T) with the approximate stance map.

    Parameters
    ----------
    apex : Apex
        Current apex; uses height z_a [m] and forward speed y_dot_a [m/s].
    command : Command
        u = (theta_td [rad], r_td [m], r_lo [m]) and the constant stance hip torque [N m]
        (zero for the passive SLIP).
    params : SlipParams, optional
        The map's model parameters (default: the nominal P6 template).
    variant : {"v0", "v1", "v3"}
        Closed-form variant; V3 is the project default.

    Returns
    -------
    MapPrediction
        Next apex (height [m], speed [m/s]) or the predicted FailureKind, plus the stance passes.

    References
    ----------
    Er & Ankarali, eq. (f_hat); Saranli et al. 2010; physics.md sections C (steps 0-5) and
    D.1 (SLIP-T, eq. B2 with tau).
    """
    return ApproximateMap(params or SlipParams(), variant,
                          torque_law=command.torque_law).predict(apex, command)


def stance_phase_state(phase: StancePhase, t: float,
                       params: SlipParams) -> tuple[float, float, float]:
    """Closed-form (r [m], r_dot [m/s], psi [rad]) of a stance phase at time t [s] into it.

    Parameters
    ----------
    phase : StancePhase
        A phase from `MapPrediction.passes`.
    t : float
        Time since the start of the phase [s]; meaningful on [0, phase.duration].
    params : SlipParams
        The parameters of the map that produced the phase.

    References
    ----------
    physics.md section C, step 1.
    """
    r_eq, w0sq, wd, a, b = _phase(phase.start_radius, phase.start_rate, phase.rest_length,
                                  phase.momentum, phase.centre, phase.gravity_factor,
                                  params.stiffness / params.mass,
                                  0.5 * params.damping / params.mass, params.gravity)
    if wd < 0.0:
        raise InvalidParameterError("the phase is overdamped under these parameters")
    sigma = 0.5 * params.damping / params.mass
    r, rd, swept = _evaluate(t, r_eq, w0sq, wd, sigma, a, b, phase.start_rate)
    return r, rd, _angle(t, phase.start_angle, phase.momentum, phase.centre, r_eq, swept)


def command_sensitivity(return_map: ReturnMap, apex: Apex, command: Command, *,
                        step: float = 1e-6) -> CommandSensitivity:
    """d f_hat / d u by central differences (one-sided next to a failure boundary).

    Parameters
    ----------
    return_map : ReturnMap
        Any predictor, e.g. an `ApproximateMap`.
    apex, command : Apex, Command
        Where to differentiate; the map must predict a completed stride there. A hip torque
        is held at its value (and passed to the map only when it is nonzero).
    step : float
        Difference step: ``step`` rad for the angle and ``step * r`` [m] for each leg length.

    Returns
    -------
    CommandSensitivity
        2 x 3 Jacobian, rows (height, speed), columns (angle, r_td, r_lo).

    References
    ----------
    physics.md sections E (solver) and F (sensitivities).
    """
    x = [apex.height, apex.speed, command.angle, command.r_td, command.r_lo]
    if command.torque != 0.0:
        x.append(command.torque)
    z0, y0, f0 = return_map(*x)
    if f0 is not None:
        raise InvalidStateError(f"the map predicts a failed stride ({f0.value}) at {x!r}")
    matrix = np.empty((2, 3))
    for j, h in enumerate((step, step * command.r_td, step * command.r_lo)):
        up = list(x)
        down = list(x)
        up[2 + j] += h
        down[2 + j] -= h
        zu, yu, fu = return_map(*up)
        zd, yd, fd = return_map(*down)
        if fu is None and fd is None:
            matrix[:, j] = (zu - zd) / (2.0 * h), (yu - yd) / (2.0 * h)
        elif fu is None:
            matrix[:, j] = (zu - z0) / h, (yu - y0) / h
        elif fd is None:
            matrix[:, j] = (z0 - zd) / h, (y0 - yd) / h
        else:
            raise InvalidStateError(f"the map fails on both sides of {x!r} (input {j}, "
                                    f"step {h!r})")
    return CommandSensitivity(matrix)


def stiffness_sensitivity(approximate_map: ApproximateMap, apex: Apex, command: Command, *,
                          relative_step: float = 1e-4) -> StiffnessSensitivity:
    """d f_hat / d k_hat by a central difference with step delta = relative_step * k_hat.

    Parameters
    ----------
    approximate_map : ApproximateMap
        The map (its params.stiffness is k_hat [N/m]).
    apex, command : Apex, Command
        Where to differentiate (hip torque included); the map must predict a completed stride
        at k_hat +- delta.
    relative_step : float
        delta / k_hat (physics.md F: 1e-4).

    Returns
    -------
    StiffnessSensitivity
        Height [m per N/m] and speed [(m/s) per N/m] sensitivities.

    References
    ----------
    Er & Ankarali, adaptation law; physics.md section F (S_n = d f_hat / d k_hat).
    """
    height, speed, code = stiffness_kernel(apex.height, apex.speed, command.angle, command.r_td,
                                           command.r_lo, command.torque, approximate_map.model,
                                           relative_step)
    failure = KERNEL_FAILURES[code]
    if failure is not None:
        raise InvalidStateError(f"the map predicts a failed stride ({failure.value}) within "
                                f"k_hat +- {relative_step * approximate_map.params.stiffness:g}"
                                f" N/m")
    return StiffnessSensitivity(height, speed)


#: Section H grid around the operating point: apex heights [m] and speeds [m/s] (5 x 5),
#: touchdown angles 10-40 deg (16), and (r_td, r_lo) as fractions of l0.
OPERATING_HEIGHTS = (0.185, 0.215)
OPERATING_SPEEDS = (1.4, 1.8)
ACCURACY_ANGLES_DEG = (10.0, 40.0, 16)
ACCURACY_LEG_LENGTHS = ((1.0, 1.0), (0.95, 1.0), (0.9, 1.0))
#: SLIP-T grid around its operating point (physics.md D.1: tau = 7.00 N m at X*, P6): hip
#: torques [N m] with r_td = r_lo = l0.
ACCURACY_TORQUES = (2.0, 4.5, 7.0, 9.5, 12.0)
#: The same for the proportional torque law (2.4 N m at X*; bound 0.35 m g l0 = 5.4 N m).
ACCURACY_TRACTION_TORQUES = (1.0, 2.0, 3.0, 4.0, 5.0)


@dataclass(frozen=True)
class AccuracyRow:
    """Relative errors of one variant's predicted next apex against the plant on one subset.

    ``count`` strides in the subset; ``map_failures`` of them the map predicts to fail (they
    are left out of the error statistics). Errors are |predicted - plant| / plant.
    """

    variant: str
    subset: str
    count: int
    map_failures: int
    mean_height: float
    max_height: float
    mean_speed: float
    max_speed: float


def map_accuracy(params: SlipParams, *, variants: tuple[str, ...] = ("v0", "v1", "v3"),
                 heights: tuple[float, float] = OPERATING_HEIGHTS,
                 speeds: tuple[float, float] = OPERATING_SPEEDS, points: int = 5,
                 angles_deg: tuple[float, float, int] = ACCURACY_ANGLES_DEG,
                 leg_lengths: tuple[tuple[float, float], ...] = ACCURACY_LEG_LENGTHS,
                 torques: tuple[float, ...] = (0.0,),
                 torque_law: TorqueLaw = "constant") -> tuple[AccuracyRow, ...]:
    """Accuracy of the approximate map against the numerical SLIP plant (physics.md H).

    The grid is ``points`` x ``points`` apexes over ``heights`` x ``speeds``, touchdown angles
    ``linspace(*angles_deg)``, leg lengths (r_td, r_lo) as fractions of l0 and stance hip
    torques ``torques`` [N m] of ``torque_law`` (the SLIP-T plant for nonzero ones). Strides the
    plant
    completes with 0.5 <= y_dot_next / y_dot <= 1.5 are "plausible"; of those, strides whose
    height and speed change by less than 10 % are "near-periodic".

    Parameters
    ----------
    params : SlipParams
        Both the plant's and the map's parameters (a calibrated map).
    variants : tuple of str
        Map variants to evaluate.

    Returns
    -------
    tuple of AccuracyRow
        For each variant, a "near-periodic" and an "all plausible" row.

    References
    ----------
    physics.md section H (grid, subsets and the verified error table).
    """
    from pronk_ros.core.slip import simulate_stride

    l0 = params.rest_length
    samples: list[tuple[Apex, Command, Apex, bool]] = []
    for z in np.linspace(*heights, points):
        for yd in np.linspace(*speeds, points):
            apex = Apex(float(z), float(yd))
            for angle in np.radians(np.linspace(*angles_deg)):
                for r_td, r_lo in leg_lengths:
                    for torque in torques:
                        command = Command(float(angle), r_td * l0, r_lo * l0, float(torque),
                                          torque_law)
                        nxt = simulate_stride(apex, command, params).next_apex
                        if nxt is None or not 0.5 <= nxt.speed / yd <= 1.5:
                            continue
                        periodic = (abs(nxt.height / z - 1.0) < 0.1
                                    and abs(nxt.speed / yd - 1.0) < 0.1)
                        samples.append((apex, command, nxt, periodic))
    rows = []
    for variant in variants:
        fmap = ApproximateMap(params, variant, torque_law=torque_law)  # type: ignore[arg-type]
        for subset in ("near-periodic", "all plausible"):
            chosen = [s for s in samples if s[3] or subset == "all plausible"]
            errors, failures = [], 0
            for apex, command, nxt, _ in chosen:
                zp, ydp, failure = fmap(apex.height, apex.speed, command.angle, command.r_td,
                                        command.r_lo, command.torque)
                if failure is not None:
                    failures += 1
                    continue
                errors.append((abs(zp / nxt.height - 1.0), abs(ydp / nxt.speed - 1.0)))
            e = np.array(errors).reshape(-1, 2)
            stats = (e.mean(axis=0), e.max(axis=0)) if len(e) else (np.zeros(2), np.zeros(2))
            rows.append(AccuracyRow(variant, subset, len(chosen), failures,
                                    float(stats[0][0]), float(stats[1][0]),
                                    float(stats[0][1]), float(stats[1][1])))
    return tuple(rows)


def format_accuracy_table(rows: tuple[AccuracyRow, ...], title: str = "") -> str:
    """The rows as a fixed-width text table (errors in percent)."""
    lines = [title] if title else []
    lines.append(f"{'variant':<8}{'subset':<15}{'N':>5}{'map fail':>9}{'mean e_z':>10}"
                 f"{'max e_z':>9}{'mean e_yd':>11}{'max e_yd':>10}")
    for r in rows:
        lines.append(f"{r.variant:<8}{r.subset:<15}{r.count:>5}{r.map_failures:>9}"
                     f"{100 * r.mean_height:>9.2f}%{100 * r.max_height:>8.2f}%"
                     f"{100 * r.mean_speed:>10.2f}%{100 * r.max_speed:>9.2f}%")
    return "\n".join(lines)
