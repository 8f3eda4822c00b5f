"""Write sample messages into a bag until killed; print `flushed N` whenever N reached the file.

Usage: python crash_writer.py BAG_DIR FLUSH_INTERVAL_S COMPRESSION [SPLIT_SIZE_BYTES]
"""

from __future__ import annotations

import sys
from pathlib import Path

from bag_samples import add_sample_topics, write_samples

from pronk_ros.bag.writer import BagWriter


def main(argv: list[str]) -> None:
    bag, interval, compression = Path(argv[0]), float(argv[1]), argv[2]
    split = int(argv[3]) if len(argv) > 3 else None
    writer = BagWriter(bag, compression=compression, flush_interval_s=interval,
                       split_size_bytes=split)
    add_sample_topics(writer)
    announced = 0
    i = 0
    while True:
        write_samples(writer, 1, start=i)
        i += 1
        flushed = writer.flushed_message_count
        if flushed != announced:
            announced = flushed
            print(f"flushed {flushed}", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
