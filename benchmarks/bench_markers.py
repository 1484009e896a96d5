"""What a frame of /swarm/markers costs the world node: the scene's shapes, then their CDR.

Baseline, in the same run: the same shapes as ``visualization_msgs`` message objects
(``convert.markers_msg``) serialized by rclpy (``serialize_message``), which is what publishing
the message object costs before DDS. Measured: ``convert.markers_cdr``, the bytes the world
publishes. Both give the same bytes (tests/ros/test_convert.py).

    python benchmarks/bench_markers.py [--scenario paper-b-swarm] [--frames 2000] [--repeat 5]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

from rclpy.serialization import serialize_message

from swarm_nf_ros.ros import convert
from swarm_nf_ros.ros.markers import _CONSTANT
from swarm_nf_ros.ros.scene import Scene
from swarm_nf_ros.scenarios import resolve


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="paper-b-swarm")
    parser.add_argument("--frames", type=int, default=2000)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args(argv)
    sc = resolve(args.scenario, None, [])
    scene = Scene(sc.world, sc.rewards)
    positions = [(1.0 + i, 2.0 + i) for i in range(scene.n)]
    for k in range(30):
        scene.step([(x + k % 3, y) for x, y in positions])
    shapes = scene.frame(positions)

    def per_frame(fn: object) -> float:
        runs = []
        for _ in range(args.repeat):
            t = time.perf_counter()
            for i in range(args.frames):
                fn(i)  # type: ignore[operator]
            runs.append((time.perf_counter() - t) / args.frames * 1e6)
        return statistics.median(runs)

    frame = per_frame(lambda i: scene.frame(positions))
    objects = per_frame(lambda i: serialize_message(convert.markers_msg(i, shapes)))
    cdr = per_frame(lambda i: convert.markers_cdr(i, shapes, _CONSTANT))
    size = len(convert.markers_cdr(0, shapes, _CONSTANT))
    print(f"{args.scenario}: {scene.n} agents, {len(shapes)} markers, {size} bytes a frame; "
          f"median of {args.repeat} x {args.frames} frames, us a frame")
    print(f"  the scene's shapes (Scene.frame):              {frame:8.1f}")
    print(f"  message objects + serialize_message (baseline): {objects:8.1f}")
    print(f"  markers_cdr (what the world publishes):         {cdr:8.1f}")
    print(f"  ratio baseline / markers_cdr:                   {objects / cdr:8.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
