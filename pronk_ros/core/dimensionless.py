"""The one place that converts between SI and the dimensionless form (physics.md section A).

Units: length l0, mass m, time T = sqrt(l0/g), speed sqrt(g l0), force m g, torque m g l0,
stiffness m g / l0 (so r_s = k l0 / (m g)), damping m / T, inertia m l0^2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pronk_ros.core.parameters import SlipParams
from pronk_ros.core.states import Apex, Command


@dataclass(frozen=True)
class Scales:
    """Units of the dimensionless form for a robot of mass m, rest length l0 under gravity g."""

    mass: float
    length: float
    gravity: float

    @classmethod
    def of(cls, params: SlipParams) -> Scales:
        return cls(mass=params.mass, length=params.rest_length, gravity=params.gravity)

    @property
    def time(self) -> float:
        return math.sqrt(self.length / self.gravity)

    @property
    def speed(self) -> float:
        return math.sqrt(self.gravity * self.length)

    @property
    def force(self) -> float:
        return self.mass * self.gravity

    @property
    def torque(self) -> float:
        return self.mass * self.gravity * self.length

    @property
    def stiffness(self) -> float:
        return self.mass * self.gravity / self.length

    @property
    def damping(self) -> float:
        return self.mass / self.time

    @property
    def inertia(self) -> float:
        return self.mass * self.length**2

    @property
    def energy(self) -> float:
        return self.mass * self.gravity * self.length


def dimensionless_stiffness(params: SlipParams) -> float:
    """r_s = k l0 / (m g) (the seed's relative stiffness)."""
    return params.stiffness / Scales.of(params).stiffness


def dimensionless_damping(params: SlipParams) -> float:
    """b_bar = b sqrt(l0/g) / m."""
    return params.damping / Scales.of(params).damping


def to_dimensionless_params(params: SlipParams) -> SlipParams:
    """The same template in units where m = g = l0 = 1."""
    return SlipParams(mass=1.0, stiffness=dimensionless_stiffness(params),
                      damping=dimensionless_damping(params), rest_length=1.0, gravity=1.0)


def from_dimensionless_params(r_s: float, b_bar: float, scales: Scales) -> SlipParams:
    """The SI template with dimensionless stiffness r_s and damping b_bar at the given scales."""
    return SlipParams(mass=scales.mass, stiffness=r_s * scales.stiffness,
                      damping=b_bar * scales.damping, rest_length=scales.length,
                      gravity=scales.gravity)


def apex_to_dimensionless(apex: Apex, scales: Scales) -> Apex:
    """Height and position in l0, speed in sqrt(g l0), pitch rate and time in T units."""
    return Apex(height=apex.height / scales.length, speed=apex.speed / scales.speed,
                pitch=apex.pitch, pitch_rate=apex.pitch_rate * scales.time,
                position=apex.position / scales.length, time=apex.time / scales.time)


def apex_from_dimensionless(apex: Apex, scales: Scales) -> Apex:
    """Inverse of apex_to_dimensionless."""
    return Apex(height=apex.height * scales.length, speed=apex.speed * scales.speed,
                pitch=apex.pitch, pitch_rate=apex.pitch_rate / scales.time,
                position=apex.position * scales.length, time=apex.time * scales.time)


def command_to_dimensionless(command: Command, scales: Scales) -> Command:
    """Leg lengths in l0, torque in m g l0; the angle is already dimensionless."""
    return Command(angle=command.angle, r_td=command.r_td / scales.length,
                   r_lo=command.r_lo / scales.length, torque=command.torque / scales.torque)


def command_from_dimensionless(command: Command, scales: Scales) -> Command:
    """Inverse of command_to_dimensionless."""
    return Command(angle=command.angle, r_td=command.r_td * scales.length,
                   r_lo=command.r_lo * scales.length, torque=command.torque * scales.torque)
