"""A recorded bag's size and write cost per chunk compression, from its own messages.

Reads every message of BAG into memory, then writes them again with ``BagWriter`` (the
recorder's writer: the same 64 KiB chunks) uncompressed (the baseline, in the same run), with
zstd and with lz4, with and without ``/swarm/markers``; prints each file's size and the writer's
CPU time per message, against the uncompressed write of the same messages.

    python benchmarks/bench_bag_compression.py BAG [--repeat 3]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

from swarm_nf_ros.bag.reader import BagReader
from swarm_nf_ros.bag.writer import COMPRESSIONS, BagWriter
from swarm_nf_ros.ros.names import MARKERS


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("bag", type=Path)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args(argv)
    reader = BagReader(args.bag)
    topics = reader.topics()
    messages = list(reader.messages())
    print(f"{args.bag}: {len(messages)} messages; CPU time of the writes, median of "
          f"{args.repeat}")
    print(f"{'markers':<8} {'compression':<11} {'size MiB':>9} {'/none':>6} {'us/msg':>7} "
          f"{'/none':>6}")
    with tempfile.TemporaryDirectory() as tmp:
        for markers in (True, False):
            kept = [m for m in messages if markers or m.topic != MARKERS]
            base_size = base_us = 0.0
            for compression in ("none", *[c for c in COMPRESSIONS if c != "none"]):
                times, size = [], 0
                for r in range(args.repeat):
                    name = f"{compression}-{markers}-{r}"
                    t = time.process_time()
                    writer = BagWriter(
                        tmp, name, reader.custom, compression=compression  # type: ignore[arg-type]
                    )
                    with writer as w:
                        for topic, (type_name, qos) in topics.items():
                            if markers or topic != MARKERS:
                                w.add_topic(topic, type_name, qos)
                        for m in kept:
                            w.write(m.topic, m.data, m.log_time)
                    times.append(time.process_time() - t)
                    size = (Path(tmp) / name / f"{name}_0.mcap").stat().st_size
                us = statistics.median(times) / len(kept) * 1e6
                if compression == "none":
                    base_size, base_us = size, us
                print(f"{'with' if markers else 'without':<8} {compression:<11} "
                      f"{size / 2**20:>9.1f} {size / base_size:>6.2f} {us:>7.2f} "
                      f"{us / base_us:>6.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
