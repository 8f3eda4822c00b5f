"""The closed-loop return map G and its numerical linearisation (physics.md F, "Stability").

One stride of the closed loop maps the augmented apex state xi_n to xi_{n+1}: the dead-beat
command is solved on the map with k_hat_n, the plant runs it from X_n, and the adapter turns the
prediction error into k_hat_{n+1}. The state is

* SLIP plant: xi = (z, y_dot, k_hat) adaptive, (z, y_dot) non-adaptive, and
  (z, y_dot, k_hat, beta_hat) with the two-parameter law ``"mit2"`` (the output bias);
* Slimpod plant: pitch alpha and pitch rate alpha_dot at apex appended.

G is `pronk_ros.core.exchange.closed_loop_step`, the stride `run_closed_loop` takes too, so
iterating G reproduces the runner's records exactly. A fixed point
xi* = G(xi*) is found by iterating G and polishing by Newton on G(xi) - xi (which also finds
fixed points the loop does not converge to), and the Jacobian dG/dxi(xi*) by central
differences; the loop is locally exponentially stable when max |eig| < 1.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import astuple, dataclass, field, replace

import numpy as np
import numpy.typing as npt

from pronk_ros.core.closed_loop import ClosedLoopRun, plant_stride
from pronk_ros.core.deadbeat import DeadbeatSolution
from pronk_ros.core.errors import InvalidParameterError, InvalidStateError
from pronk_ros.core.exchange import AdapterStep, ApexSample, ControllerStep, closed_loop_step
from pronk_ros.core.scenario import Scenario
from pronk_ros.core.states import Apex, Command, StrideResult
from pronk_ros.core.stiffness_adapter import StiffnessUpdate

Vector = npt.NDArray[np.float64]

#: Largest Newton step of the fixed-point polish, in units of each coordinate's scale.
MAX_NEWTON_STEP = 0.05


@dataclass(frozen=True)
class ClosedLoopStep:
    """One evaluation of G: the command, the plant's stride and the adaptation step."""

    state: Vector
    next_state: Vector
    solution: DeadbeatSolution
    result: StrideResult
    update: StiffnessUpdate | None


@dataclass(frozen=True)
class ClosedLoopMap:
    """The closed-loop return map G(xi) of a scenario (SI units; module docstring).

    Attributes
    ----------
    scenario : Scenario
        Plant, map miscalibration, target and adapter settings.
    adaptive : bool
        Whether k_hat is a state (adaptive loop) or held at the map's stiffness.
    stride : int
        The plant runs with its parameters of this stride (plant changes applied).
    """

    scenario: Scenario
    adaptive: bool = True
    stride: int = 0
    _controller: ControllerStep = field(init=False, repr=False, compare=False)
    _adapter: AdapterStep | None = field(init=False, repr=False, compare=False)
    #: Plant strides by their exact (stride, apex, command), kept once `with_gain` shares them.
    _strides: dict[tuple[object, ...], StrideResult] | None = field(
        default=None, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_controller", ControllerStep(self.scenario))
        object.__setattr__(self, "_adapter",
                           AdapterStep.of(self.scenario) if self.adaptive else None)

    def with_gain(self, gain: float) -> ClosedLoopMap:
        """This loop with the adapter's gain replaced. The gain enters only the adaptation
        step, so from here on both loops share their plant strides: one from the same apex
        with the same command is not run again."""
        if self._strides is None:
            object.__setattr__(self, "_strides", {})
        scenario = self.scenario.with_changes(adapter=replace(self.scenario.adapter, gain=gain))
        other = ClosedLoopMap(scenario, self.adaptive, self.stride)
        object.__setattr__(other, "_strides", self._strides)
        return other

    @property
    def coordinates(self) -> tuple[str, ...]:
        """Names of the state coordinates, in order."""
        names: tuple[str, ...] = ("height", "speed")
        if self.adaptive:
            names += ("stiffness",)
            if self.scenario.adapter.law == "mit2":
                names += ("output_bias",)
        return names + (("pitch", "pitch_rate") if self.scenario.plant == "slimpod" else ())

    @property
    def reference_stiffness(self) -> float:
        """The map's initial stiffness k_hat_0 [N/m] (the adapter's band reference)."""
        return self._controller.initial_stiffness

    @property
    def scales(self) -> Vector:
        """Typical magnitude of each coordinate: z*, y_dot*, k_hat_0, 1 (the bias is a
        fraction of X*), 1 rad, 1 rad per T."""
        template = self.scenario.map_params()
        per_time = math.sqrt(template.gravity / template.rest_length)
        units = {"height": self.scenario.target_height, "speed": self.scenario.target_speed,
                 "stiffness": self.reference_stiffness, "output_bias": 1.0, "pitch": 1.0,
                 "pitch_rate": per_time}
        return np.array([units[name] for name in self.coordinates])

    def state(self, apex: Apex, stiffness: float | None = None,
              output_bias: float | None = None) -> Vector:
        """xi for an apex, a map stiffness [N/m] and output bias (defaults k_hat_0, beta_0)."""
        k = self.reference_stiffness if stiffness is None else stiffness
        beta = self._controller.initial_output_bias if output_bias is None else output_bias
        values = {"height": apex.height, "speed": apex.speed, "stiffness": k,
                  "output_bias": beta, "pitch": apex.pitch, "pitch_rate": apex.pitch_rate}
        return np.array([values[name] for name in self.coordinates])

    def apex(self, state: Vector) -> Apex:
        """The apex part of xi."""
        values = dict(zip(self.coordinates, state.tolist(), strict=True))
        return Apex(values["height"], values["speed"], values.get("pitch", 0.0),
                    values.get("pitch_rate", 0.0))

    def stiffness(self, state: Vector) -> float:
        """k_hat of xi [N/m] (the fixed map stiffness of a non-adaptive loop)."""
        if self.adaptive:
            return float(state[self.coordinates.index("stiffness")])
        return self.reference_stiffness

    def output_bias(self, state: Vector) -> float:
        """beta_hat of xi [fraction of X*] (the scenario's unless the law adapts it)."""
        if "output_bias" in self.coordinates:
            return float(state[self.coordinates.index("output_bias")])
        return self._controller.initial_output_bias

    def step(self, state: Vector, warm: Command | None = None) -> ClosedLoopStep:
        """Evaluate G once, warm-starting the dead-beat solve from ``warm``.

        Raises
        ------
        InvalidStateError
            The plant's stride fails from this state (the robot falls).
        """
        apex, k_hat, beta_hat = self.apex(state), self.stiffness(state), self.output_bias(state)

        def plant(apex: Apex, command: Command, stride: int) -> StrideResult:
            if self._strides is None:
                return plant_stride(self.scenario, apex, command, stride)
            key = _exact_key(stride, *astuple(apex), *astuple(command))
            if key not in self._strides:
                self._strides[key] = plant_stride(self.scenario, apex, command, stride)
            return self._strides[key]

        step = closed_loop_step(self._controller, self._adapter, plant,
                                ApexSample(self.stride, apex), k_hat, warm, beta_hat)
        result = step.result
        if result.next_apex is None:
            assert result.failure is not None
            raise InvalidStateError(f"the closed loop falls ({result.failure.value}) from "
                                    f"{dict(zip(self.coordinates, state.tolist(), strict=True))}")
        update = None if step.estimate is None else step.estimate.update
        next_k = k_hat if update is None else update.stiffness
        next_beta = beta_hat if update is None else update.output_bias
        return ClosedLoopStep(state, self.state(result.next_apex, next_k, next_beta),
                              step.answer.solution, result, update)

    def __call__(self, state: Vector, warm: Command | None = None) -> Vector:
        return self.step(state, warm).next_state


@dataclass(frozen=True)
class FixedPoint:
    """A fixed point xi* = G(xi*) of the closed loop.

    Attributes
    ----------
    state : ndarray
        xi* in the map's coordinates (SI).
    coordinates : tuple of str
        Names of the coordinates.
    residual : float
        max_i |G(xi*) - xi*|_i / scale_i [-].
    iterations : int
        Strides of plain iteration before the Newton polish.
    attracting : bool
        Plain iteration converged to it (no Newton step was needed to get within tolerance).
    command : Command
        The dead-beat command at xi*.
    """

    state: Vector
    coordinates: tuple[str, ...]
    residual: float
    iterations: int
    attracting: bool
    command: Command

    def value(self, name: str) -> float:
        """One coordinate of xi* by name (SI)."""
        return float(self.state[self.coordinates.index(name)])


@dataclass(frozen=True)
class Stability:
    """The linearised closed loop at a fixed point.

    Attributes
    ----------
    fixed_point : FixedPoint
        xi*.
    jacobian : ndarray, shape (n, n)
        dG/dxi at xi* in scaled coordinates xi_i / scale_i (same eigenvalues as in SI).
    eigenvalues : ndarray of complex, shape (n,)
        Eigenvalues of the Jacobian, by decreasing magnitude.
    """

    fixed_point: FixedPoint
    jacobian: Vector
    eigenvalues: npt.NDArray[np.complex128]

    @property
    def spectral_radius(self) -> float:
        """|lambda|_max [-]."""
        return float(np.abs(self.eigenvalues).max())

    @property
    def stable(self) -> bool:
        return self.spectral_radius < 1.0


def closed_loop_fixed_point(loop: ClosedLoopMap, start: Vector | None = None, *,
                            iterations: int = 400, tolerance: float = 1e-10,
                            newton_steps: int = 8, relative_step: float = 1e-6,
                            warm: Command | None = None,
                            run: ClosedLoopRun | None = None) -> FixedPoint:
    """Find xi* = G(xi*) by iterating G, then polishing with Newton on G(xi) - xi.

    Parameters
    ----------
    loop : ClosedLoopMap
        The closed-loop return map.
    start : ndarray, optional
        Initial xi (default: the scenario's initial apex with k_hat_0).
    iterations : int
        Maximum strides of plain iteration (at least 1); it stops early once a stride moves xi
        by less than ``tolerance`` (scaled). With 1, only Newton steps follow, which keeps an
        unstable fixed point.
    tolerance : float
        Scaled residual max_i |G(xi) - xi|_i / scale_i accepted as a fixed point.
    newton_steps : int
        Maximum Newton steps with the central-difference Jacobian (step ``relative_step``).
    relative_step : float
        Finite-difference step as a fraction of each coordinate's scale.
    warm : Command, optional
        Warm start of the first dead-beat solve.
    run : ClosedLoopRun, optional
        A `run_closed_loop` run of the same loop from ``start`` (no ``warm``): iterating G
        reproduces its strides exactly, so they are taken from it rather than rerun (all but
        the last, and only while the plant keeps its parameters of ``loop.stride``).

    Returns
    -------
    FixedPoint
        The fixed point; ``attracting`` tells whether iteration alone reached it.

    Raises
    ------
    InvalidStateError
        The loop falls before a fixed point is found, or Newton does not reach ``tolerance``.

    References
    ----------
    Er & Ankarali, "Stability Analysis" (fixed points of the Poincare map, Fig. "fixed_pts");
    physics.md F, "Stability analysis", step 3.
    """
    if iterations < 1 or newton_steps < 0:
        raise InvalidParameterError(f"need iterations >= 1 and newton_steps >= 0, got "
                                    f"{iterations!r}, {newton_steps!r}")
    scales = loop.scales
    state = loop.state(loop.scenario.initial) if start is None else np.asarray(start, float)
    shared = iter(()) if run is None else _run_steps(loop, run, state, warm)
    step = next(shared, None) or loop.step(state, warm)
    count = 1
    while _scaled_residual(step, scales) > tolerance and count < iterations:
        step = next(shared, None) or loop.step(step.next_state, step.solution.command)
        count += 1
    attracting = _scaled_residual(step, scales) <= tolerance
    for _ in range(newton_steps):
        if _scaled_residual(step, scales) <= tolerance:
            break
        jac = _scaled_jacobian(loop, step.state, step.solution.command, relative_step)
        offset = (step.next_state - step.state) / scales
        try:
            delta = np.linalg.solve(jac - np.eye(len(scales)), -offset)
        except np.linalg.LinAlgError:
            break
        # Newton is local: a step beyond a few % of the state's scale leaves the region where
        # the linearisation means anything (and can reach absurd states), so cap it.
        size = float(np.max(np.abs(delta)))
        if not size > 0.0:
            break
        delta *= min(1.0, MAX_NEWTON_STEP / size)
        step = loop.step(step.state + delta * scales, step.solution.command)
    residual = _scaled_residual(step, scales)
    if residual > tolerance:
        raise InvalidStateError(f"no fixed point: the scaled residual |G(xi) - xi| stays at "
                                f"{residual:.2e} > {tolerance:.0e} after {count} strides and "
                                f"{newton_steps} Newton steps")
    return FixedPoint(step.state, loop.coordinates, residual, count, attracting,
                      step.solution.command)


def closed_loop_stability(loop: ClosedLoopMap, fixed_point: FixedPoint | None = None, *,
                          relative_step: float = 1e-6, tolerance: float = 1e-10,
                          run: ClosedLoopRun | None = None) -> Stability:
    """The eigenvalues of the numerically linearised closed-loop return map at its fixed point.

    Parameters
    ----------
    loop : ClosedLoopMap
        The closed-loop return map G.
    fixed_point : FixedPoint, optional
        Where to linearise (default: `closed_loop_fixed_point(loop)`). A fixed point of another
        gain of the same loop is one here too (the MIT rule's rest point does not depend on
        gamma); it is polished by Newton steps only, so an unstable one is kept.
    relative_step : float
        Central-difference step h as a fraction of each coordinate's scale (physics.md F: 1e-6).
    tolerance : float
        Scaled residual accepted as a fixed point (`closed_loop_fixed_point`).
    run : ClosedLoopRun, optional
        A run of the loop from the scenario's initial apex whose strides the search for the
        default fixed point reuses (`closed_loop_fixed_point`).

    Returns
    -------
    Stability
        Jacobian (scaled coordinates), eigenvalues, |lambda|_max.

    References
    ----------
    Er & Ankarali, "Stability Analysis", eq. (jacob) and Figs. "eigval", "eigval_stiffness";
    physics.md F, "Stability analysis", steps 4-5.
    """
    if relative_step <= 0.0 or not math.isfinite(relative_step):
        raise InvalidParameterError(f"relative_step must be finite and > 0, "
                                    f"got {relative_step!r}")
    if fixed_point is None:
        fixed_point = closed_loop_fixed_point(loop, relative_step=relative_step,
                                              tolerance=tolerance, run=run)
    elif run is not None:
        raise InvalidParameterError("a run is shared only with the search for a fixed point")
    elif fixed_point.coordinates != loop.coordinates:
        raise InvalidParameterError(f"the fixed point's coordinates {fixed_point.coordinates} "
                                    f"are not the loop's {loop.coordinates}")
    else:
        fixed_point = closed_loop_fixed_point(loop, fixed_point.state, iterations=1,
                                              tolerance=tolerance, relative_step=relative_step,
                                              warm=fixed_point.command)
    jac = _scaled_jacobian(loop, fixed_point.state, fixed_point.command, relative_step)
    eigenvalues = np.linalg.eigvals(jac)
    order = np.argsort(-np.abs(eigenvalues), kind="stable")
    return Stability(fixed_point, jac, eigenvalues[order].astype(np.complex128))


def _run_steps(loop: ClosedLoopMap, run: ClosedLoopRun, start: Vector,
               warm: Command | None) -> Iterator[ClosedLoopStep]:
    """The strides of ``run`` as the evaluations of G that iterating it from ``start`` makes:
    all but the last (whose k_hat_{n+1} no record holds), up to the first whose plant
    parameters are not those of ``loop.stride``."""
    scenario = loop.scenario
    if run.adaptive != loop.adaptive or (
            run.scenario is not scenario
            and run.scenario.with_changes(strides=scenario.strides) != scenario):
        raise InvalidParameterError("the run is not of this closed loop (scenario or adaptation "
                                    "differ)")
    records = run.records
    state = (loop.state(records[0].apex, records[0].stiffness, records[0].output_bias)
             if records else None)
    if warm is not None or state is None or not np.array_equal(state, start):
        raise InvalidParameterError("the run does not start where the iteration starts (its "
                                    "initial apex and parameters, no warm start)")
    # The plant's parameters depend on the stride only through the plant changes' factors.
    factors = [change.factor(loop.stride) for change in scenario.plant_changes]
    for record, following in zip(records, records[1:], strict=False):
        if [change.factor(record.stride) for change in scenario.plant_changes] != factors:
            return
        next_state = loop.state(following.apex, following.stiffness, following.output_bias)
        yield ClosedLoopStep(state, next_state, record.solution, record.result, following.update)
        state = next_state


def _exact_key(*values: object) -> tuple[object, ...]:
    """The values with every float by its bits (-0.0 is not 0.0 here)."""
    return tuple(v.hex() if isinstance(v, float) else v for v in values)


def _scaled_residual(step: ClosedLoopStep, scales: Vector) -> float:
    return float(np.max(np.abs(step.next_state - step.state) / scales))


def _scaled_jacobian(loop: ClosedLoopMap, state: Vector, warm: Command,
                     relative_step: float) -> Vector:
    """dG/dxi in coordinates xi / scale by central differences, every solve warm-started at
    the same command so that the differences see no change of solver path."""
    scales = loop.scales
    n = len(scales)
    jac = np.empty((n, n))
    for i in range(n):
        delta = np.zeros(n)
        delta[i] = relative_step * scales[i]
        up = loop(state + delta, warm)
        down = loop(state - delta, warm)
        jac[:, i] = (up - down) / (2.0 * relative_step * scales)
    return jac


@dataclass(frozen=True)
class AdaptationLinearisation:
    """The adaptive loop's Jacobian derived from the law, at a fixed point (scaled coordinates).

    With the dead-beat solve feasible, X_hat_{n+1} = X*, so the error is e = X_{n+1} - X* and
    the parameter update p_{n+1} = p_n + K(xi) e(xi) linearises to
    dp_{n+1}/dxi = [0 I] + K dE/dxi + (dK/dxi) e. At a fixed point where e = 0 (the
    two-parameter law's rest point) the last term vanishes and

        J = [[dX_{n+1}/dxi], [[0 I] + K dE/dxi]] ,   K = gamma C^T / (eps + tr C^T C) ,

    C being the sensitivity d X_hat / d p in scaled coordinates (rows z/z*, ydot/ydot*,
    columns the adapted parameters over their scales) and E the (z, ydot) rows of
    dX_{n+1}/dxi. At the one-parameter rest point e is orthogonal to C, not zero, so the
    formula omits (dK/dxi) e there. For an ideal map (dX_{n+1}/dX = 0 by dead-beat and
    dX_{n+1}/dp = -C) the parameter block is I - K C, with eigenvalues 1 - gamma mu_i,
    mu_i = eig(C^T C) / tr(C^T C): 1 - gamma for one parameter, and for two
    mu_1 + mu_2 = 1, so both lie in (1 - gamma, 1) and the slow one is 1 - gamma mu_min.

    Attributes
    ----------
    jacobian : ndarray, shape (n, n)
        J assembled from the apex rows of G (central differences) and K.
    gain_matrix : ndarray, shape (parameters, 2)
        K.
    sensitivity : ndarray, shape (2, parameters)
        C.
    ideal_eigenvalues : ndarray
        1 - gamma mu_i, by decreasing magnitude.
    """

    jacobian: Vector
    gain_matrix: Vector
    sensitivity: Vector
    ideal_eigenvalues: Vector


def derived_linearisation(loop: ClosedLoopMap, fixed_point: FixedPoint, *,
                          relative_step: float = 1e-6) -> AdaptationLinearisation:
    """The law's linearisation of an adaptive MIT-rule loop (``"mit"`` or ``"mit2"``) at
    ``fixed_point`` (`AdaptationLinearisation`); only the apex rows of G are differenced.

    References
    ----------
    physics.md F ("|lambda|max ~ |1 - gamma|" for one parameter); docs/
    two_parameter_adaptation.md (two).
    """
    settings = loop.scenario.adapter
    if not loop.adaptive or settings.law not in ("mit", "mit2"):
        raise InvalidParameterError(f"the derivation is for an adaptive loop with an MIT-rule "
                                    f"law, got adaptive={loop.adaptive}, law {settings.law!r}")
    names = loop.coordinates
    adapted = [i for i, name in enumerate(names) if name in ("stiffness", "output_bias")]
    apex_rows = [i for i in range(len(names)) if i not in adapted]
    state, scales = fixed_point.state, loop.scales
    sensitivity = loop._controller.sensitivity(loop.apex(state), fixed_point.command,
                                               loop.stiffness(state), loop.output_bias(state))
    if sensitivity is None:
        raise InvalidStateError("the map gives no sensitivity at the fixed point")
    target = loop.scenario.target
    c = np.array([[sensitivity.height[j] * scales[i] / target.height for j, i in
                   enumerate(adapted)],
                  [sensitivity.speed[j] * scales[i] / target.speed for j, i in
                   enumerate(adapted)]])
    k = settings.gain * c.T / (settings.epsilon + float(np.sum(c**2)))
    full = _scaled_jacobian(loop, state, fixed_point.command, relative_step)
    jac = np.zeros_like(full)
    jac[apex_rows] = full[apex_rows]
    jac[np.ix_(adapted, adapted)] = np.eye(len(adapted))
    jac[adapted] += k @ full[[names.index("height"), names.index("speed")]]
    mu = np.linalg.eigvalsh(c.T @ c) / float(np.sum(c**2))
    ideal = 1.0 - settings.gain * mu
    return AdaptationLinearisation(jac, k, c, ideal[np.argsort(-np.abs(ideal))])
