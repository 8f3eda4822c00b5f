"""Write one topic of a bag as CSV or JSON Lines: log_time, publish_time, then the fields.

Types installed here are decoded with rclpy; others (a bag from another tool or machine) from
the bag's own schema. CSV columns are named by field path (header.stamp.sec, values[0]);
--field selects field paths (repeatable). Without -o the rows go to stdout; with -o the file
appears only once the export is complete. On a terminal, stderr shows a progress bar.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from pronk_ros.bag.export import TopicExport

PROG = "pronk bag export"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from pronk_ros.bag.export import WRITERS

    parser.add_argument("bag", type=Path, help="bag directory (with metadata.yaml) or .mcap file")
    parser.add_argument("--topic", required=True, help="the topic to export, e.g. /pronk/apex")
    parser.add_argument("--format", choices=sorted(WRITERS), default="csv",
                        help="csv (flat columns, default) or jsonl (one JSON object a line)")
    parser.add_argument("--field", action="extend", nargs="+", default=[], metavar="a.b",
                        help="export only these field paths (repeatable)")
    parser.add_argument("-o", "--output", type=Path, metavar="FILE",
                        help="write to FILE instead of stdout")


def with_progress(export: TopicExport) -> TopicExport:
    """``export`` whose rows drive a progress bar on stderr when it is a terminal."""
    from dataclasses import replace

    from tqdm import tqdm

    rows = tqdm(export.rows, total=export.topic.message_count, unit="msg", leave=False,
                desc=export.topic.metadata.name, file=sys.stderr, disable=None)
    return replace(export, rows=rows)


def run(args: argparse.Namespace) -> int:
    from pronk_ros.bag.export import WRITERS, topic_export
    from pronk_ros.bag.protection import refuse_output_in_bag

    if args.output is not None:
        refuse_output_in_bag(args.bag, args.output)
    export = with_progress(topic_export(args.bag, args.topic, args.field))
    write = WRITERS[args.format]
    topic = export.topic.metadata
    if args.output is None:
        count = write(export, sys.stdout)
        sys.stdout.flush()  # a reader that left (`| head`) ends the verb quietly here
    else:
        target = args.output.expanduser().absolute()
        handle, temporary = tempfile.mkstemp(prefix=f".{target.name}.", dir=target.parent)
        try:
            with os.fdopen(handle, "w", encoding="utf-8", newline="") as stream:
                count = write(export, stream)
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(temporary, 0o666 & ~umask)  # mkstemp's 0600 is not what a user expects
            os.replace(temporary, target)
        finally:
            if os.path.exists(temporary):
                os.unlink(temporary)
    where = "stdout" if args.output is None else str(args.output)
    print(f"{PROG}: {count} messages of {topic.name} ({topic.type}, decoded with "
          f"{export.decoder.source}) to {where}", file=sys.stderr)
    return 0
