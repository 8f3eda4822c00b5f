"""Physical parameters of the SLIP template and the Slimpod anchor (SI units).

The nominal robot is the seed paper's Table 1 (m = 9 kg, l0 = 0.175 m, k = 2000 N/m and
b = 12 N s/m per RHex leg) under the project's stiffness reading (physics.md, "Project
decisions"): each planar Slimpod leg stands for a contralateral pair ("P6": k_i = 4000 N/m,
b_i = 24 N s/m) and the template leg sums the three planar legs (k_v = 12000 N/m,
b_v = 72 N s/m). The "P3" reading (each planar leg is one RHex leg) stays selectable.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Literal

from pronk_ros.core.errors import InvalidParameterError

Reading = Literal["P6", "P3"]

#: Per RHex leg, seed Table 1.
RHEX_LEG_STIFFNESS = 2000.0  # N/m
RHEX_LEG_DAMPING = 12.0  # N s/m
#: RHex legs per planar Slimpod leg under each reading.
LEGS_PER_PLANAR_LEG: dict[str, int] = {"P6": 2, "P3": 1}


def _check(owner: str, name: str, value: float, *, low: float, strict: bool = True) -> None:
    ok = math.isfinite(value) and (value > low if strict else value >= low)
    if not ok:
        relation = ">" if strict else ">="
        raise InvalidParameterError(f"{owner}.{name} must be finite and {relation} {low}, "
                                    f"got {value!r}")


@dataclass(frozen=True)
class SlipParams:
    """Damped spring-loaded inverted pendulum (the template).

    Attributes
    ----------
    mass : float
        Point mass m [kg].
    stiffness : float
        Leg spring stiffness k [N/m].
    damping : float
        Viscous leg damping b [N s/m].
    rest_length : float
        Rest leg length l0 [m]; the unit of length of the dimensionless form.
    gravity : float
        Gravitational acceleration g [m/s^2].
    """

    mass: float = 9.0
    stiffness: float = 12000.0
    damping: float = 72.0
    rest_length: float = 0.175
    gravity: float = 9.8

    def __post_init__(self) -> None:
        _check("SlipParams", "mass", self.mass, low=0.0)
        _check("SlipParams", "stiffness", self.stiffness, low=0.0)
        _check("SlipParams", "damping", self.damping, low=0.0, strict=False)
        _check("SlipParams", "rest_length", self.rest_length, low=0.0)
        _check("SlipParams", "gravity", self.gravity, low=0.0)

    def with_changes(self, **changes: float) -> SlipParams:
        """A validated copy with some fields replaced."""
        return replace(self, **changes)


@dataclass(frozen=True)
class SlimpodParams:
    """Planar rigid-body hexapod with three massless compliant legs (physics.md D.2).

    Attributes
    ----------
    mass : float
        Body mass m [kg].
    inertia : float
        Pitch inertia I about the COM [kg m^2]; default m (L^2 + H^2)/12, L = 0.5 m, H = 0.1 m.
    rest_length : float
        Rest length l0 of every leg [m].
    gravity : float
        Gravitational acceleration g [m/s^2].
    leg_stiffness : float
        Stiffness k_i of each planar leg [N/m].
    leg_damping : float
        Viscous damping b_i of each planar leg [N s/m].
    hip_offsets : tuple of float
        Signed hip positions d_i along the body axis from the COM, front to rear [m].
    torque_limit : float
        Hip motor torque bound |tau_i| <= torque_limit per planar leg [N m].
    stance_legs : tuple of bool
        The legs that pronk, front to rear; a leg left out is held clear of the ground through
        every stride (RHex's middle pair retracted: (True, False, True)). The template stays
        the robot's, the sum of all three legs: the stance embedding then asks the stance legs
        for the three-leg template's force (docs/results.md measures both readings).
    """

    mass: float = 9.0
    inertia: float = 9.0 * (0.5**2 + 0.1**2) / 12.0
    rest_length: float = 0.175
    gravity: float = 9.8
    leg_stiffness: float = 4000.0
    leg_damping: float = 24.0
    hip_offsets: tuple[float, float, float] = (0.20, 0.0, -0.20)
    torque_limit: float = 30.0
    stance_legs: tuple[bool, bool, bool] = (True, True, True)

    def __post_init__(self) -> None:
        owner = "SlimpodParams"
        _check(owner, "mass", self.mass, low=0.0)
        _check(owner, "inertia", self.inertia, low=0.0)
        _check(owner, "rest_length", self.rest_length, low=0.0)
        _check(owner, "gravity", self.gravity, low=0.0)
        _check(owner, "leg_stiffness", self.leg_stiffness, low=0.0)
        _check(owner, "leg_damping", self.leg_damping, low=0.0, strict=False)
        _check(owner, "torque_limit", self.torque_limit, low=0.0)
        offsets = tuple(self.hip_offsets)
        if len(offsets) != 3 or not all(math.isfinite(d) for d in offsets):
            raise InvalidParameterError(f"{owner}.hip_offsets must be three finite numbers, "
                                        f"got {self.hip_offsets!r}")
        if not (offsets[0] > offsets[1] > offsets[2]):
            raise InvalidParameterError(f"{owner}.hip_offsets must be ordered front > middle > "
                                        f"rear, got {self.hip_offsets!r}")
        legs = tuple(self.stance_legs)
        if len(legs) != 3 or not all(isinstance(v, bool) for v in legs) or not any(legs):
            raise InvalidParameterError(f"{owner}.stance_legs must be three bools, at least one "
                                        f"True, got {self.stance_legs!r}")
        if max(abs(d) for d in offsets) > 4.0 * self.rest_length:
            raise InvalidParameterError(f"{owner}.hip_offsets {self.hip_offsets!r} reach beyond "
                                        f"4 rest leg lengths from the COM")

    @property
    def leg_count(self) -> int:
        return len(self.hip_offsets)

    def template(self) -> SlipParams:
        """The virtual (template) leg: k_v = sum k_i, b_v = sum b_i over the three legs
        (physics.md D.4)."""
        n = self.leg_count
        return SlipParams(mass=self.mass, stiffness=n * self.leg_stiffness,
                          damping=n * self.leg_damping, rest_length=self.rest_length,
                          gravity=self.gravity)

    def with_changes(self, **changes: object) -> SlimpodParams:
        """A validated copy with some fields replaced."""
        return replace(self, **changes)  # type: ignore[arg-type]


def nominal_slimpod(reading: Reading = "P6") -> SlimpodParams:
    """The seed's Table 1 robot under the given stiffness reading."""
    if reading not in LEGS_PER_PLANAR_LEG:
        raise InvalidParameterError(f"reading must be one of {sorted(LEGS_PER_PLANAR_LEG)}, "
                                    f"got {reading!r}")
    pair = LEGS_PER_PLANAR_LEG[reading]
    return SlimpodParams(leg_stiffness=pair * RHEX_LEG_STIFFNESS,
                         leg_damping=pair * RHEX_LEG_DAMPING)


def nominal_slip(reading: Reading = "P6") -> SlipParams:
    """The template of the nominal Slimpod (P6: k = 12000 N/m, b = 72 N s/m)."""
    return nominal_slimpod(reading).template()
