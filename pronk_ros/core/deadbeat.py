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

The input set lives in the bounds so that every caller handed a scenario's bounds solves the
scenario's problem. Each solve is a projected Levenberg-Marquardt iteration written for two or
three unknowns, with forward-difference Jacobians, warm-started from the previous stride's
command (or from the best point of a coarse grid over the bounds). The solver inverts any
`ReturnMap`: the approximate analytic map or the numerical plant itself (an "oracle" predictor).

An unreachable target yields the bounded least-squares command flagged ``feasible=False`` with
its residual; no command in the bounds completing a stride yields ``failure`` and an infinite
residual. Invalid targets raise `InfeasibleTargetError`; bad bounds `InvalidParameterError`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from pronk_ros.core.approximate_map import ReturnMap
from pronk_ros.core.errors import InfeasibleTargetError, InvalidParameterError
from pronk_ros.core.parameters import SlipParams
from pronk_ros.core.states import Apex, Command, FailureKind

Mode = Literal["pinned", "regularised"]
MODES: tuple[str, ...] = ("pinned", "regularised")
InputSet = Literal["radial", "torque"]
INPUT_SETS: tuple[str, ...] = ("radial", "torque")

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
        return self.input_set == "torque"

    @property
    def lowest_touchdown_height(self) -> float:
        """The lowest hip height at which a bounded leg can touch down [m]."""
        shortest = self.rest_length if self.torque_inputs else self.r_td_min
        return shortest * math.cos(self.angle_max)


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

    def __post_init__(self) -> None:
        for name in ("tolerance", "feasible_residual", "regularisation", "step"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise InvalidParameterError(f"SolverOptions.{name} must be finite and >= 0, "
                                            f"got {value!r}")
        if self.step <= 0.0 or self.max_iterations < 1:
            raise InvalidParameterError(f"SolverOptions needs step > 0 and max_iterations >= 1, "
                                        f"got {self.step!r}, {self.max_iterations!r}")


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


class _Problem:
    """Residuals of one dead-beat solve in scaled unknowns: theta [rad], then r_td and r_lo
    [l0] (radial input set) or tau [half-width of its bounds] (torque input set)."""

    def __init__(self, return_map: ReturnMap, apex: Apex, target: Apex, bounds: CommandBounds,
                 mode: str, reference: Command | None, mu: float) -> None:
        l0 = bounds.rest_length
        self.f = return_map
        self.z, self.yd = apex.height, apex.speed
        self.zt, self.ydt = target.height, target.speed
        self.l0 = l0
        self.three = mode == "regularised"
        self.torque = bounds.torque_inputs
        self.torque_scale = 0.5 * (bounds.torque_max - bounds.torque_min)
        if self.torque:
            self.lo = [bounds.angle_min, bounds.torque_min / self.torque_scale]
            self.hi = [bounds.angle_max, bounds.torque_max / self.torque_scale]
        else:
            self.lo = [bounds.angle_min, bounds.r_td_min / l0]
            self.hi = [bounds.angle_max, bounds.r_td_max / l0]
        if self.three:
            self.lo.append(bounds.r_lo_min / l0)
            self.hi.append(bounds.r_lo_max / l0)
        self.root_mu = math.sqrt(mu)
        self.ref = [] if reference is None else self.scaled(reference)
        self.evaluations = 0
        self.failure: FailureKind | None = None

    def scaled(self, command: Command) -> list[float]:
        if self.torque:
            x = [command.angle, command.torque / self.torque_scale]
        else:
            x = [command.angle, command.r_td / self.l0, command.r_lo / self.l0]
            x = x if self.three else x[:2]
        return [min(max(v, lo), hi) for v, lo, hi in zip(x, self.lo, self.hi, strict=True)]

    def touch_down_length(self, x: list[float]) -> float:
        """r_td [l0] of the scaled unknowns."""
        return 1.0 if self.torque else x[1]

    def touches_down(self, x: list[float]) -> bool:
        """The analytic feasibility condition z_a > r_td cos(theta), with a small margin."""
        return self.touch_down_length(x) * self.l0 * math.cos(x[0]) < self.z * (1.0 - 1e-9)

    def projected(self, x: list[float]) -> list[float]:
        """x clipped to the box, then r_td shortened (if the box allows) until it touches down;
        with the leg length pinned (torque inputs), the touchdown angle steepened instead."""
        x = [min(max(v, lo), hi) for v, lo, hi in zip(x, self.lo, self.hi, strict=True)]
        if not self.touches_down(x):
            if self.torque:
                x[0] = min(self.hi[0], math.acos(min(1.0, self.z * (1.0 - 2e-9) / self.l0)))
            else:
                x[1] = max(self.lo[1], self.z * (1.0 - 2e-9) / (self.l0 * math.cos(x[0])))
        return x

    def command(self, x: list[float]) -> Command:
        if self.torque:
            return Command(x[0], self.l0, self.l0, x[1] * self.torque_scale)
        r_lo = x[2] * self.l0 if self.three else self.l0
        return Command(angle=x[0], r_td=x[1] * self.l0, r_lo=r_lo)

    def residuals(self, x: list[float]) -> list[float] | None:
        """Relative apex errors (then the regularisation terms); None for a failed stride."""
        self.evaluations += 1
        if self.torque:
            z, yd, failure = self.f(self.z, self.yd, x[0], self.l0, self.l0,
                                    x[1] * self.torque_scale)
        else:
            r_lo = x[2] * self.l0 if self.three else self.l0
            z, yd, failure = self.f(self.z, self.yd, x[0], x[1] * self.l0, r_lo)
        if failure is not None:
            self.failure = failure
            return None
        res = [(z - self.zt) / self.zt, (yd - self.ydt) / self.ydt]
        if self.three:
            m = self.root_mu
            res.extend(m * (v - r) for v, r in zip(x, self.ref, strict=True))
        return res

    def grid_starts(self) -> list[tuple[list[float], list[float]]]:
        """Completed strides on a coarse grid over the bounds, lowest cost first."""
        starts = []
        lo, hi = self.lo, self.hi
        for i in range(_GRID_ANGLES):
            angle = lo[0] + (hi[0] - lo[0]) * (i + 0.5) / _GRID_ANGLES
            for j in range(_GRID_LENGTHS):
                length = lo[1] + (hi[1] - lo[1]) * (j + 0.5) / _GRID_LENGTHS
                x = [angle, length] + ([1.0] if self.three else [])
                res = self.residuals(x)
                if res is not None:
                    starts.append((_sq(res), x, res))
        starts.sort(key=lambda start: start[0])
        return [(x, res) for _, x, res in starts]


def _sq(v: list[float]) -> float:
    total = 0.0
    for a in v:
        total += a * a
    return total


def _cholesky_solve(a: list[list[float]], b: list[float]) -> list[float] | None:
    """Solve a x = b for a small symmetric positive-definite a; None if it is not."""
    n = len(b)
    low = [[0.0] * n for _ in range(n)]
    for i in range(n):
        for j in range(i + 1):
            acc = a[i][j]
            for k in range(j):
                acc -= low[i][k] * low[j][k]
            if i == j:
                if acc <= 0.0:
                    return None
                low[i][i] = math.sqrt(acc)
            else:
                low[i][j] = acc / low[j][j]
    y = [0.0] * n
    for i in range(n):
        acc = b[i]
        for k in range(i):
            acc -= low[i][k] * y[k]
        y[i] = acc / low[i][i]
    for i in range(n - 1, -1, -1):
        acc = y[i]
        for k in range(i + 1, n):
            acc -= low[k][i] * y[k]
        y[i] = acc / low[i][i]
    return y


def _jacobian(problem: _Problem, x: list[float], res: list[float],
              step: float) -> list[list[float]]:
    """Forward-difference rows d res_k / d x (m x n), stepping away from the nearer bound."""
    jac = [[0.0] * len(x) for _ in res]
    for i in range(len(x)):
        xp = list(x)
        xp[i] += step
        h = step if xp[i] <= problem.hi[i] and problem.touches_down(xp) else -step
        xp[i] = x[i] + h
        rp = problem.residuals(xp)
        if rp is None:
            h = -h
            xp[i] = x[i] + h
            rp = problem.residuals(xp)
        if rp is not None:
            for k in range(len(res)):
                jac[k][i] = (rp[k] - res[k]) / h
    return jac


def _levenberg_marquardt(problem: _Problem, x: list[float], res: list[float],
                         options: SolverOptions) -> tuple[list[float], list[float], int]:
    """Projected LM with Marquardt scaling from a completed stride; returns (x, res, iters).

    Steps are projected onto the box and the touchdown condition, so a best effort that lies
    on the edge of the strides that touch down is approached along that edge.

    The forward-difference Jacobian is carried along by Broyden rank-one updates and refreshed
    only when a step fails or stalls, which roughly halves the map evaluations.
    """
    lo, hi = problem.lo, problem.hi
    n = len(x)
    cost = _sq(res)
    damping = 1e-4
    tol2 = options.tolerance**2
    jac = _jacobian(problem, x, res, options.step)
    fresh = True
    iterations = 0
    while iterations < options.max_iterations:
        if not problem.three and cost <= tol2:
            break
        grad = [0.0] * n
        normal = [[0.0] * n for _ in range(n)]
        for row, r in zip(jac, res, strict=True):
            for i in range(n):
                grad[i] += row[i] * r
                for j in range(i + 1):
                    normal[i][j] += row[i] * row[j]
        free = [i for i in range(n)
                if not ((x[i] <= lo[i] and grad[i] > 0.0) or (x[i] >= hi[i] and grad[i] < 0.0))]
        trial: list[float] | None = None
        if free and max(abs(grad[i]) for i in free) > 1e-300:
            iterations += 1
            while damping < 1e12:
                a = [[normal[i][j] if j < i else normal[j][i] for j in free] for i in free]
                for k, i in enumerate(free):
                    a[k][k] += damping * (normal[i][i] + 1e-12)
                delta = _cholesky_solve(a, [-grad[i] for i in free])
                if delta is not None:
                    trial = list(x)
                    for i, d in zip(free, delta, strict=True):
                        trial[i] += d
                    trial = problem.projected(trial)
                    trial_res = None if trial == x else problem.residuals(trial)
                    if trial_res is not None and _sq(trial_res) < cost:
                        damping = max(0.1 * damping, 1e-15)
                        break
                    trial = None
                    if not fresh:
                        break
                damping *= 10.0
        if trial is None:
            if fresh:
                break
            jac = _jacobian(problem, x, res, options.step)
            fresh = True
            continue
        trial_cost = _sq(trial_res)
        step = [t - v for t, v in zip(trial, x, strict=True)]
        step_sq = _sq(step)
        for row, new, old in zip(jac, trial_res, res, strict=True):
            miss = new - old
            for i in range(n):
                miss -= row[i] * step[i]
            miss /= step_sq
            for i in range(n):
                row[i] += miss * step[i]
        # A best effort on a failure edge creeps; stop it sooner than the regularised descent,
        # which the minimum-norm polish finishes.
        stalled = cost - trial_cost <= (1e-10 if problem.three else 1e-6) * cost
        was_fresh, fresh = fresh, False
        x, res, cost = trial, trial_res, trial_cost
        if stalled:
            if was_fresh or problem.three:
                break
            jac = _jacobian(problem, x, res, options.step)
            fresh = True
    if problem.three:
        x, res, extra = _polished(problem, x, res, jac[:2], options)
        iterations += extra
    return x, res, iterations


def _polished(problem: _Problem, x: list[float], res: list[float], jac: list[list[float]],
              options: SolverOptions) -> tuple[list[float], list[float], int]:
    """Minimum-norm Newton steps delta = J^T (J J^T)^-1 (-r) from x onto f_hat = X*.

    The regularised optimum misses X* by O(mu); these steps close the gap while moving u as
    little as possible. They keep the (2 x n) Jacobian ``jac`` of the apex errors from the LM
    iteration (chord method): x moves by O(mu) only.
    """
    iterations = 0
    while iterations < options.max_iterations and _norm(res) > options.tolerance:
        gram = [[sum(a * b for a, b in zip(jac[i], jac[j], strict=True)) for j in range(2)]
                for i in range(2)]
        y = _cholesky_solve(gram, [-res[0], -res[1]])
        if y is None:
            break
        iterations += 1
        trial = problem.projected([v + y[0] * j0 + y[1] * j1
                                   for v, j0, j1 in zip(x, jac[0], jac[1], strict=True)])
        trial_res = problem.residuals(trial)
        if trial_res is None or _norm(trial_res) >= _norm(res):
            break
        x, res = trial, trial_res
    return x, res, iterations


def _refined(problem: _Problem, x: list[float], res: list[float] | None,
             options: SolverOptions) -> tuple[list[float], list[float], int] | None:
    """LM from x (res: its residuals, if known); None if x itself fails."""
    if res is None:
        res = problem.residuals(x)
        if res is None:
            return None
    return _levenberg_marquardt(problem, x, res, options)


def _norm(res: list[float]) -> float:
    """The dead-beat residual: the norm of the relative apex errors only."""
    return math.hypot(res[0], res[1])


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
    bounds = bounds or CommandBounds()
    options = options or SolverOptions()
    if mode not in MODES:
        raise InvalidParameterError(f"mode must be one of {MODES}, got {mode!r}")
    if mode == "regularised" and bounds.torque_inputs:
        raise InvalidParameterError("the torque input set solves (theta_td, tau) exactly; "
                                    "use mode 'pinned'")
    if target.speed <= 0.0:
        raise InfeasibleTargetError(f"target speed must be > 0 m/s (forward pronking), "
                                    f"got {target.speed!r}")
    if target.height <= bounds.lowest_touchdown_height:
        raise InfeasibleTargetError(f"target height {target.height!r} m is at or below the "
                                    f"lowest touchdown height {bounds.lowest_touchdown_height:.4g}"
                                    f" m: no stride could start from it")
    iterations = evaluations = 0
    if mode == "regularised" and reference is None and initial is None:
        pinned = deadbeat_command(apex, target, return_map, bounds=bounds, options=options)
        initial, iterations, evaluations = pinned.command, pinned.iterations, pinned.evaluations
    problem = _Problem(return_map, apex, target, bounds, mode, reference or initial,
                       options.regularisation)
    problem.evaluations = evaluations
    best = None if initial is None else _refined(problem, problem.scaled(initial), None,
                                                 options)
    iterations += 0 if best is None else best[2]
    if best is None or _norm(best[1]) > options.feasible_residual:
        # The map can have separate basins: refine the best grid points until one converges.
        for x, res in problem.grid_starts()[:_GRID_REFINED]:
            candidate = _levenberg_marquardt(problem, x, res, options)
            iterations += candidate[2]
            if best is None or _norm(candidate[1]) < _norm(best[1]):
                best = candidate
            if _norm(best[1]) <= options.feasible_residual:
                break
    if best is None:
        fallback = initial or problem.command(
            problem.scaled(Command(bounds.angle_min, bounds.r_td_max, bounds.rest_length)))
        return DeadbeatSolution(fallback, None, False, math.inf, iterations,
                                problem.evaluations, problem.failure)
    x, res, _ = best
    residual = _norm(res)
    predicted = Apex(height=target.height * (1.0 + res[0]), speed=target.speed * (1.0 + res[1]))
    return DeadbeatSolution(problem.command(x), predicted, residual <= options.feasible_residual,
                            residual, iterations, problem.evaluations)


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


def plant_return_map(params: SlipParams) -> ReturnMap:
    """The numerical SLIP stride as a `ReturnMap`: the "oracle" predictor.

    Parameters
    ----------
    params : SlipParams
        The plant's parameters.

    Returns
    -------
    ReturnMap
        ``f(height [m], speed [m/s], angle [rad], r_td [m], r_lo [m], torque [N m] = 0) ->
        (height, speed, failure)`` (a nonzero torque runs the SLIP-T plant), exact to the
        plant's integration accuracy (~1e-10), about three times the cost of the V3 map per
        call.

    References
    ----------
    Uyanik, Saranli & Morgul, ICRA 2011 (the exact SLIP model as the predictor); physics.md B.
    """
    from pronk_ros.core.slip import simulate_stride

    def stride(height: float, speed: float, angle: float, r_td: float, r_lo: float,
               torque: float = 0.0) -> tuple[float, float, FailureKind | None]:
        result = simulate_stride(Apex(height, speed), Command(angle, r_td, r_lo, torque),
                                 params)
        if result.next_apex is None:
            return math.nan, math.nan, result.failure
        return result.next_apex.height, result.next_apex.speed, None

    return stride
