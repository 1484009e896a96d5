"""Does a recorded run lose messages under load? Two recorded runs at once, repeated.

Each try starts ``--busy`` busy loops and two ``swarm-nf run`` processes at once (paper-b-swarm,
``--episodes`` trials capped at 400 steps, each recorded, on domains of their own), waits for
both and counts, in each bag, the poses and clocks against the steps run.json reports (one pose
and one clock per step, and one more per episode start). It prints one line per bag and a total;
the exit code is 1 if any bag misses a message. docs/bags.md quotes its figures.

    python benchmarks/load_recorded_runs.py [--tries 3] [--episodes 60] [--busy 2]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from swarm_nf_ros.bag.reader import BagReader
from swarm_nf_ros.ros.names import CLOCK, POSES


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tries", type=int, default=3)
    parser.add_argument("--episodes", type=int, default=60)
    parser.add_argument("--busy", type=int, default=2, help="busy loops beside the runs")
    parser.add_argument("--domain", type=int, default=80, help="first ROS domain id")
    args = parser.parse_args(argv)
    missing_total = bags = 0
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        for k in range(args.tries):
            loops = [subprocess.Popen([sys.executable, "-c", "while True: pass"])
                     for _ in range(args.busy)]
            try:
                runs = []
                for j in range(2):
                    name = f"t{k}r{j}"
                    env = {**os.environ, "ROS_DOMAIN_ID": str(args.domain + 2 * k + j)}
                    runs.append((name, subprocess.Popen(
                        [sys.executable, "-m", "swarm_nf_ros.cli", "run", "--scenario",
                         "paper-b-swarm", "--episodes", str(args.episodes), "--set",
                         "world.max_steps=400", "--bag-root", str(root / "bags"), "--bag-name",
                         name, "--quiet", "--no-eval", "--out", str(root / name)],
                        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)))
                for name, proc in runs:
                    proc.wait()
                    report = json.loads((root / name / "run.json").read_text())
                    expected = sum(e["steps"] for e in report["episodes"]) + len(
                        report["episodes"])
                    counts = {POSES: 0, CLOCK: 0}
                    for msg in BagReader(root / "bags" / name).messages():
                        if msg.topic in counts:
                            counts[msg.topic] += 1
                    missing = sum(expected - n for n in counts.values())
                    missing_total += missing
                    bags += 1
                    print(f"try {k} {name}: exit {proc.returncode}, {expected} steps, poses "
                          f"{counts[POSES]}, clocks {counts[CLOCK]}, missing {missing}, "
                          f"{report['steps_per_s']} steps/s", flush=True)
            finally:
                for loop in loops:
                    loop.kill()
                    loop.wait()
    print(f"{bags} bags, {missing_total} messages missing")
    return 1 if missing_total else 0


if __name__ == "__main__":
    sys.exit(main())
