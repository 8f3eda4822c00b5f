"""The gait-level dead-beat controller: the command u_n with f_hat(X_n, u_n) = X* (physics.md E).

Two equations (next apex height and speed). The `CommandBounds` say which inputs the robot has:

* input set ``"radial"`` (the seed's): three inputs (theta_td, r_td, r_lo), no hip torque. The
  default ``"pinned"`` mode fixes r_lo = l0 and solves (theta_td, r_td) as a bounded
  least-squares problem; ``"regularised"`` solves all three with
  min ||(f_hat - X*)/X*||^2 + mu ||u - u_ref||^2 (angles in rad, lengths in l0).
* input set ``"torque"`` (SLIP-T, physics.md D.1 and D.4): two inputs, theta_td and a constant
  stance hip torque tau, with the leg lengths pinned at r_td = r_lo = l0; the ``"pinned"`` mode
  solves (theta_td, tau) (tau scaled by the half-width of its bounds). No rest-length switch
  is asked of the anchor, whose hip torques cannot make the radial force it needs.
* input set ``"traction"``: as ``"torque"``, but the hip torque follows the leg's radial force,
  tau(t) = tau_cmd F_r(t)/(m g) (`Command.torque_law` "proportional"), so the template's
  tangential over radial force is tau_cmd/(m g r) at every instant: the plan asks no toe for
  more friction than its bound allows (`traction_torque_bound`), where a constant torque asks
  for a tangential force tau/r at touchdown, while the leg force is still near zero.

The input set lives in the bounds so that every caller handed a scenario's bounds solves the
scenario's problem. Each solve is a projected Levenberg-Marquardt iteration written for two or
three unknowns, with forward-difference Jacobians, warm-started from the previous stride's
command (or from the best point of a coarse grid over the bounds). The iteration is compiled
with numba (`_solve`) and calls the compiled predictor directly, so a warm solve never returns
to Python: it inverts the approximate analytic map (`ApproximateMap`) or the numerical SLIP
plant itself (`plant_return_map`, an "oracle" predictor). `deadbeat_command` and
`DeadbeatController` are the Python face: they check the inputs, scale the box and build the
`DeadbeatSolution`.

An unreachable target yields the bounded least-squares command flagged ``feasible=False`` with
its residual; no command in the bounds completing a stride yields ``failure`` and an infinite
residual. Invalid targets raise `InfeasibleTargetError`; bad bounds `InvalidParameterError`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import numpy.typing as npt
from numba import njit

from pronk_ros.core import approximate_map, slip
from pronk_ros.core.approximate_map import ApproximateMap, MapOutput, ReturnMap
from pronk_ros.core.errors import InfeasibleTargetError, InvalidParameterError
from pronk_ros.core.jit import JIT as _JIT
from pronk_ros.core.parameters import SlipParams
from pronk_ros.core.states import Apex, Command, FailureKind, TorqueLaw

Mode = Literal["pinned", "regularised"]
MODES: tuple[str, ...] = ("pinned", "regularised")
InputSet = Literal["radial", "torque", "traction"]
INPUT_SETS: tuple[str, ...] = ("radial", "torque", "traction")
#: The SLIP-T torque law of each input set's commands.
INPUT_TORQUE_LAWS: dict[str, TorqueLaw] = {"radial": "constant", "torque": "constant",
                                           "traction": "proportional"}
#: The traction input's bound as a friction ratio: |tau_cmd| <= TRACTION_RATIO m g l0, so the
#: template's tangential force is at most 0.35 of its radial force at rest length (0.5 at the
#: deepest compression of 0.7 l0), which with a leg 20-25 degrees from vertical keeps the toe
#: force inside a cone of mu = 0.8 (38.7 degrees).
TRACTION_RATIO = 0.35

#: Coarse grid of cold starts over the bounds: angles x touchdown lengths (or torques).
_GRID_ANGLES = 4
_GRID_LENGTHS = 3
#: How many of the best grid points are refined before the target is declared unreachable.
_GRID_REFINED = 4


@dataclass(frozen=True)
class CommandBounds:
    """The gait-level input set and its box bounds (module docstring).

    Bounds on u = (theta_td [rad], r_td [m], r_lo [m]) for the ``"radial"`` input set, with
    the pinned r_lo = l0 [m]; on (theta_td, tau [N m]) for the ``"torque"`` set, with the pinned
    r_td = r_lo = l0. Defaults are physics.md E for the nominal leg: theta in [2, 45] deg, r_td
    and r_lo in [0.7, 1.0] l0 with l0 = 0.175 m, and tau in [-20, 20] N m (the template torque,
    shared by the anchor's hips). Use `for_leg` for another rest length.
    """

    angle_min: float = math.radians(2.0)
    angle_max: float = math.radians(45.0)
    r_td_min: float = 0.7 * 0.175
    r_td_max: float = 0.175
    r_lo_min: float = 0.7 * 0.175
    r_lo_max: float = 0.175
    rest_length: float = 0.175
    torque_min: float = -20.0
    torque_max: float = 20.0
    input_set: InputSet = "radial"
    #: The scaled boxes of the pinned and the regularised solve (built once, for the hot path).
    _boxes: tuple[_Box, _Box] = field(init=False, repr=False, compare=False)
    _lowest_touchdown_height: float = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.input_set not in INPUT_SETS:
            raise InvalidParameterError(f"CommandBounds.input_set must be one of {INPUT_SETS}, "
                                        f"got {self.input_set!r}")
        values = (self.angle_min, self.angle_max, self.r_td_min, self.r_td_max, self.r_lo_min,
                  self.r_lo_max, self.rest_length, self.torque_min, self.torque_max)
        if not all(math.isfinite(v) for v in values):
            raise InvalidParameterError(f"CommandBounds must be finite, got {self!r}")
        if not 0.0 < self.angle_min <= self.angle_max < 0.5 * math.pi:
            raise InvalidParameterError(f"CommandBounds angles must satisfy 0 < min <= max < "
                                        f"pi/2 rad, got [{self.angle_min!r}, "
                                        f"{self.angle_max!r}]")
        for name, lo, hi in (("r_td", self.r_td_min, self.r_td_max),
                             ("r_lo", self.r_lo_min, self.r_lo_max)):
            if not 0.0 < lo <= hi:
                raise InvalidParameterError(f"CommandBounds {name} must satisfy 0 < min <= max "
                                            f"[m], got [{lo!r}, {hi!r}]")
        if not self.r_lo_min <= self.rest_length <= self.r_lo_max:
            raise InvalidParameterError(f"CommandBounds.rest_length {self.rest_length!r} m (the "
                                        f"pinned r_lo) must lie in [{self.r_lo_min!r}, "
                                        f"{self.r_lo_max!r}]")
        if not self.torque_min < self.torque_max:
            raise InvalidParameterError(f"CommandBounds torque must satisfy min < max [N m], "
                                        f"got [{self.torque_min!r}, {self.torque_max!r}]")
        object.__setattr__(self, "_boxes", (_Box(self, False), _Box(self, True)))
        shortest = self.rest_length if self.torque_inputs else self.r_td_min
        object.__setattr__(self, "_lowest_touchdown_height", shortest * math.cos(self.angle_max))

    @classmethod
    def for_leg(cls, rest_length: float, *, angle_deg: tuple[float, float] = (2.0, 45.0),
                r_td: tuple[float, float] = (0.7, 1.0), r_lo: tuple[float, float] = (0.7, 1.0),
                torque: tuple[float, float] = (-20.0, 20.0),
                input_set: InputSet = "radial") -> CommandBounds:
        """Bounds with leg lengths given as fractions of the rest length l0 [m], torque [N m]."""
        return cls(math.radians(angle_deg[0]), math.radians(angle_deg[1]),
                   r_td[0] * rest_length, r_td[1] * rest_length, r_lo[0] * rest_length,
                   r_lo[1] * rest_length, rest_length, torque[0], torque[1], input_set)

    @property
    def torque_inputs(self) -> bool:
        """Whether the inputs are (theta_td, tau) with the leg lengths pinned at l0."""
        return self.input_set != "radial"

    @property
    def torque_law(self) -> TorqueLaw:
        """The torque law of the commands (`INPUT_TORQUE_LAWS`)."""
        return INPUT_TORQUE_LAWS[self.input_set]

    @property
    def lowest_touchdown_height(self) -> float:
        """The lowest hip height at which a bounded leg can touch down [m]."""
        return self._lowest_touchdown_height


@dataclass(frozen=True)
class SolverOptions:
    """Tolerances of the dead-beat solve.

    Attributes
    ----------
    tolerance : float
        Stop when the relative residual ||(f_hat - X*)/X*|| falls to this.
    feasible_residual : float
        The command is dead-beat (``feasible``) when its residual is at most this.
    max_iterations : int
        Levenberg-Marquardt iterations per start.
    regularisation : float
        mu of the regularised mode (u scaled to rad and l0); its optimum is then moved onto
        f_hat = X* by minimum-norm Newton steps, so mu sets where on the solution family the
        command lands, not how exactly it hits the target.
    step : float
        Forward-difference step (rad, and fraction of l0).
    """

    tolerance: float = 1e-11
    feasible_residual: float = 1e-8
    max_iterations: int = 40
    regularisation: float = 1e-6
    step: float = 1e-7
    #: The options part of the compiled solve's problem vector (_O_* entries).
    _values: list[float] = field(init=False, repr=False, compare=False)
    #: The dataclass hash, computed once (the options key the problem vectors of every solve).
    _hash: int = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        for name in ("tolerance", "feasible_residual", "regularisation", "step"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise InvalidParameterError(f"SolverOptions.{name} must be finite and >= 0, "
                                            f"got {value!r}")
        if self.step <= 0.0 or self.max_iterations < 1:
            raise InvalidParameterError(f"SolverOptions needs step > 0 and max_iterations >= 1, "
                                        f"got {self.step!r}, {self.max_iterations!r}")
        object.__setattr__(self, "_values", [
            self.tolerance, self.tolerance**2, self.feasible_residual,
            float(self.max_iterations), self.step])
        object.__setattr__(self, "_hash", hash((self.tolerance, self.feasible_residual,
                                                 self.max_iterations, self.regularisation,
                                                 self.step)))

    def __hash__(self) -> int:
        return self._hash


@dataclass(frozen=True)
class DeadbeatSolution:
    """Result of a dead-beat solve.

    Attributes
    ----------
    command : Command
        The bounded command (the best one found when the target is unreachable).
    predicted_apex : Apex or None
        The map's next apex under ``command``; None when no bounded command completes a stride.
    feasible : bool
        True when the command is dead-beat: residual <= SolverOptions.feasible_residual.
    residual : float
        ||(f_hat(X_n, u) - X*)/X*||_2 (dimensionless); inf when ``failure`` is set.
    iterations : int
        Levenberg-Marquardt iterations over all starts.
    evaluations : int
        Return-map evaluations.
    failure : FailureKind or None
        Why the map predicts a failed stride for every command tried (None otherwise).
    """

    command: Command
    predicted_apex: Apex | None
    feasible: bool
    residual: float
    iterations: int
    evaluations: int
    failure: FailureKind | None = None


class _Box:
    """The scaled unknowns of a solve: theta [rad], then r_td and r_lo [l0] (radial input set)
    or tau [half-width of its bounds] (torque input set), and their box."""

    def __init__(self, bounds: CommandBounds, three: bool) -> None:
        self.l0 = l0 = bounds.rest_length
        self.three = three
        self.torque = bounds.torque_inputs
        self.torque_law = bounds.torque_law
        self.torque_scale = 0.5 * (bounds.torque_max - bounds.torque_min)
        if self.torque:
            lo = [bounds.angle_min, bounds.torque_min / self.torque_scale]
            hi = [bounds.angle_max, bounds.torque_max / self.torque_scale]
        else:
            lo = [bounds.angle_min, bounds.r_td_min / l0]
            hi = [bounds.angle_max, bounds.r_td_max / l0]
        if three:
            lo.append(bounds.r_lo_min / l0)
            hi.append(bounds.r_lo_max / l0)
        self.lo_list, self.hi_list = lo, hi
        pad = [0.0] * (3 - len(lo))
        self.box_values = lo + pad + hi + pad
        self._fixed: dict[tuple[int, SolverOptions], Vector] = {}
        #: The last problem vector handed out, with its kind and options (a solve asks for the
        #: same one again and again: `deadbeat_command` takes it without hashing the options).
        self._last: tuple[int, SolverOptions | None, Vector] = (-1, None, np.empty(0))

    def scaled(self, command: Command) -> list[float]:
        if self.torque:
            x = [command.angle, command.torque / self.torque_scale]
        elif self.three:
            x = [command.angle, command.r_td / self.l0, command.r_lo / self.l0]
        else:
            x = [command.angle, command.r_td / self.l0]
        lo, hi = self.lo_list, self.hi_list
        for i in range(len(x)):
            x[i] = min(max(x[i], lo[i]), hi[i])
        return x

    def fixed(self, kind: int, options: SolverOptions) -> Vector:
        """The problem vector of `_solve` (_P_* entries) without the apex, the target, the start
        and the reference (zeros), which `_solve_from` fills in; built once per options, and
        kept as `_last` (which a solve takes first)."""
        key = (kind, options)
        fixed = self._fixed.get(key)
        if fixed is None:
            root_mu = math.sqrt(options.regularisation)
            fixed = np.array([0.0] * 4 + [self.l0, self.torque_scale, root_mu, self.three,
                                          self.torque, kind] + [0.0] * 8 + self.box_values
                             + options._values)
            self._fixed[key] = fixed
        self._last = (kind, options, fixed)
        return fixed

    def command(self, x0: float, x1: float, x2: float) -> Command:
        """The command of scaled unknowns in the box (x2 unused with two unknowns), so valid:
        built without the checks, its fields written into the new object's dict (`_NEW`)."""
        command = _NEW(Command)
        fields = command.__dict__
        fields["angle"] = x0
        if self.torque:
            fields["r_td"] = fields["r_lo"] = self.l0
            fields["torque"] = x1 * self.torque_scale
            fields["torque_law"] = self.torque_law
        else:
            fields["r_td"] = x1 * self.l0
            fields["r_lo"] = x2 * self.l0 if self.three else self.l0
            fields["torque"] = 0.0
            fields["torque_law"] = "constant"
        return command


#: Builds a frozen dataclass without its __init__ (and checks): the hot path then writes the
#: fields into the object's dict, as the dataclass's own __init__ would, in field order.
_NEW = object.__new__
#: No start command (a NaN angle) in the scalar arguments of the compiled solve.
_NO_COMMAND = _NEW(Command)
_NO_COMMAND.__dict__.update(angle=math.nan, r_td=math.nan, r_lo=math.nan, torque=math.nan,
                            torque_law="constant")


_DEFAULT_BOUNDS = CommandBounds()
_DEFAULT_OPTIONS = SolverOptions()




# Which compiled predictor a solve inverts: the approximate map or the SLIP plant.
_APPROXIMATE, _PLANT = 0, 1
_KERNEL_FAILURES = (approximate_map.KERNEL_FAILURES, slip.KERNEL_FAILURES)
# The problem vector of a compiled solve: the measured apex, the target, l0, the torque scale,
# sqrt(mu), whether r_lo is an unknown (regularised) and whether the inputs are torques.
_P_Z, _P_YD, _P_ZT, _P_YDT, _P_L0, _P_TORQUE_SCALE, _P_ROOT_MU = 0, 1, 2, 3, 4, 5, 6
_P_THREE, _P_TORQUE, _P_KIND = 7, 8, 9
# Then the start and the reference of the iteration: a flag (1 if given), the scaled unknowns.
_P_START, _P_REF = 10, 14
# Then the box (lower, upper bounds of three unknowns, unused ones zero) and the options.
_P_LO, _P_HI, _P_OPTIONS = 18, 21, 24
# The options part of the problem vector (`SolverOptions._values`).
_O_TOL, _O_TOL2, _O_FEASIBLE, _O_MAX_ITERATIONS, _O_STEP = 0, 1, 2, 3, 4


Vector = npt.NDArray[np.float64]

# The small helpers of the iteration are inlined into it (``inline="always"``): a compiled call
# passing arrays increments and decrements each array's reference count (atomically), and those
# were ~13 % of a warm solve in perf.


@njit(inline="always", **_JIT)
def _predict(problem: Vector, model: Vector, angle: float, r_td: float, r_lo: float,
             torque: float) -> tuple[float, float, int]:
    if problem[_P_KIND] == _APPROXIMATE:
        return approximate_map.next_apex_kernel(problem[_P_Z], problem[_P_YD], angle, r_td,
                                                r_lo, torque, model)
    return slip.next_apex_kernel(problem[_P_Z], problem[_P_YD], angle, r_td, r_lo, torque,
                                 model)


@njit(inline="always", **_JIT)
def _residuals(x: Vector, problem: Vector, model: Vector, ref: Vector,
               counts: npt.NDArray[np.int64], res: Vector) -> tuple[bool, Vector]:
    """Relative apex errors (then the regularisation terms), written to ``res`` (2, or 2 + n
    entries when regularised) and returned; False for a failed stride, whose failure code is
    kept in counts[1] (counts[0] counts the evaluations)."""
    counts[0] += 1
    l0 = problem[_P_L0]
    three = problem[_P_THREE] != 0.0
    if problem[_P_TORQUE] != 0.0:
        z, yd, code = _predict(problem, model, x[0], l0, l0, x[1] * problem[_P_TORQUE_SCALE])
    else:
        r_lo = x[2] * l0 if three else l0
        z, yd, code = _predict(problem, model, x[0], x[1] * l0, r_lo, 0.0)
    if code != 0:
        counts[1] = code
        return False, res
    res[0] = (z - problem[_P_ZT]) / problem[_P_ZT]
    res[1] = (yd - problem[_P_YDT]) / problem[_P_YDT]
    if three:
        m = problem[_P_ROOT_MU]
        for i in range(len(x)):
            res[2 + i] = m * (x[i] - ref[i])
    return True, res


@njit(inline="always", **_JIT)
def _touches_down(x: Vector, problem: Vector) -> bool:
    """The analytic feasibility condition z_a > r_td cos(theta), with a small margin."""
    length = 1.0 if problem[_P_TORQUE] != 0.0 else x[1]
    touches: bool = length * problem[_P_L0] * math.cos(x[0]) < problem[_P_Z] * (1.0 - 1e-9)
    return touches


@njit(inline="always", **_JIT)
def _projected(x: Vector, problem: Vector, lo: Vector, hi: Vector) -> Vector:
    """x clipped to the box, then r_td shortened (if the box allows) until it touches down;
    with the leg length pinned (torque inputs), the touchdown angle steepened instead. In
    place: returns x."""
    out = x
    for i in range(len(x)):
        out[i] = min(max(x[i], lo[i]), hi[i])
    if not _touches_down(out, problem):
        z, l0 = problem[_P_Z], problem[_P_L0]
        if problem[_P_TORQUE] != 0.0:
            out[0] = min(hi[0], math.acos(min(1.0, z * (1.0 - 2e-9) / l0)))
        else:
            out[1] = max(lo[1], z * (1.0 - 2e-9) / (l0 * math.cos(out[0])))
    return out


@njit(inline="always", **_JIT)
def _sq(v: Vector) -> float:
    total = 0.0
    for a in v:
        total += a * a
    return total


@njit(inline="always", **_JIT)
def _norm(res: Vector) -> float:
    """The dead-beat residual: the norm of the relative apex errors only."""
    return math.hypot(res[0], res[1])


@njit(**_JIT)
def _cholesky_solve(a: npt.NDArray[np.float64], b: Vector, low: npt.NDArray[np.float64],
                    y: Vector) -> tuple[bool, Vector]:
    """Solve a x = b for a small symmetric positive-definite a; False if it is not. ``low``
    (at least n x n) and ``y`` (n) are work arrays; the solution is written to y."""
    n = len(b)
    for i in range(n):
        for j in range(i + 1):
            acc = a[i, j]
            for k in range(j):
                acc -= low[i, k] * low[j, k]
            if i == j:
                if acc <= 0.0:
                    return False, y
                low[i, i] = math.sqrt(acc)
            else:
                low[i, j] = acc / low[j, j]
    for i in range(n):
        acc = b[i]
        for k in range(i):
            acc -= low[i, k] * y[k]
        y[i] = acc / low[i, i]
    for i in range(n - 1, -1, -1):
        acc = y[i]
        for k in range(i + 1, n):
            acc -= low[k, i] * y[k]
        y[i] = acc / low[i, i]
    return True, y


@njit(**_JIT)
def _jacobian(x: Vector, res: Vector, step: float, problem: Vector, model: Vector, lo: Vector,
              hi: Vector, ref: Vector, counts: npt.NDArray[np.int64]) -> npt.NDArray[np.float64]:
    """Forward-difference rows d res_k / d x (m x n), stepping away from the nearer bound."""
    jac = np.zeros((len(res), len(x)))
    xp = x.copy()
    rp = np.empty(len(res))
    for i in range(len(x)):
        xp[i] += step
        h = step if xp[i] <= hi[i] and _touches_down(xp, problem) else -step
        xp[i] = x[i] + h
        ok, rp = _residuals(xp, problem, model, ref, counts, rp)
        if not ok:
            h = -h
            xp[i] = x[i] + h
            ok, rp = _residuals(xp, problem, model, ref, counts, rp)
        if ok:
            for k in range(len(res)):
                jac[k, i] = (rp[k] - res[k]) / h
        xp[i] = x[i]
    return jac


@njit(**_JIT)
def _levenberg_marquardt(x: Vector, res: Vector, problem: Vector, model: Vector, lo: Vector,
                         hi: Vector, ref: Vector, counts: npt.NDArray[np.int64],
                         options: Vector) -> tuple[Vector, Vector, int]:
    """Projected LM with Marquardt scaling from a completed stride; returns (x, res, iters).

    Steps are projected onto the box and the touchdown condition, so a best effort that lies
    on the edge of the strides that touch down is approached along that edge.

    The forward-difference Jacobian is carried along by Broyden rank-one updates and refreshed
    only when a step fails or stalls, which roughly halves the map evaluations.
    """
    n = len(x)
    three = problem[_P_THREE] != 0.0
    tol2, max_iterations, step = options[_O_TOL2], options[_O_MAX_ITERATIONS], options[_O_STEP]
    cost = _sq(res)
    damping = 1e-4
    jac = _jacobian(x, res, step, problem, model, lo, hi, ref, counts)
    fresh = True
    iterations = 0
    free = np.empty(n, np.int64)
    trial_res = res
    # Work arrays of every iteration, allocated once (an allocation costs about as much as a
    # tenth of a map evaluation).
    grad = np.empty(n)
    normal = np.empty((n, n))
    a_work = np.empty((n, n))
    rhs_work = np.empty(n)
    factor_work = np.empty((n, n))
    solution_work = np.empty(n)
    moved_by = np.empty(n)
    # The trial point and its residuals are written to these; an accepted trial swaps them
    # with the current ones (which the caller no longer reads).
    spare_x = np.empty(n)
    spare_res = np.empty(len(res))
    while iterations < max_iterations:
        if not three and cost <= tol2:
            break
        grad[:] = 0.0
        normal[:, :] = 0.0
        for k in range(len(res)):
            for i in range(n):
                grad[i] += jac[k, i] * res[k]
                for j in range(i + 1):
                    normal[i, j] += jac[k, i] * jac[k, j]
        n_free = 0
        largest = 0.0
        for i in range(n):
            if not ((x[i] <= lo[i] and grad[i] > 0.0) or (x[i] >= hi[i] and grad[i] < 0.0)):
                free[n_free] = i
                n_free += 1
                largest = max(largest, abs(grad[i]))
        found = False
        trial = x
        if n_free and largest > 1e-300:
            iterations += 1
            a = a_work[:n_free, :n_free]
            rhs = rhs_work[:n_free]
            solution = solution_work[:n_free]
            while damping < 1e12:
                for k in range(n_free):
                    i = free[k]
                    rhs[k] = -grad[i]
                    for m in range(n_free):
                        j = free[m]
                        a[k, m] = normal[i, j] if j < i else normal[j, i]
                    a[k, k] += damping * (normal[i, i] + 1e-12)
                solved, delta = _cholesky_solve(a, rhs, factor_work, solution)
                if solved:
                    trial = spare_x
                    trial[:] = x
                    for k in range(n_free):
                        trial[free[k]] += delta[k]
                    trial = _projected(trial, problem, lo, hi)
                    moved = False
                    for i in range(n):
                        moved = moved or trial[i] != x[i]
                    ok = False
                    if moved:
                        ok, trial_res = _residuals(trial, problem, model, ref, counts,
                                                   spare_res)
                    if ok and _sq(trial_res) < cost:
                        damping = max(0.1 * damping, 1e-15)
                        found = True
                        break
                    if not fresh:
                        break
                damping *= 10.0
        if not found:
            if fresh:
                break
            jac = _jacobian(x, res, step, problem, model, lo, hi, ref, counts)
            fresh = True
            continue
        trial_cost = _sq(trial_res)
        for i in range(n):
            moved_by[i] = trial[i] - x[i]
        step_sq = _sq(moved_by)
        for k in range(len(res)):
            miss = trial_res[k] - res[k]
            for i in range(n):
                miss -= jac[k, i] * moved_by[i]
            miss /= step_sq
            for i in range(n):
                jac[k, i] += miss * moved_by[i]
        # A best effort on a failure edge creeps; stop it sooner than the regularised descent,
        # which the minimum-norm polish finishes.
        stalled = cost - trial_cost <= (1e-10 if three else 1e-6) * cost
        was_fresh, fresh = fresh, False
        x, spare_x = trial, x
        res, spare_res = trial_res, res
        cost = trial_cost
        if stalled:
            if was_fresh or three:
                break
            jac = _jacobian(x, res, step, problem, model, lo, hi, ref, counts)
            fresh = True
    if three:
        x, res, extra = _polished(x, res, jac, problem, model, lo, hi, ref, counts, options)
        iterations += extra
    return x, res, iterations


@njit(**_JIT)
def _polished(x: Vector, res: Vector, jac: npt.NDArray[np.float64], problem: Vector,
              model: Vector, lo: Vector, hi: Vector, ref: Vector,
              counts: npt.NDArray[np.int64], options: Vector) -> tuple[Vector, Vector, int]:
    """Minimum-norm Newton steps delta = J^T (J J^T)^-1 (-r) from x onto f_hat = X*.

    The regularised optimum misses X* by O(mu); these steps close the gap while moving u as
    little as possible. They keep the first two rows of the Jacobian ``jac`` (the apex errors)
    from the LM iteration (chord method): x moves by O(mu) only.
    """
    iterations = 0
    gram = np.empty((2, 2))
    rhs = np.empty(2)
    factor = np.empty((2, 2))
    solution = np.empty(2)
    while iterations < options[_O_MAX_ITERATIONS] and _norm(res) > options[_O_TOL]:
        for i in range(2):
            for j in range(2):
                acc = 0.0
                for k in range(len(x)):
                    acc += jac[i, k] * jac[j, k]
                gram[i, j] = acc
        rhs[0], rhs[1] = -res[0], -res[1]
        solved, y = _cholesky_solve(gram, rhs, factor, solution)
        if not solved:
            break
        iterations += 1
        trial = np.empty(len(x))
        for k in range(len(x)):
            trial[k] = x[k] + y[0] * jac[0, k] + y[1] * jac[1, k]
        trial = _projected(trial, problem, lo, hi)
        ok, trial_res = _residuals(trial, problem, model, ref, counts, np.empty(len(res)))
        if not ok or _norm(trial_res) >= _norm(res):
            break
        x, res = trial, trial_res
    return x, res, iterations


@njit(**_JIT)
def _solve(problem: Vector,
           model: Vector) -> tuple[bool, float, float, float, float, float, int, int, int]:
    """The compiled solve: LM from the problem's start (if it has one), then, unless that
    converged, from the best points of a coarse grid over the box until one does.

    Returns (found, x[0], x[1], x[2] (NaN for two unknowns), the two apex residuals,
    iterations, evaluations, last failure code), scalars only (a returned array costs more to
    box than a warm solve); found is False when no command tried completes a stride.
    """
    counts = np.zeros(2, np.int64)
    three = problem[_P_THREE] != 0.0
    n = 3 if three else 2
    lo = problem[_P_LO:_P_LO + n]  # views: nothing writes to the problem or to these
    hi = problem[_P_HI:_P_HI + n]
    options = problem[_P_OPTIONS:]
    ref = problem[_P_REF + 1:_P_REF + 1 + n]
    start = problem[_P_START + 1:_P_START + 1 + n]
    feasible = options[_O_FEASIBLE]
    found = False
    best_x, best_res = start, np.empty(0)
    iterations = 0
    if problem[_P_START] != 0.0:
        ok, res = _residuals(start, problem, model, ref, counts, np.empty(2 + n if three else 2))
        if ok:
            best_x, best_res, iterations = _levenberg_marquardt(start, res, problem, model, lo,
                                                                hi, ref, counts, options)
            found = True
    if not found or _norm(best_res) > feasible:
        # The map can have separate basins: refine the best grid points until one converges.
        starts = np.empty((_GRID_ANGLES * _GRID_LENGTHS, n))
        residuals = np.empty((_GRID_ANGLES * _GRID_LENGTHS, 2 + n if three else 2))
        costs = np.empty(_GRID_ANGLES * _GRID_LENGTHS)
        count = 0
        for i in range(_GRID_ANGLES):
            for j in range(_GRID_LENGTHS):
                x = np.ones(n)
                x[0] = lo[0] + (hi[0] - lo[0]) * (i + 0.5) / _GRID_ANGLES
                x[1] = lo[1] + (hi[1] - lo[1]) * (j + 0.5) / _GRID_LENGTHS
                ok, res = _residuals(x, problem, model, ref, counts,
                                     np.empty(2 + n if three else 2))
                if ok:
                    starts[count], residuals[count], costs[count] = x, res, _sq(res)
                    count += 1
        order = np.argsort(costs[:count], kind="mergesort")  # stable: ties keep grid order
        for k in order[:_GRID_REFINED]:
            x, res, extra = _levenberg_marquardt(starts[k].copy(), residuals[k].copy(), problem,
                                                 model, lo, hi, ref, counts, options)
            iterations += extra
            if not found or _norm(res) < _norm(best_res):
                best_x, best_res, found = x, res, True
            if _norm(best_res) <= feasible:
                break
    if not found:
        return False, math.nan, math.nan, math.nan, math.inf, math.inf, iterations, counts[0], \
            counts[1]
    return (True, best_x[0], best_x[1], best_x[2] if n == 3 else math.nan, best_res[0],
            best_res[1], iterations, counts[0], counts[1])


@njit(**_JIT)
def _scaled_into(problem: Vector, at: int, angle: float, r_td: float, r_lo: float,
                 torque: float) -> None:
    """Flag entry ``at`` of the problem and write the command after it, scaled and clipped to
    the box as `_Box.scaled` does."""
    problem[at] = 1.0
    problem[at + 1] = angle
    n = 2
    if problem[_P_TORQUE] != 0.0:
        problem[at + 2] = torque / problem[_P_TORQUE_SCALE]
    else:
        problem[at + 2] = r_td / problem[_P_L0]
        if problem[_P_THREE] != 0.0:
            problem[at + 3] = r_lo / problem[_P_L0]
            n = 3
    for i in range(n):
        problem[at + 1 + i] = min(max(problem[at + 1 + i], problem[_P_LO + i]),
                                  problem[_P_HI + i])


@njit(**_JIT)
def _solve_from(fixed: Vector, model: Vector, height: float, speed: float,
                target_height: float, target_speed: float, angle: float, r_td: float,
                r_lo: float, torque: float, ref_angle: float, ref_r_td: float, ref_r_lo: float,
                ref_torque: float) -> tuple[bool, float, float, float, float, float, int, int,
                                            int]:
    """`_solve` of the problem `fixed` (`_Box.fixed`) completed with the measured apex, the
    target, and the start and reference commands (SI; a NaN angle: none given), all from
    plain floats: the problem vector is built here, not in Python."""
    problem = fixed.copy()
    problem[_P_Z], problem[_P_YD] = height, speed
    problem[_P_ZT], problem[_P_YDT] = target_height, target_speed
    if angle == angle:
        _scaled_into(problem, _P_START, angle, r_td, r_lo, torque)
    if ref_angle == ref_angle:
        _scaled_into(problem, _P_REF, ref_angle, ref_r_td, ref_r_lo, ref_torque)
    return _solve(problem, model)


@njit(**_JIT)
def _solve_from_start(fixed: Vector, model: Vector, height: float, speed: float,
                      target_height: float, target_speed: float, angle: float, r_td: float,
                      r_lo: float, torque: float
                      ) -> tuple[bool, float, float, float, float, float, int, int, int]:
    """`_solve_from` with the start as the reference, the controller's case: fewer arguments
    to pass from Python (each costs ~40 ns of the call)."""
    return _solve_from(fixed, model, height, speed, target_height, target_speed, angle, r_td,
                       r_lo, torque, angle, r_td, r_lo, torque)


def deadbeat_command(apex: Apex, target: Apex, return_map: ReturnMap, *,
                     bounds: CommandBounds | None = None, mode: Mode = "pinned",
                     initial: Command | None = None, reference: Command | None = None,
                     options: SolverOptions | None = None) -> DeadbeatSolution:
    """Solve f_hat(X_n, u) = X* for a bounded command u (the seed's dead-beat controller).

    Parameters
    ----------
    apex : Apex
        Measured apex X_n: height [m] and forward speed [m/s].
    target : Apex
        Desired next apex X*: height above the lowest bounded touchdown height [m], speed > 0
        [m/s].
    return_map : ReturnMap
        The predictor to invert, e.g. ``ApproximateMap(params_hat)`` or the plant.
    bounds : CommandBounds, optional
        The input set, its bounds and the pinned leg length (default: the radial inputs of
        physics.md E for l0 = 0.175 m).
    mode : {"pinned", "regularised"}
        Radial inputs: pin r_lo = l0 and solve (theta_td, r_td), or solve all three with
        regularisation. Torque inputs: "pinned" (r_td = r_lo = l0, solve (theta_td, tau)).
    initial : Command, optional
        Warm start, normally the previous stride's command; otherwise the best point of a coarse
        grid over the bounds. A warm start that does not converge falls back to the grid.
    reference : Command, optional
        u_ref of the regularised mode (default: the start).
    options : SolverOptions, optional
        Tolerances.

    Returns
    -------
    DeadbeatSolution
        Command, the map's predicted apex, whether it is dead-beat, the residual and counts.

    Raises
    ------
    InfeasibleTargetError
        Target speed <= 0 or target height at or below the lowest bounded touchdown height.
    InvalidParameterError
        Unknown mode, or the regularised mode with the torque input set (two inputs for two
        equations: nothing to regularise).

    References
    ----------
    Er & Ankarali, "Gait-Level Template-Based Control" (u = [theta, r_td, r_lo] with
    f_hat(X_n, u_n, p_n) = X*); physics.md sections E and D.1 (SLIP-T inputs).
    """
    bounds = bounds or _DEFAULT_BOUNDS
    options = options or _DEFAULT_OPTIONS
    if mode not in MODES:
        raise InvalidParameterError(f"mode must be one of {MODES}, got {mode!r}")
    regularised = mode == "regularised"
    if regularised and bounds.torque_inputs:
        raise InvalidParameterError("the torque input set solves (theta_td, tau) exactly; "
                                    "use mode 'pinned'")
    if target.speed <= 0.0:
        raise InfeasibleTargetError(f"target speed must be > 0 m/s (forward pronking), "
                                    f"got {target.speed!r}")
    if target.height <= bounds._lowest_touchdown_height:
        raise InfeasibleTargetError(f"target height {target.height!r} m is at or below the "
                                    f"lowest touchdown height {bounds.lowest_touchdown_height:.4g}"
                                    f" m: no stride could start from it")
    kind, model, law = _compiled(return_map)
    box = bounds._boxes[regularised]
    if box.torque and law != box.torque_law:  # the box's plain attributes: no property calls
        raise InvalidParameterError(f"the {bounds.input_set} input set has {bounds.torque_law} "
                                    f"torques, the predictor a {law} torque law")
    iterations = evaluations = 0
    if regularised and reference is None and initial is None:
        pinned = deadbeat_command(apex, target, return_map, bounds=bounds, options=options)
        initial, iterations, evaluations = pinned.command, pinned.iterations, pinned.evaluations
    last_kind, last_options, fixed = box._last
    if options is not last_options or kind != last_kind:
        fixed = box.fixed(kind, options)
    start = initial or _NO_COMMAND
    if reference is None or reference is initial:  # the reference is the start (if any)
        found, x0, x1, x2, res0, res1, extra_iterations, extra_evaluations, code = \
            _solve_from_start(fixed, model, apex.height, apex.speed, target.height,
                              target.speed, start.angle, start.r_td, start.r_lo, start.torque)
    else:
        found, x0, x1, x2, res0, res1, extra_iterations, extra_evaluations, code = _solve_from(
            fixed, model, apex.height, apex.speed, target.height, target.speed, start.angle,
            start.r_td, start.r_lo, start.torque, reference.angle, reference.r_td,
            reference.r_lo, reference.torque)
    iterations += extra_iterations
    evaluations += extra_evaluations
    if not found:
        x = box.scaled(Command(bounds.angle_min, bounds.r_td_max, bounds.rest_length)) + [0.0]
        fallback = initial or box.command(x[0], x[1], x[2])
        return DeadbeatSolution(fallback, None, False, math.inf, iterations, evaluations,
                                _KERNEL_FAILURES[kind][code])
    residual = math.hypot(res0, res1)
    height, speed = target.height * (1.0 + res0), target.speed * (1.0 + res1)  # finite
    if height > 0.0:  # a valid apex: built without its checks
        predicted = _NEW(Apex)
        fields = predicted.__dict__
        fields["height"], fields["speed"] = height, speed
        fields["pitch"] = fields["pitch_rate"] = fields["position"] = fields["time"] = 0.0
    else:
        predicted = Apex(height, speed)
    solution = _NEW(DeadbeatSolution)
    fields = solution.__dict__
    fields["command"] = box.command(x0, x1, x2)
    fields["predicted_apex"] = predicted
    fields["feasible"] = residual <= options.feasible_residual
    fields["residual"] = residual
    fields["iterations"] = iterations
    fields["evaluations"] = evaluations
    fields["failure"] = None
    return solution


class DeadbeatController:
    """Stateful dead-beat controller: warm-starts each solve from the previous stride's command.

    ``return_map`` and ``target`` are plain attributes; replace them between strides (e.g. the
    stiffness adapter installs a map with the updated k_hat).
    """

    def __init__(self, return_map: ReturnMap, target: Apex, *,
                 bounds: CommandBounds | None = None, mode: Mode = "pinned",
                 options: SolverOptions | None = None) -> None:
        self.return_map = return_map
        self.target = target
        self.bounds = bounds or CommandBounds()
        self.mode: Mode = mode
        self.options = options or SolverOptions()
        self.last: DeadbeatSolution | None = None

    def command(self, apex: Apex) -> DeadbeatSolution:
        """The dead-beat solution for the measured apex; remembers it as the next warm start."""
        previous = self.last.command if self.last is not None else None
        solution = deadbeat_command(apex, self.target, self.return_map, bounds=self.bounds,
                                    mode=self.mode, initial=previous, reference=previous,
                                    options=self.options)
        self.last = solution
        return solution

    def reset(self) -> None:
        """Forget the warm start."""
        self.last = None


@dataclass(frozen=True)
class PlantReturnMap:
    """The numerical SLIP stride as a `ReturnMap`: the "oracle" predictor (`plant_return_map`).

    ``model`` is the parameter vector of the compiled stride (`slip.next_apex_kernel`) that the
    compiled dead-beat solve calls; ``torque_law`` that of the torques it is given.
    """

    params: SlipParams
    torque_law: TorqueLaw = "constant"
    model: Vector = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "model", slip.model_vector(self.params, self.torque_law))

    def __call__(self, height: float, speed: float, angle: float, r_td: float, r_lo: float,
                 torque: float = 0.0) -> MapOutput:
        command = Command(angle, r_td, r_lo, torque, self.torque_law)
        result = slip.simulate_stride(Apex(height, speed), command, self.params)
        if result.next_apex is None:
            return math.nan, math.nan, result.failure
        return result.next_apex.height, result.next_apex.speed, None


def plant_return_map(params: SlipParams, torque_law: TorqueLaw = "constant") -> PlantReturnMap:
    """The numerical SLIP stride as a `ReturnMap`: the "oracle" predictor.

    Parameters
    ----------
    params : SlipParams
        The plant's parameters.
    torque_law : {"constant", "proportional"}
        The torque law of the commands it predicts.

    Returns
    -------
    PlantReturnMap
        ``f(height [m], speed [m/s], angle [rad], r_td [m], r_lo [m], torque [N m] = 0) ->
        (height, speed, failure)`` (a nonzero torque runs the SLIP-T plant), exact to the
        plant's integration accuracy (~1e-10).

    References
    ----------
    Uyanik, Saranli & Morgul, ICRA 2011 (the exact SLIP model as the predictor); physics.md B.
    """
    return PlantReturnMap(params, torque_law)


def _compiled(return_map: ReturnMap) -> tuple[int, Vector, TorqueLaw]:
    """(kind, model vector, torque law) of a predictor the compiled solve can evaluate."""
    if isinstance(return_map, ApproximateMap):
        return _APPROXIMATE, return_map.model, return_map.torque_law
    if isinstance(return_map, PlantReturnMap):
        return _PLANT, return_map.model, return_map.torque_law
    raise InvalidParameterError(f"the dead-beat solve inverts an ApproximateMap or a "
                                f"plant_return_map, got {type(return_map).__name__}")
