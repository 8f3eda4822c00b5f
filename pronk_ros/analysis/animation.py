"""The gait animated from a bag: the robot's recorded markers drawn in the sagittal plane.

Reads /pronk/robot_markers (visualization_msgs/MarkerArray, `pronk_ros.ros.robot_markers`:
one instant per array, or a lockstep stride's every instant in one) and the ApexState stream
of a bag and draws, frame by frame, the body box at its pitch, each leg from hip to toe, the
toes in their recorded colours (stance, flight, slip), the ground, the ground-force arrows, the
stride counter, the apexes reached so far and the target apex
height. Frame k shows bag time start + k * speed / fps, the latest recorded markers at or before
it; ``duration`` seconds of bag time make round(duration * fps / speed) frames. GIF through
Pillow, MP4 through ffmpeg (when it is installed); the camera follows the body.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import numpy.typing as npt  # noqa: E402
from matplotlib import animation  # noqa: E402
from matplotlib.patches import Polygon  # noqa: E402

from pronk_ros.bag.reader import read_bag_summary, read_messages  # noqa: E402
from pronk_ros.core.errors import PronkError  # noqa: E402
from pronk_ros.core.robot_geometry import (  # noqa: E402
    BODY,
    FORCES,
    LEGS,
    TOES,
    pitch_from_quaternion,
)
from pronk_ros.core.states import Apex  # noqa: E402

MARKER_TYPE = "visualization_msgs/msg/MarkerArray"
APEX_TYPE = "pronk_msgs/msg/ApexState"
WRITERS = {".gif": "pillow", ".mp4": "ffmpeg"}
VIEW_HALF_WIDTH = 0.7  # m of ground shown behind and ahead of the body
VIEW_HEIGHT = (-0.05, 0.45)  # m
DPI = 100


class AnimationError(PronkError, ValueError):
    """An animation that cannot be made: no markers in the bag, a bad window or output."""


@dataclass(frozen=True)
class RecordedGait:
    """The robot's recorded markers as arrays, one row per MarkerArray (times in s of bag
    time from the first one): body (y, z, pitch) (N, 3); hips, toes (N, legs, 2); toe colours
    (N, legs, 4); ground-force arrow tips (N, legs, 2), NaN while the toe is in the air; body
    size (length, height) [m]; apexes (stride, time [s], y, z); the target apex, if known."""

    time: npt.NDArray[np.float64]
    body: npt.NDArray[np.float64]
    hips: npt.NDArray[np.float64]
    toes: npt.NDArray[np.float64]
    toe_colours: npt.NDArray[np.float64]
    force_tips: npt.NDArray[np.float64]
    body_size: tuple[float, float]
    apexes: npt.NDArray[np.float64]
    target: Apex | None

    @property
    def duration(self) -> float:
        return float(self.time[-1]) if len(self.time) else 0.0


def _stamp(header) -> int:
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


def read_recorded_gait(bag: Path, target: Apex | None = None) -> RecordedGait:
    """Decode a bag's robot markers and apexes (`AnimationError` when it has no markers)."""
    from pronk_msgs.msg import ApexState
    from rclpy.serialization import deserialize_message
    from visualization_msgs.msg import MarkerArray

    summary = read_bag_summary(bag)
    names = {t.metadata.type: t.metadata.name for t in summary.topics if t.message_count}
    if MARKER_TYPE not in names:
        raise AnimationError(f"{bag} holds no {MARKER_TYPE} (recorded with the robot view off, "
                             "or before it existed): nothing to animate")
    wanted = [names[t] for t in (MARKER_TYPE, APEX_TYPE) if t in names]
    rows: list[tuple[int, list]] = []
    apexes: list[tuple[int, int, float, float]] = []
    size = (0.0, 0.0)
    classes = {MARKER_TYPE: MarkerArray, APEX_TYPE: ApexState}
    for message in read_messages(bag, topics=wanted):
        decoded = deserialize_message(message.data, classes[message.type_name])
        if message.type_name == APEX_TYPE:
            apexes.append((decoded.stride, _stamp(decoded.header), decoded.position,
                           decoded.height))
            continue
        for instant in _instants(decoded.markers):
            by_id = {(m.ns, m.id): m for m in instant}
            body = by_id[(BODY, 0)]
            size = (body.scale.x, body.scale.z)
            legs = sorted(i for ns, i in by_id if ns == LEGS)
            leg_lines = [by_id[(LEGS, i)].points for i in legs]
            toe_colours = [by_id[(TOES, i)].color for i in legs]
            arrows = [by_id.get((FORCES, i)) for i in legs]
            rows.append((_stamp(body.header), [
                (body.pose.position.x, body.pose.position.z,
                 pitch_from_quaternion(body.pose.orientation.y, body.pose.orientation.w)),
                [((a.x, a.z), (b.x, b.z)) for a, b in leg_lines],
                [(c.r, c.g, c.b, c.a) for c in toe_colours],
                [(a.points[1].x, a.points[1].z) if a is not None and a.action == a.ADD
                 and len(a.points) == 2 else (math.nan, math.nan) for a in arrows]]))
    rows.sort(key=lambda row: row[0])
    start = rows[0][0]
    lines = np.array([r[1][1] for r in rows], dtype=float)  # (N, legs, 2 ends, 2)
    apex_rows = np.array([(s, (t - start) * 1e-9, y, z) for s, t, y, z in sorted(apexes)],
                         dtype=float).reshape(-1, 4)
    return RecordedGait(time=np.array([(r[0] - start) * 1e-9 for r in rows]),
                        body=np.array([r[1][0] for r in rows], dtype=float),
                        hips=lines[:, :, 0, :], toes=lines[:, :, 1, :],
                        toe_colours=np.array([r[1][2] for r in rows], dtype=float),
                        force_tips=np.array([r[1][3] for r in rows], dtype=float),
                        body_size=size, apexes=apex_rows, target=target)


def _instants(markers: list) -> list[list]:
    """The instants of a MarkerArray, each starting at a body marker: one (a realtime run's) or
    a lockstep stride's every sample (`RobotMessages.encode_stride`)."""
    instants: list[list] = []
    for marker in markers:
        if marker.ns == BODY or not instants:
            instants.append([])
        instants[-1].append(marker)
    return instants


def frame_times(gait: RecordedGait, *, start: float = 0.0, duration: float | None = None,
                speed: float = 1.0, fps: float = 20.0) -> npt.NDArray[np.float64]:
    """Bag times [s] of the frames: round(duration * fps / speed) of them from ``start``."""
    if not (speed > 0.0 and fps > 0.0):
        raise AnimationError(f"speed and fps must be > 0, got {speed:g} and {fps:g}")
    if not 0.0 <= start < gait.duration:
        raise AnimationError(f"start {start:g} s lies outside the recording "
                             f"(0 to {gait.duration:.3f} s of markers)")
    if duration is None:
        duration = gait.duration - start
    if duration <= 0.0:
        raise AnimationError(f"duration must be > 0 s, got {duration:g}")
    count = round(duration * fps / speed)
    if count < 1:
        raise AnimationError(f"{duration:g} s at {fps:g} fps and speed {speed:g} make no frame")
    return start + np.arange(count) * speed / fps


def check_output(output: Path, bag: Path) -> str:
    """The writer for ``output``; refuse another format or a path over the bag's own files."""
    writer = WRITERS.get(output.suffix.lower())
    if writer is None:
        raise AnimationError(f"{output}: write a .gif or an .mp4")
    out, source = output.expanduser().resolve(), bag.expanduser().resolve()
    bag_dir = source if source.is_dir() else source.parent
    if out == source or out.parent == bag_dir or (source.is_dir() and out == bag_dir):
        raise AnimationError(f"{output} would be written among the bag's own files; "
                             "choose a path outside the bag (a subdirectory such as figures/ "
                             "is fine)")
    if writer == "ffmpeg" and not animation.writers.is_available("ffmpeg"):
        raise AnimationError("MP4 needs ffmpeg, which is not installed: install it "
                             "(apt-get install ffmpeg) or write a .gif")
    return writer


def _box(y: float, z: float, pitch: float, size: tuple[float, float]) -> npt.NDArray:
    half_l, half_h = 0.5 * size[0], 0.5 * size[1]
    corners = np.array([[half_l, half_h], [-half_l, half_h], [-half_l, -half_h],
                        [half_l, -half_h]])
    c, s = math.cos(pitch), math.sin(pitch)
    return corners @ np.array([[c, s], [-s, c]]) + [y, z]


def animate_gait(gait: RecordedGait, output: Path, times: npt.NDArray[np.float64], *,
                 speed: float = 1.0, fps: float = 20.0, writer: str = "pillow",
                 on_frame: Callable[[int, int], None] | None = None) -> Path:
    """Render one frame per bag time in ``times`` into ``output`` (GIF or MP4)."""
    fig, ax = plt.subplots(figsize=(8.0, 3.6))
    fig.subplots_adjust(left=0.08, right=0.98, bottom=0.14, top=0.9)
    ax.set_aspect("equal")
    ax.set_ylim(*VIEW_HEIGHT)
    ax.set_xlabel("y [m]")
    ax.set_ylabel("z [m]")
    ax.axhspan(VIEW_HEIGHT[0], 0.0, color="#8c6d46", alpha=0.35, zorder=0)
    ax.axhline(0.0, color="#73532e", linewidth=1.5, zorder=1)
    if gait.target is not None:
        ax.axhline(gait.target.height, color="tab:red", linestyle="--", linewidth=1.0,
                   label=f"target apex z* = {gait.target.height:g} m, "
                         f"y_dot* = {gait.target.speed:g} m/s")
    legs = gait.hips.shape[1]
    body = Polygon(_box(*gait.body[0], gait.body_size), closed=True, facecolor="#3359cc",
                   alpha=0.85, edgecolor="black", zorder=3)
    ax.add_patch(body)
    leg_lines = [ax.plot([], [], color="black", linewidth=2.0, zorder=2)[0] for _ in range(legs)]
    force_lines = [ax.plot([], [], color="#f28c00", linewidth=2.0, zorder=4)[0]
                   for _ in range(legs)]
    toes = ax.scatter(np.zeros(legs), np.zeros(legs), s=40, zorder=5, edgecolors="black")
    reached = ax.scatter([], [], marker="x", color="tab:red", zorder=4, label="apexes")
    title = ax.set_title("")
    ax.legend(loc="upper right", fontsize=8)

    def draw(k: int) -> list:
        t = float(times[k])
        i = max(int(np.searchsorted(gait.time, t, side="right")) - 1, 0)
        y, z, pitch = gait.body[i]
        body.set_xy(_box(y, z, pitch, gait.body_size))
        for leg in range(legs):
            hip, toe, tip = gait.hips[i, leg], gait.toes[i, leg], gait.force_tips[i, leg]
            leg_lines[leg].set_data([hip[0], toe[0]], [hip[1], toe[1]])
            force_lines[leg].set_data([toe[0], tip[0]], [toe[1], tip[1]])
        toes.set_offsets(gait.toes[i])
        toes.set_facecolors(gait.toe_colours[i])
        done = gait.apexes[gait.apexes[:, 1] <= t]
        reached.set_offsets(done[:, 2:4] if len(done) else np.empty((0, 2)))
        stride = int(done[-1, 0]) if len(done) else 0
        title.set_text(f"stride {stride}    t = {t:.2f} s    speed x{speed:g}")
        ax.set_xlim(y - VIEW_HALF_WIDTH, y + VIEW_HALF_WIDTH)
        return [body, *leg_lines, *force_lines, toes, reached, title]

    movie = animation.FuncAnimation(fig, draw, frames=len(times), blit=False)
    output.parent.mkdir(parents=True, exist_ok=True)
    movie.save(str(output), writer=animation.writers[writer](fps=fps), dpi=DPI,
               progress_callback=on_frame)
    plt.close(fig)
    return output
