"""Resampling a stride's dense trajectory onto a fixed-rate clock (the BodyState stream)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from pronk_ros.core.states import Apex, GaitEvent, Phase, Trajectory


@dataclass(frozen=True)
class BodySamples:
    """Body state at times ``time`` [s]; per-leg arrays have shape (N, legs)."""

    time: npt.NDArray[np.float64]
    y: npt.NDArray[np.float64]
    z: npt.NDArray[np.float64]
    pitch: npt.NDArray[np.float64]
    y_dot: npt.NDArray[np.float64]
    z_dot: npt.NDArray[np.float64]
    pitch_rate: npt.NDArray[np.float64]
    phase: npt.NDArray[np.int8]
    leg_length: npt.NDArray[np.float64]
    hip_torque: npt.NDArray[np.float64]
    leg_in_contact: npt.NDArray[np.bool_]

    def __len__(self) -> int:
        return len(self.time)


def sample_times(start: float, end: float, rate: float) -> npt.NDArray[np.float64]:
    """The instants k / rate in (start, end] [s] (a fixed grid across strides)."""
    first = math.floor(start * rate) + 1
    last = math.floor(end * rate)
    return np.arange(first, last + 1, dtype=np.float64) / rate


def contact_at(events: tuple[GaitEvent, ...], legs: int,
               times: npt.NDArray[np.float64]) -> npt.NDArray[np.bool_]:
    """Per-leg toe contact at ``times`` from the touchdown/lift-off events of a stride.

    A plant with per-leg events (the Slimpod) is in contact by those alone: its template
    events (no leg index) do not move a toe, whose lift-off may come after the template's.
    Without per-leg events (the SLIP, the ideal embedding) the virtual leg's events apply to
    every leg column.
    """
    contact = np.zeros((len(times), legs), dtype=bool)
    steps = [e for e in events if e.kind in ("touchdown", "liftoff")]
    per_leg = any(e.leg is not None for e in steps)
    for leg in range(legs):
        own = [e for e in steps if e.leg == (leg if per_leg else None)]
        for event in sorted(own, key=lambda e: e.time):
            contact[times >= event.time, leg] = event.kind == "touchdown"
    return contact


def resample(trajectory: Trajectory, events: tuple[GaitEvent, ...],
             times: npt.NDArray[np.float64]) -> BodySamples:
    """Linear interpolation of the continuous fields; phase and contact as of each instant."""
    t = trajectory.time

    def interp(values: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        if values.ndim == 1:
            return np.interp(times, t, values)
        return np.stack([np.interp(times, t, values[:, j]) for j in range(values.shape[1])],
                        axis=1)

    index = np.clip(np.searchsorted(t, times, side="right") - 1, 0, len(t) - 1)
    leg_length = np.asarray(trajectory.leg_length, dtype=np.float64).reshape(len(t), -1)
    hip_torque = np.asarray(trajectory.hip_torque, dtype=np.float64).reshape(len(t), -1)
    return BodySamples(times, interp(trajectory.y), interp(trajectory.z),
                       interp(trajectory.pitch), interp(trajectory.y_dot),
                       interp(trajectory.z_dot), interp(trajectory.pitch_rate),
                       trajectory.phase[index].astype(np.int8), interp(leg_length),
                       interp(hip_torque), contact_at(events, leg_length.shape[1], times))


def ballistic_samples(apex: Apex, gravity: float, times: npt.NDArray[np.float64],
                      leg_length: npt.NDArray[np.float64]) -> BodySamples:
    """Flight from ``apex`` (before the command is known): legs held, no torque, no contact."""
    dt = times - apex.time
    n = len(times)
    legs = np.broadcast_to(leg_length, (n, len(leg_length))).copy()
    return BodySamples(times, apex.position + apex.speed * dt,
                       apex.height - 0.5 * gravity * dt**2, apex.pitch + apex.pitch_rate * dt,
                       np.full(n, apex.speed), -gravity * dt, np.full(n, apex.pitch_rate),
                       np.full(n, Phase.FLIGHT, dtype=np.int8), legs, np.zeros_like(legs),
                       np.zeros(legs.shape, dtype=bool))
