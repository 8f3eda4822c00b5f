"""The controllable region: targets X* a bounded dead-beat command can reach (physics.md E).

A target is controllable when, starting from the apex X_n = X* itself, the dead-beat solver
finds a command within the bounds whose predicted next apex is X* (residual <= 1e-8 by
default). The region is computed on a grid of targets; each solve is warm-started from its
neighbour's command. Any `ReturnMap` can be used: the approximate map (what the controller
can do) or the numerical plant (where fixed points exist).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from pronk_ros.core.approximate_map import ReturnMap
from pronk_ros.core.deadbeat import (
    CommandBounds,
    Mode,
    SolverOptions,
    deadbeat_command,
)
from pronk_ros.core.errors import InfeasibleTargetError
from pronk_ros.core.states import Apex, Command

#: The seed's Table 2 fixed-point region: apex heights [m] and speeds [m/s].
TABLE2_HEIGHTS = (0.185, 0.275)
TABLE2_SPEEDS = (1.3096, 1.9644)


@dataclass(frozen=True)
class ControllableRegion:
    """Dead-beat reachability of a grid of targets (X_n = X*).

    Attributes
    ----------
    heights : ndarray, shape (n,)
        Target apex heights z* [m].
    speeds : ndarray, shape (m,)
        Target apex speeds y_dot* [m/s].
    feasible : ndarray of bool, shape (n, m)
        A bounded dead-beat command exists.
    residual : ndarray, shape (n, m)
        Dead-beat residual ||(f_hat - X*)/X*|| of the best bounded command; inf where no
        bounded command completes a stride or the target is not meaningful.
    angle, r_td, r_lo : ndarray, shape (n, m)
        Best bounded command [rad, m, m]; NaN where ``residual`` is inf.
    """

    heights: npt.NDArray[np.float64]
    speeds: npt.NDArray[np.float64]
    feasible: npt.NDArray[np.bool_]
    residual: npt.NDArray[np.float64]
    angle: npt.NDArray[np.float64]
    r_td: npt.NDArray[np.float64]
    r_lo: npt.NDArray[np.float64]

    @property
    def fraction(self) -> float:
        """Share of the grid's targets that are controllable."""
        return float(self.feasible.mean())

    def count_within(self, heights: tuple[float, float],
                     speeds: tuple[float, float]) -> tuple[int, int]:
        """(controllable, total) grid targets inside a height x speed box (bounds included)."""
        eps = 1e-12
        rows = (self.heights >= heights[0] - eps) & (self.heights <= heights[1] + eps)
        cols = (self.speeds >= speeds[0] - eps) & (self.speeds <= speeds[1] + eps)
        inside = self.feasible[np.ix_(rows, cols)]
        return int(inside.sum()), int(inside.size)


def controllable_region(return_map: ReturnMap, heights: npt.ArrayLike, speeds: npt.ArrayLike,
                        *, bounds: CommandBounds | None = None, mode: Mode = "pinned",
                        options: SolverOptions | None = None) -> ControllableRegion:
    """Which targets X* a bounded dead-beat command reaches from X_n = X*.

    Parameters
    ----------
    return_map : ReturnMap
        The predictor to invert (approximate map or plant).
    heights, speeds : array_like, shapes (n,) and (m,)
        Target apex heights [m] and speeds [m/s] of the grid.
    bounds, mode, options
        As for `deadbeat_command`.

    Returns
    -------
    ControllableRegion
        Feasibility, residual and best command on the grid.

    References
    ----------
    Er & Ankarali, Table 2 (the region of fixed points); physics.md section E.
    """
    z = np.asarray(heights, dtype=float).ravel()
    v = np.asarray(speeds, dtype=float).ravel()
    shape = (z.size, v.size)
    feasible = np.zeros(shape, dtype=bool)
    residual = np.full(shape, math.inf)
    commands = np.full((3, *shape), math.nan)
    for i, height in enumerate(z):
        warm: Command | None = None
        for j, speed in enumerate(v):
            try:
                target = Apex(float(height), float(speed))
                solution = deadbeat_command(target, target, return_map, bounds=bounds,
                                            mode=mode, initial=warm, options=options)
            except InfeasibleTargetError:
                warm = None
                continue
            feasible[i, j] = solution.feasible
            residual[i, j] = solution.residual
            if solution.predicted_apex is not None:
                c = solution.command
                commands[:, i, j] = c.angle, c.r_td, c.r_lo
            warm = solution.command if solution.feasible else None
    return ControllableRegion(z, v, feasible, residual, commands[0], commands[1], commands[2])
