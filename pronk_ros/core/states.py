"""Gait-level states, commands and stride results shared by every plant and controller (SI)."""

from __future__ import annotations

import enum
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal, TypeVar

import numpy as np
import numpy.typing as npt

from pronk_ros.core.errors import InvalidStateError, require_finite

#: Physical sanity ranges (SI, closed) of what a message may carry into the core: far beyond
#: any pronking robot, narrow enough that no map or plant overflows on them (an apex height of
#: 1e308 m is finite, yet divides by zero in the map). Decoders enforce them (`require_sane`);
#: the core's own results are not limited by them.
APEX_RANGES = {"height": (0.0, 10.0), "speed": (-50.0, 50.0), "pitch": (-math.pi, math.pi),
               "pitch_rate": (-100.0, 100.0), "position": (-1e7, 1e7), "time": (0.0, 1e7)}
COMMAND_RANGES = {"angle": (-0.5 * math.pi, 0.5 * math.pi), "r_td": (0.0, 10.0),
                  "r_lo": (0.0, 10.0), "torque": (-1e3, 1e3)}
STIFFNESS_RANGE = (0.0, 1e8)  # N/m, a map or estimated template stiffness

_Frozen = TypeVar("_Frozen")


def unchecked(cls: type[_Frozen], **fields: Any) -> _Frozen:
    """An instance of the frozen dataclass ``cls`` with these fields (every one, defaults too)
    built without its __init__ and validation: for the wrappers of the kernels, on values the
    kernel produced and the caller has checked (an __init__ costs ~1 us a frozen field)."""
    instance = object.__new__(cls)
    object.__setattr__(instance, "__dict__", fields)
    return instance


def _finite_floats(*values: object) -> bool:
    """Whether every value is a finite builtin float (the case the fast constructors take)."""
    for value in values:
        if value.__class__ is not float or value - value != 0.0:
            return False
    return True


def require_sane(owner: str, ranges: dict[str, tuple[float, float]], **values: float) -> None:
    """Raise InvalidStateError naming the first value that is not finite or out of its range."""
    require_finite(owner, **values)
    for name, value in values.items():
        low, high = ranges[name]
        if not low <= value <= high:
            raise InvalidStateError(f"{owner}.{name} must lie in [{low:g}, {high:g}], "
                                    f"got {value!r}")


@dataclass(frozen=True)
class Apex:
    """State at the apex Poincare section (vertical COM velocity zero).

    Attributes
    ----------
    height : float
        COM height z above the ground [m].
    speed : float
        Forward COM velocity y_dot [m/s].
    pitch : float
        Body pitch alpha, nose up positive [rad] (0 for the SLIP template).
    pitch_rate : float
        Body pitch rate alpha_dot [rad/s].
    position : float
        Horizontal COM position y [m].
    time : float
        Simulated time of the apex [s].
    """

    height: float
    speed: float
    pitch: float = 0.0
    pitch_rate: float = 0.0
    position: float = 0.0
    time: float = 0.0

    def __post_init__(self) -> None:
        require_finite("Apex", height=self.height, speed=self.speed, pitch=self.pitch,
                       pitch_rate=self.pitch_rate, position=self.position, time=self.time)
        if self.height <= 0.0:
            raise InvalidStateError(f"Apex.height must be > 0 m, got {self.height!r}")

    @classmethod
    def from_kernel(cls, height: float, speed: float, pitch: float = 0.0,
                    pitch_rate: float = 0.0, position: float = 0.0, time: float = 0.0) -> Apex:
        """The apex, validated as by the constructor (the same errors) at a fraction of its cost:
        for the kernels' wrappers (floats only; anything else takes the constructor)."""
        if (_finite_floats(height, speed, pitch, pitch_rate, position, time)
                and height > 0.0):
            return unchecked(cls, height=height, speed=speed, pitch=pitch,
                             pitch_rate=pitch_rate, position=position, time=time)
        return cls(height, speed, pitch, pitch_rate, position, time)

    def require_sane(self) -> Apex:
        """This apex; InvalidStateError if a value is outside its `APEX_RANGES`."""
        require_sane("Apex", APEX_RANGES, height=self.height, speed=self.speed,
                     pitch=self.pitch, pitch_rate=self.pitch_rate, position=self.position,
                     time=self.time)
        return self


#: How the SLIP-T stance hip torque follows the command: held constant, or proportional to
#: the leg's radial force (tau(t) = torque * F_r(t) / (m g), so the tangential over the radial
#: force is torque / (m g r), bounded by the command: friction-feasible by design).
TorqueLaw = Literal["constant", "proportional"]
TORQUE_LAWS: tuple[str, ...] = ("constant", "proportional")


@dataclass(frozen=True)
class Command:
    """Gait-level control input u = (theta_td, r_td, r_lo) plus an optional SLIP-T hip torque.

    Attributes
    ----------
    angle : float
        Touchdown angle theta_td of the (virtual) leg from vertical, toe ahead of the COM [rad].
    r_td : float
        Leg length at touchdown [m] (spring rest length until bottom).
    r_lo : float
        Leg length at lift-off [m] (spring rest length after bottom).
    torque : float
        SLIP-T stance hip torque, forward positive [N m]: held during the stance
        (``torque_law`` "constant"), or the torque at a radial leg force of one body weight
        m g ("proportional").
    torque_law : {"constant", "proportional"}
        How the stance hip torque follows ``torque`` (`TORQUE_LAWS`).
    """

    angle: float
    r_td: float
    r_lo: float
    torque: float = 0.0
    torque_law: TorqueLaw = "constant"

    def __post_init__(self) -> None:
        require_finite("Command", angle=self.angle, r_td=self.r_td, r_lo=self.r_lo,
                       torque=self.torque)
        if not -0.5 * math.pi < self.angle < 0.5 * math.pi:
            raise InvalidStateError(f"Command.angle must lie in (-pi/2, pi/2) rad, "
                                    f"got {self.angle!r}")
        if self.r_td <= 0.0 or self.r_lo <= 0.0:
            raise InvalidStateError(f"Command leg lengths must be > 0 m, got r_td={self.r_td!r}, "
                                    f"r_lo={self.r_lo!r}")
        if self.torque_law not in TORQUE_LAWS:
            raise InvalidStateError(f"Command.torque_law must be one of {TORQUE_LAWS}, "
                                    f"got {self.torque_law!r}")

    @classmethod
    def from_kernel(cls, angle: float, r_td: float, r_lo: float, torque: float = 0.0,
                    torque_law: TorqueLaw = "constant") -> Command:
        """The command, validated as by the constructor (the same errors) at a fraction of its
        cost: for the kernels' wrappers (floats only; anything else takes the constructor)."""
        if (_finite_floats(angle, r_td, r_lo, torque) and -0.5 * math.pi < angle < 0.5 * math.pi
                and r_td > 0.0 and r_lo > 0.0 and torque_law in TORQUE_LAWS):
            return unchecked(cls, angle=angle, r_td=r_td, r_lo=r_lo, torque=torque,
                             torque_law=torque_law)
        return cls(angle, r_td, r_lo, torque, torque_law)

    def require_sane(self) -> Command:
        """This command; InvalidStateError if a value is outside its `COMMAND_RANGES`."""
        require_sane("Command", COMMAND_RANGES, angle=self.angle, r_td=self.r_td,
                     r_lo=self.r_lo, torque=self.torque)
        return self


class FailureKind(enum.Enum):
    """Why a stride did not reach the next apex ("the robot falls")."""

    NO_TOUCHDOWN = "no_touchdown"  # apex at or below the touchdown height
    NO_BOTTOM = "no_bottom"  # stance never reached maximum compression
    NO_LIFTOFF = "no_liftoff"  # the leg never re-extended to r_lo
    GROUND_CONTACT = "ground_contact"  # COM (or body) too close to the ground
    LEG_COLLAPSE = "leg_collapse"  # leg compressed below its physical minimum
    NEGATIVE_LIFTOFF_VELOCITY = "negative_liftoff_velocity"  # z_dot <= 0 at lift-off
    OVERDAMPED = "overdamped"  # approximate map: no oscillatory stance solution
    FELL_OVER = "fell_over"  # Slimpod pitch beyond its limit
    INTEGRATION = "integration"  # the integrator gave up (step size underflow)
    SLIP = "slip"  # Slimpod: no hip torque within its limit keeps a toe in its friction cone


class Phase(enum.IntEnum):
    """Gait phase codes used in trajectories and messages."""

    FLIGHT = 0
    COMPRESSION = 1
    DECOMPRESSION = 2


@dataclass(frozen=True)
class GaitEvent:
    """A discrete event of a stride: its kind, simulated time [s] and leg (None: virtual leg)."""

    kind: str  # "touchdown" | "bottom" | "liftoff" | "apex" | "fall"
    time: float
    leg: int | None = None


@dataclass(frozen=True)
class Trajectory:
    """Dense samples of one stride, for plots and the continuous BodyState stream.

    Arrays have shape (N,) or (N, legs); positions [m], angles [rad], velocities per second,
    torques [N m]. For the SLIP template there is one (virtual) leg and the pitch is zero.
    leg_angle, when given, is each leg's world angle from vertical, toe ahead of the hip positive.
    """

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
    leg_angle: npt.NDArray[np.float64] | None = None


@dataclass(frozen=True)
class ContactExtremes:
    """One leg's ground contact over a stride, sampled at every integrator step (SI).

    Attributes
    ----------
    touched : bool
        The leg was on the ground at some sample (else the other fields are 0).
    min_normal_force : float
        Smallest vertical ground reaction on the toe [N] (< 0: the leg pulled on the ground).
    max_friction_ratio : float
        Largest |tangential| / normal ground reaction over the samples with a normal force
        above 1e-6 m g [-] (the friction coefficient a toe needs to stay put).
    peak_hip_torque : float
        Largest |hip torque| [N m].
    """

    touched: bool
    min_normal_force: float
    max_friction_ratio: float
    peak_hip_torque: float


@dataclass(frozen=True)
class StrideResult:
    """Outcome of one apex-to-apex stride: the next apex, or a typed failure, never NaN."""

    next_apex: Apex | None
    failure: FailureKind | None
    events: tuple[GaitEvent, ...] = ()
    trajectory: Trajectory | None = None
    diagnostics: dict[str, float] = field(default_factory=dict)
    contact: tuple[ContactExtremes, ...] = ()  # per leg, front to rear (Slimpod only)

    @property
    def ok(self) -> bool:
        return self.failure is None


class BuiltOnAccess:
    """A field of a plant's `StrideResult` subclass built from its kernel's output on first
    access and then kept as an ordinary attribute (a non-data descriptor: the instance's value
    shadows it), so that a caller that reads only the next apex does not pay for the rest."""

    def __init__(self, build: Callable[[Any], object]) -> None:
        self.build = build
        self.name = build.__name__

    def __get__(self, result: StrideResult | None, owner: type | None = None) -> Any:
        if result is None:
            return self
        value = result.__dict__[self.name] = self.build(result)
        return value
