"""An agent's cost to read /swarm/poses: rclpy deserializing the PoseArray into objects and
taking (x, y) from them, against reading the doubles out of the CDR bytes
(``convert.poses_from_cdr``, what the agents do), for N = 1 to 32 poses, in this run.

    python benchmarks/bench_poses.py [--number 2000]
"""

from __future__ import annotations

import argparse
import sys
import timeit

from geometry_msgs.msg import PoseArray
from rclpy.serialization import deserialize_message, serialize_message

from swarm_nf_ros.ros import convert


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--number", type=int, default=2000, help="reads per measurement")
    args = parser.parse_args(argv)
    print("| N | bytes | deserialized, us | from the bytes, us | ratio |")
    print("|---|---|---|---|---|")
    for n in (1, 2, 4, 8, 16, 32):
        msg = convert.poses_msg(123_400_000_000, tuple((0.5 * i, 36.0 - i) for i in range(n)))
        cdr = serialize_message(msg)

        def objects() -> object:
            return convert.poses_from_msg(deserialize_message(cdr, PoseArray))

        def raw() -> object:
            return convert.poses_from_cdr(cdr)

        t_obj = min(timeit.repeat(objects, number=args.number, repeat=3)) / args.number
        t_raw = min(timeit.repeat(raw, number=args.number, repeat=3)) / args.number
        print(f"| {n} | {len(cdr)} | {t_obj * 1e6:.1f} | {t_raw * 1e6:.1f} | {t_obj / t_raw:.0f} |")
    print("per agent and step; N agents each read the N poses, so a step costs N times this")
    return 0


if __name__ == "__main__":
    sys.exit(main())
