"""Cost of writing one message into a bag: the project's MCAP writer against the ``mcap`` library's.

Both write the same messages (the sizes and topic mix of a one-agent run: /clock, poses, reward,
action, diagnostics; 64 KiB chunks, no compression) to a file in a temporary folder; the figures
are microseconds of CPU per message and their ratio, measured in this run, with the median of
``--repeat`` rounds each.

    python benchmarks/bench_bag_write.py [--messages 100000] [--repeat 5]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from mcap.writer import CompressionType, Writer

from swarm_nf_ros.bag.mcap_file import CHUNK_SIZE, McapFile

SIZES = [12, 84, 52, 76, 204]
"""CDR sizes of /clock, poses, reward, action and diagnostics (mean) in a one-agent run's bag."""


def _library(path: Path, payloads: list[bytes], channels: list[int]) -> float:
    with open(path, "wb") as fh:
        writer = Writer(fh, chunk_size=CHUNK_SIZE, compression=CompressionType.NONE)
        writer.start(profile="ros2", library="bench")
        schema = writer.register_schema(name="pkg/msg/T", encoding="ros2msg", data=b"")
        ids = [writer.register_channel(topic=f"/t{i}", message_encoding="cdr", schema_id=schema)
               for i in range(len(SIZES))]
        t0 = time.process_time()
        for k, (data, ch) in enumerate(zip(payloads, channels)):
            writer.add_message(ids[ch], log_time=k, data=data, publish_time=k, sequence=k)
        writer.finish()  # type: ignore[no-untyped-call]
        return time.process_time() - t0


def _ours(path: Path, payloads: list[bytes], channels: list[int]) -> float:
    with open(path, "wb") as fh:
        out = McapFile(fh, profile="ros2", library="bench")
        schema = out.add_schema("pkg/msg/T", "ros2msg", b"")
        ids = [out.add_channel(f"/t{i}", "cdr", schema, {}) for i in range(len(SIZES))]
        t0 = time.process_time()
        for k, (data, ch) in enumerate(zip(payloads, channels)):
            out.add_message(ids[ch], k, k, data)
        out.finish()
        return time.process_time() - t0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--messages", type=int, default=100_000)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args(argv)
    channels = [k % len(SIZES) for k in range(args.messages)]
    payloads = [bytes(SIZES[ch]) for ch in channels]
    lib, ours = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.repeat):  # interleaved
            lib.append(_library(Path(tmp) / f"lib{r}.mcap", payloads, channels))
            ours.append(_ours(Path(tmp) / f"ours{r}.mcap", payloads, channels))
    per = 1e6 / args.messages
    lib_us, ours_us = statistics.median(lib) * per, statistics.median(ours) * per
    print(f"{args.messages} messages, median of {args.repeat} interleaved rounds, CPU us/message")
    print(f"mcap library Writer: {lib_us:6.2f} us")
    print(f"swarm_nf_ros McapFile: {ours_us:6.2f} us")
    print(f"library / ours: {lib_us / ours_us:.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
