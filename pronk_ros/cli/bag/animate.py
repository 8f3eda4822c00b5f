"""Animate the recorded gait of a bag into a GIF (Pillow) or an MP4 (ffmpeg).

Draws the robot's recorded markers (/pronk/robot_markers): body, legs, toes coloured by
stance/flight/slip, ground, ground-force arrows, with the stride counter, the apexes reached and
the target apex height (from the scenario the bag was launched with, or --scenario). --start
and --duration are in bag seconds from the first marker; the video plays them at --speed, so it
has round(duration * fps / speed) frames. Needs no ROS graph; never writes among the bag's own
files. Exit 0 on success, 1 on a bag or option error.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pronk_ros.cli.arguments import non_negative_float, positive_float
from pronk_ros.core.errors import PronkError
from pronk_ros.core.scenario import load_scenario


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("bag", type=Path, help="bag directory (with metadata.yaml) or .mcap file")
    parser.add_argument("-o", "--output", type=Path, required=True,
                        help="the animation to write: NAME.gif or NAME.mp4")
    parser.add_argument("--start", type=non_negative_float, default=0.0, metavar="S",
                        help="start S bag seconds after the first marker (default 0)")
    parser.add_argument("--duration", type=positive_float, metavar="S",
                        help="animate S bag seconds (default: to the end)")
    parser.add_argument("--speed", type=positive_float, default=1.0, metavar="X",
                        help="bag seconds per video second (default 1)")
    parser.add_argument("--fps", type=positive_float, default=20.0, metavar="F",
                        help="frames per video second (default 20)")
    parser.add_argument("--scenario", help="scenario of the apex target (default: from the bag)")


def run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from pronk_ros.analysis.animation import (
        animate_gait,
        check_output,
        frame_times,
        read_recorded_gait,
    )
    from pronk_ros.analysis.recorded_run import SCENARIO_KEY
    from pronk_ros.bag.reader import read_bag_summary

    writer = check_output(args.output, args.bag)
    name = args.scenario or read_bag_summary(args.bag).metadata.custom_data.get(SCENARIO_KEY)
    target = load_scenario(name).target if name else None
    if target is None:
        print(f"pronk bag animate: {args.bag} does not say which scenario it ran: no apex "
              "target drawn (pass --scenario)", file=sys.stderr)
    gait = read_recorded_gait(args.bag, target)
    times = frame_times(gait, start=args.start, duration=args.duration, speed=args.speed,
                        fps=args.fps)
    with tqdm(total=len(times), unit="frame", desc="pronk bag animate",
              disable=None) as bar:
        animate_gait(gait, args.output, times, speed=args.speed, fps=args.fps, writer=writer,
                     on_frame=lambda i, n: bar.update(1))
    if not args.output.is_file():
        raise PronkError(f"{writer} wrote nothing to {args.output}")
    print(f"pronk bag animate: {args.output}: {len(times)} frames at {args.fps:g} fps, "
          f"bag time {times[0]:.3f} to {times[-1]:.3f} s at speed {args.speed:g}")
    return 0
