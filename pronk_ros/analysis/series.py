"""Per-stride arrays of a closed-loop run: what the figures and the report are drawn from.

A `StrideSeries` has one row per apex X_0 .. X_N. Row n also describes stride n, which starts
at that apex: the map stiffness k_hat_n the command was solved with, the map's prediction of
X_{n+1}, whether the command was dead-beat, and the stride's failure. The last row of a run
that completed is the apex its final stride reached; it has no stride of its own and carries
NaN, False and "" there. The series can be built from a `ClosedLoopRun` or from the same
columns recorded elsewhere (e.g. a bag), and written to and read from CSV.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from pronk_ros.core.closed_loop import ClosedLoopRun
from pronk_ros.core.dimensionless import Scales, apex_to_dimensionless
from pronk_ros.core.errors import InvalidParameterError
from pronk_ros.core.states import Apex

Array = npt.NDArray[np.float64]

#: Per-row columns in CSV order (SI: m, m/s, rad, rad/s, N/m).
COLUMNS: tuple[str, ...] = ("stride", "height", "speed", "pitch", "pitch_rate", "k_hat",
                            "predicted_height", "predicted_speed", "feasible", "failure",
                            "true_stiffness")


@dataclass(frozen=True)
class StrideSeries:
    """Per-stride arrays of one run (module docstring for the row layout; SI units).

    Attributes
    ----------
    label : str
        Name for legends, e.g. "adaptive".
    adaptive : bool
        Whether k_hat was adapted.
    target : Apex
        Target apex X* (height [m], speed [m/s]).
    scales : Scales
        Units of the dimensionless form (the nominal robot's m, l0, g).
    stride : ndarray of int
        Row index n.
    height, speed, pitch, pitch_rate : ndarray
        Apex X_n [m, m/s, rad, rad/s].
    k_hat : ndarray
        Map stiffness of stride n [N/m].
    predicted_height, predicted_speed : ndarray
        The map's prediction of X_{n+1} [m, m/s]; NaN when it made none.
    feasible : ndarray of bool
        The command of stride n was dead-beat.
    failure : tuple of str
        The failure of stride n ("" when it completed).
    true_stiffness : ndarray
        The plant's template stiffness during stride n [N/m]; NaN when unknown.
    """

    label: str
    adaptive: bool
    target: Apex
    scales: Scales
    stride: npt.NDArray[np.int64]
    height: Array
    speed: Array
    pitch: Array
    pitch_rate: Array
    k_hat: Array
    predicted_height: Array
    predicted_speed: Array
    feasible: npt.NDArray[np.bool_]
    failure: tuple[str, ...]
    true_stiffness: Array

    def __post_init__(self) -> None:
        lengths = {name: len(getattr(self, name)) for name in COLUMNS}
        if len(set(lengths.values())) != 1:
            raise InvalidParameterError(f"StrideSeries columns differ in length: {lengths}")

    def __len__(self) -> int:
        return len(self.stride)

    @classmethod
    def from_run(cls, run: ClosedLoopRun, label: str | None = None) -> StrideSeries:
        """The series of a closed-loop run (label default: "adaptive"/"non-adaptive")."""
        scenario = run.scenario
        rows = []
        for record in run.records:
            predicted = record.solution.predicted_apex
            failure = record.result.failure
            rows.append((record.stride, record.apex, record.stiffness,
                         math.nan if predicted is None else predicted.height,
                         math.nan if predicted is None else predicted.speed,
                         record.solution.feasible, "" if failure is None else failure.value))
        if run.failure is None and run.records:
            rows.append((len(run.records), run.apexes[-1], math.nan, math.nan, math.nan,
                         False, ""))
        apexes = [row[1] for row in rows]
        return cls(label or ("adaptive" if run.adaptive else "non-adaptive"), run.adaptive,
                   scenario.target, Scales.of(scenario.slimpod_params().template()),
                   np.array([row[0] for row in rows], dtype=np.int64),
                   np.array([a.height for a in apexes]), np.array([a.speed for a in apexes]),
                   np.array([a.pitch for a in apexes]),
                   np.array([a.pitch_rate for a in apexes]),
                   np.array([row[2] for row in rows]), np.array([row[3] for row in rows]),
                   np.array([row[4] for row in rows]),
                   np.array([row[5] for row in rows], dtype=bool),
                   tuple(row[6] for row in rows),
                   np.array([scenario.slimpod_params(row[0]).template().stiffness
                             for row in rows]))

    @property
    def fell(self) -> bool:
        return any(self.failure)

    @property
    def prediction_error(self) -> tuple[Array, Array]:
        """e_n = X_{n+1} - X_hat_{n+1} per stride with a next apex [m, m/s] (length rows-1)."""
        return (self.height[1:] - self.predicted_height[:-1],
                self.speed[1:] - self.predicted_speed[:-1])

    def dimensionless_apexes(self) -> tuple[Array, Array]:
        """z / l0 and y_dot / sqrt(g l0) per row (the seed's plotted states)."""
        rows = [apex_to_dimensionless(Apex(z, v), self.scales)
                for z, v in zip(self.height.tolist(), self.speed.tolist(), strict=True)]
        return np.array([a.height for a in rows]), np.array([a.speed for a in rows])

    def dimensionless_target(self) -> Apex:
        """X* in the dimensionless form."""
        return apex_to_dimensionless(self.target, self.scales)

    def relative_stiffness(self) -> tuple[Array, Array]:
        """r_s of the map (k_hat) and of the plant (true template) per row: k l0 / (m g)."""
        return self.k_hat / self.scales.stiffness, self.true_stiffness / self.scales.stiffness

    def write_csv(self, path: str | Path) -> Path:
        """Write the rows to CSV with a header; the metadata goes in a leading comment line."""
        out = Path(path)
        with out.open("w", newline="") as handle:
            handle.write(f"# label={self.label};adaptive={int(self.adaptive)};"
                         f"target_height={self.target.height!r};"
                         f"target_speed={self.target.speed!r};mass={self.scales.mass!r};"
                         f"length={self.scales.length!r};gravity={self.scales.gravity!r}\n")
            writer = csv.writer(handle)
            writer.writerow(COLUMNS)
            for i in range(len(self)):
                writer.writerow([_cell(getattr(self, name)[i]) for name in COLUMNS])
        return out

    @classmethod
    def read_csv(cls, path: str | Path) -> StrideSeries:
        """The series written by `write_csv`."""
        with Path(path).open(newline="") as handle:
            header = handle.readline()
            if not header.startswith("# "):
                raise InvalidParameterError(f"{path}: not a StrideSeries CSV (no metadata line)")
            meta = dict(item.split("=", 1) for item in header[2:].strip().split(";"))
            reader = csv.DictReader(handle)
            rows = list(reader)
        if reader.fieldnames is None or tuple(reader.fieldnames) != COLUMNS:
            raise InvalidParameterError(f"{path}: columns {reader.fieldnames} are not {COLUMNS}")

        def column(name: str) -> Array:
            return np.array([float(row[name]) for row in rows])

        floats = {name: column(name) for name in COLUMNS
                  if name not in ("stride", "feasible", "failure")}
        return cls(meta["label"], meta["adaptive"] == "1",
                   Apex(float(meta["target_height"]), float(meta["target_speed"])),
                   Scales(float(meta["mass"]), float(meta["length"]), float(meta["gravity"])),
                   stride=np.array([int(row["stride"]) for row in rows], dtype=np.int64),
                   feasible=np.array([row["feasible"] == "1" for row in rows], dtype=bool),
                   failure=tuple(row["failure"] for row in rows), **floats)


def _cell(value: object) -> str:
    if isinstance(value, (bool, np.bool_)):
        return "1" if value else "0"
    if isinstance(value, (float, np.floating)):
        return repr(float(value))
    return str(value)
