"""The planar robot as drawn: body, hips, legs, toes and ground forces at sampled instants.

Pure numpy from core values (a stride's `Trajectory` and events, the plant's legs, the
command), shared by the simulator's markers and TF and by animations. Plane coordinates are
the paper's: y forward, z up, pitch alpha nose-up positive; a leg's world angle phi is measured
from the downward vertical, toe ahead of the hip positive, so the toe of a leg of length r is
at h + r (sin phi, -cos phi).

The ground force on a toe in contact is the force the massless leg passes on to the body
(physics.md D.2): G = [k (rho - r) - b r_dot] n + (tau / r) t, with n the unit vector from the
toe to the hip, t = n turned +90 degrees, tau the counter-clockwise motor torque on the leg and
rho the leg's rest length (the template's r_td before its bottom, r_lo after it). The plants
hold a toe fixed wherever it is in contact; a toe whose force leaves the friction cone
|G_y| <= mu G_z (or pulls, G_z < 0) is marked SLIP: there a real toe would slide (the honest
Slimpod contact keeps its toes inside the cone by its torque bounds, or fails the stride).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from numba import njit

from pronk_ros.core.jit import JIT
from pronk_ros.core.parameters import SlimpodParams, SlipParams
from pronk_ros.core.sampling import BodySamples, contact_at
from pronk_ros.core.states import Command, GaitEvent, Phase, Trajectory

#: The drawn parts, as the robot's marker namespaces name them (`pronk_ros.ros.robot_markers`).
BODY, LEGS, TOES, GROUND, FORCES = "body", "legs", "toes", "ground", "ground_force"

#: Friction coefficient of the SLIP toe marking for plants without a friction cone of their
#: own (the SLIP, the bilateral Slimpod): the honest Slimpod contact's mu.
FRICTION = 0.8
#: Relative tolerance of the cone test: a force on the cone's edge to rounding is inside.
CONE_TOLERANCE = 1e-9
_Floats = npt.NDArray[np.float64]
_Bools = npt.NDArray[np.bool_]
_Indices = npt.NDArray[np.intp]


class ToeState(enum.IntEnum):
    """What a toe is doing: in the air, holding the ground, or loaded beyond the friction cone."""

    FLIGHT = 0
    STANCE = 1
    SLIP = 2


@dataclass(frozen=True)
class LegSet:
    """The legs of a plant: hip offsets d_i along the body axis [m], stiffness k_i [N/m],
    damping b_i [N s/m], rest length [m] (None: the template's virtual leg, whose rest length
    switches from r_td to r_lo at its bottom), and the sign that turns the plant's recorded hip
    torque into the counter-clockwise torque on the leg."""

    hip_offsets: npt.NDArray[np.float64]
    stiffness: npt.NDArray[np.float64]
    damping: npt.NDArray[np.float64]
    rest_length: float | None
    torque_sign: float = 1.0

    @property
    def count(self) -> int:
        return len(self.hip_offsets)


def leg_set(params: SlimpodParams | SlipParams) -> LegSet:
    """The legs of the Slimpod (three at their hip offsets) or of the SLIP (one, at the COM).

    The SLIP's torque is forward positive (it raises the COM's angle about the toe), which is
    clockwise in the y-z plane.
    """
    if isinstance(params, SlimpodParams):
        n = params.leg_count
        return LegSet(np.asarray(params.hip_offsets, dtype=float),
                      np.full(n, params.leg_stiffness), np.full(n, params.leg_damping),
                      params.rest_length)
    return LegSet(np.zeros(1), np.array([params.stiffness]), np.array([params.damping]), None,
                  torque_sign=-1.0)


@dataclass(frozen=True)
class LegLoads:
    """Per-leg world angle phi [rad], ground force (G_y, G_z) [N] and toe contact at times
    ``time`` [s]; shapes (N,), (N, legs), (N, legs, 2), (N, legs). The force is zero where the
    toe is off the ground."""

    time: npt.NDArray[np.float64]
    leg_angle: npt.NDArray[np.float64]
    ground_force: npt.NDArray[np.float64]
    contact: npt.NDArray[np.bool_]

    def at(self, times: npt.NDArray[np.float64], contact: npt.NDArray[np.bool_]) -> LegLoads:
        """Linear interpolation onto ``times`` with the toe ``contact`` there (len(times) x
        legs), leg by leg between instants of the same contact only (held beyond them): a leg
        swings to its next placement at lift-off, and its force jumps at touchdown."""
        times = np.asarray(times, dtype=float)
        contact = np.asarray(contact, dtype=bool)
        values = np.concatenate([self.leg_angle[:, :, None], self.ground_force], axis=2)
        return _interpolated(self.time, self.contact, values, times, contact)


def held_loads(leg_angle: npt.NDArray[np.float64], times: npt.NDArray[np.float64]) -> LegLoads:
    """Legs held at ``leg_angle``, unloaded and off the ground (flight before the command)."""
    n, legs = len(times), len(leg_angle)
    return LegLoads(np.asarray(times, dtype=float),
                    np.broadcast_to(leg_angle, (n, legs)).astype(float), np.zeros((n, legs, 2)),
                    np.zeros((n, legs), dtype=bool))


def virtual_leg_angle(trajectory: Trajectory, events: tuple[GaitEvent, ...],
                      command: Command) -> npt.NDArray[np.float64]:
    """The template leg's world angle [rad], shape (N, 1), for a trajectory that has none.

    Flight before touchdown: the commanded angle theta_td. Stance: from the COM to the toe,
    which stays where it landed, r_td sin theta_td ahead of the touchdown COM. After lift-off:
    the lift-off angle, held.
    """
    t = trajectory.time
    touchdown = next((e.time for e in events if e.kind == "touchdown"), None)
    liftoff = next((e.time for e in events if e.kind == "liftoff"), None)
    angle = np.full(len(t), command.angle)
    if touchdown is not None:
        toe = np.interp(touchdown, t, trajectory.y) + command.r_td * np.sin(command.angle)
        stance = t >= touchdown
        angle[stance] = np.arctan2(toe - trajectory.y[stance], trajectory.z[stance])
        if liftoff is not None:
            end = np.arctan2(toe - np.interp(liftoff, t, trajectory.y),
                             np.interp(liftoff, t, trajectory.z))
            angle[t >= liftoff] = end
    return angle[:, None]


def leg_loads(trajectory: Trajectory, events: tuple[GaitEvent, ...], legs: LegSet,
              command: Command) -> LegLoads:
    """Leg angles and ground forces along a stride's dense trajectory (physics.md D.2).

    Parameters
    ----------
    trajectory : Trajectory
        The stride's samples (leg_angle given, or the SLIP's virtual leg derived).
    events : tuple of GaitEvent
        The stride's events: per-leg (or virtual-leg) touchdowns and lift-offs set the contact.
    legs : LegSet
        The plant's legs.
    command : Command
        The stride's command (the virtual leg's placement and rest lengths).

    Returns
    -------
    LegLoads
        At the trajectory's times; forces [N] in the world frame, zero off the ground.
    """
    contact = contact_at(events, legs.count, trajectory.time)
    values = _row_loads(trajectory, events, legs, command, contact,
                        np.ones(len(trajectory.time), dtype=bool))
    return LegLoads(trajectory.time.copy(), values[:, :, 0], values[:, :, 1:], contact)


def leg_loads_at(trajectory: Trajectory, events: tuple[GaitEvent, ...], legs: LegSet,
                 command: Command, times: npt.NDArray[np.float64],
                 contact: npt.NDArray[np.bool_]) -> LegLoads:
    """``leg_loads(...).at(times, contact)``, with the loads computed only at the trajectory
    rows the interpolation reads (a robot view's ~25 instants of a ~275-row stride)."""
    times = np.asarray(times, dtype=float)
    contact = np.asarray(contact, dtype=bool)
    t = trajectory.time
    row_contact = contact_at(events, legs.count, t)
    low, high, between = _brackets(t, row_contact, times, contact)
    needed = np.zeros(len(t), dtype=bool)
    needed[low] = needed[high] = True
    values = _row_loads(trajectory, events, legs, command, row_contact, needed)
    return _interpolate(t, values, times, contact, low, high, between)


def _row_loads(trajectory: Trajectory, events: tuple[GaitEvent, ...], legs: LegSet,
               command: Command, contact: _Bools, needed: _Bools) -> _Floats:
    """(phi, G_y, G_z) per trajectory row and leg, shape (rows, legs, 3), at the ``needed``
    rows (zero elsewhere); ``contact``: the toes' at the rows."""
    n = len(trajectory.time)
    if trajectory.leg_angle is not None:
        phi = np.asarray(trajectory.leg_angle, dtype=float).reshape(n, legs.count)
    else:
        phi = virtual_leg_angle(trajectory, events, command)
    if legs.rest_length is None:
        rest = np.where(trajectory.phase == Phase.DECOMPRESSION, command.r_lo, command.r_td)
    else:
        rest = np.full(n, legs.rest_length)
    r = np.asarray(trajectory.leg_length, dtype=float).reshape(n, legs.count)
    tau = legs.torque_sign * np.asarray(trajectory.hip_torque, dtype=float).reshape(n, legs.count)
    values = np.zeros((n, legs.count, 3))
    _row_loads_kernel(needed, phi, r, tau, rest.astype(float), trajectory.pitch,
                      trajectory.pitch_rate, trajectory.y_dot, trajectory.z_dot, contact,
                      legs.hip_offsets, legs.stiffness, legs.damping, values)
    return values


@njit(**JIT)
def _row_loads_kernel(needed: _Bools, phi: _Floats, r: _Floats, tau: _Floats, rest: _Floats,
                      alpha: _Floats, alpha_dot: _Floats, y_dot: _Floats, z_dot: _Floats,
                      contact: _Bools, d: _Floats, stiffness: _Floats, damping: _Floats,
                      out: _Floats) -> None:
    """The ground force at each needed row: G = [k (rho - r) - b r_dot] n + (tau / r) t."""
    for row in range(len(needed)):
        if not needed[row]:
            continue
        sin_a, cos_a = math.sin(alpha[row]), math.cos(alpha[row])
        for leg in range(len(d)):
            hip_y_dot = y_dot[row] - d[leg] * sin_a * alpha_dot[row]
            hip_z_dot = z_dot[row] + d[leg] * cos_a * alpha_dot[row]
            n_y, n_z = -math.sin(phi[row, leg]), math.cos(phi[row, leg])  # toe to hip
            r_dot = n_y * hip_y_dot + n_z * hip_z_dot
            radial = (stiffness[leg] * (rest[row] - r[row, leg])
                      - damping[leg] * r_dot)
            tangential = tau[row, leg] / r[row, leg]
            on = 1.0 if contact[row, leg] else 0.0
            out[row, leg, 0] = phi[row, leg]
            out[row, leg, 1] = (radial * n_y - tangential * n_z) * on
            out[row, leg, 2] = (radial * n_z + tangential * n_y) * on


def _interpolated(time: _Floats, row_contact: _Bools, values: _Floats, times: _Floats,
                  contact: _Bools) -> LegLoads:
    """`LegLoads.at` of ``values`` (rows x legs x (phi, G_y, G_z))."""
    low, high, between = _brackets(time, row_contact, times, contact)
    return _interpolate(time, values, times, contact, low, high, between)


def _brackets(time: _Floats, row_contact: _Bools, times: _Floats,
              contact: _Bools) -> tuple[_Indices, _Indices, _Bools]:
    """Per instant and leg the rows `LegLoads.at` interpolates between, as ``np.interp`` over
    the rows of that leg's contact at the instant (all rows if there are none) picks them:
    (low, high, between); without ``between`` (before the first row, from the last on, at a
    row's own time) the value is low's."""
    shape = contact.shape
    low, high = np.zeros(shape, dtype=np.intp), np.zeros(shape, dtype=np.intp)
    between = np.zeros(shape, dtype=bool)
    _brackets_kernel(time, row_contact, times, contact, low, high, between)
    return low, high, between


@njit(**JIT)
def _brackets_kernel(time: _Floats, row_contact: _Bools, times: _Floats, contact: _Bools,
                     low: _Indices, high: _Indices, between: _Bools) -> None:
    rows = np.empty(len(time), dtype=np.intp)
    for leg in range(row_contact.shape[1]):
        for state in (False, True):
            count = 0
            for row in range(len(time)):
                if row_contact[row, leg] == state:
                    rows[count] = row
                    count += 1
            if count == 0:
                rows[:] = np.arange(len(time))
                count = len(time)
            for i in range(len(times)):
                if contact[i, leg] != state:
                    continue
                start, stop = 0, count  # the first of rows[:count] after times[i]
                while start < stop:
                    middle = (start + stop) // 2
                    if time[rows[middle]] <= times[i]:
                        start = middle + 1
                    else:
                        stop = middle
                j = start - 1
                if j < 0:
                    low[i, leg] = high[i, leg] = rows[0]
                elif j >= count - 1:
                    low[i, leg] = high[i, leg] = rows[count - 1]
                else:
                    low[i, leg], high[i, leg] = rows[j], rows[j + 1]
                    between[i, leg] = time[rows[j]] != times[i]


def _interpolate(time: _Floats, values: _Floats, times: _Floats, contact: _Bools,
                 low: _Indices, high: _Indices, between: _Bools) -> LegLoads:
    out = np.empty((*contact.shape, values.shape[2]))
    _interpolate_kernel(time, values, times, low, high, between, out)
    return LegLoads(times, out[:, :, 0], out[:, :, 1:], contact)


@njit(**JIT)
def _interpolate_kernel(time: _Floats, values: _Floats, times: _Floats, low: _Indices,
                        high: _Indices, between: _Bools, out: _Floats) -> None:
    """np.interp's formula between the bracketing rows, its value of low elsewhere."""
    for i in range(low.shape[0]):
        for leg in range(low.shape[1]):
            lo, hi = low[i, leg], high[i, leg]
            for k in range(values.shape[2]):
                if between[i, leg]:
                    slope = (values[hi, leg, k] - values[lo, leg, k]) / (time[hi] - time[lo])
                    out[i, leg, k] = slope * (times[i] - time[lo]) + values[lo, leg, k]
                else:
                    out[i, leg, k] = values[lo, leg, k]


@dataclass(frozen=True)
class RobotPoses:
    """The drawable robot at times ``time`` [s]: body (y, z, pitch) [m, m, rad] of shape (N, 3);
    hips and toes (y, z) [m] of shape (N, legs, 2); leg lengths [m] (N, legs); toe states
    (`ToeState` codes, N x legs); ground forces (G_y, G_z) [N] (N, legs, 2)."""

    time: npt.NDArray[np.float64]
    body: npt.NDArray[np.float64]
    hips: npt.NDArray[np.float64]
    toes: npt.NDArray[np.float64]
    leg_length: npt.NDArray[np.float64]
    toe_state: npt.NDArray[np.int8]
    ground_force: npt.NDArray[np.float64]

    def __len__(self) -> int:
        return len(self.time)


def toe_states(contact: npt.NDArray[np.bool_], ground_force: npt.NDArray[np.float64],
               friction: float = FRICTION) -> npt.NDArray[np.int8]:
    """`ToeState` codes: FLIGHT off the ground; in contact SLIP when |G_y| > mu G_z (which a
    pulling toe, G_z < 0, always is), else STANCE."""
    g_y, g_z = ground_force[..., 0], ground_force[..., 1]
    # A toe the honest plant holds on its cone's edge (friction binding) is not slipping.
    slipping = np.abs(g_y) > friction * g_z + CONE_TOLERANCE * np.hypot(g_y, g_z)
    return np.where(contact, np.where(slipping, ToeState.SLIP, ToeState.STANCE),
                    ToeState.FLIGHT).astype(np.int8)


def robot_poses(samples: BodySamples, loads: LegLoads, hip_offsets: npt.NDArray[np.float64],
                friction: float = FRICTION) -> RobotPoses:
    """Hips h_i = (y + d_i cos alpha, z + d_i sin alpha), toes h_i + r_i (sin phi_i,
    -cos phi_i), toe states from the samples' contact and the loads' forces."""
    y, z, alpha = samples.y[:, None], samples.z[:, None], samples.pitch[:, None]
    d = np.asarray(hip_offsets, dtype=float)[None, :]
    hips = np.stack([y + d * np.cos(alpha), z + d * np.sin(alpha)], axis=2)
    r, phi = samples.leg_length, loads.leg_angle
    toes = hips + np.stack([r * np.sin(phi), -r * np.cos(phi)], axis=2)
    body = np.stack([samples.y, samples.z, samples.pitch], axis=1)
    states = toe_states(samples.leg_in_contact, loads.ground_force, friction)
    return RobotPoses(samples.time.copy(), body, hips, toes, r.copy(), states,
                      loads.ground_force.copy())


def pitch_from_quaternion(y: float, w: float) -> float:
    """The nose-up pitch alpha [rad] of a rotation about the y axis (REP 103: x forward, z up),
    from its quaternion's y and w; the rotation by alpha has y = -sin(alpha / 2)."""
    return -2.0 * math.atan2(y, w)
