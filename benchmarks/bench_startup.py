"""Start-up of ``swarm-nf run`` with N agent processes to the first lockstep step.

    python benchmarks/bench_startup.py [--agents 8] [--repeats 5] [--against REV]

Each repeat starts the system as processes (world node + N agent nodes, no bag) for one short
episode and reads ``startup_s`` from its run.json (from the launch to the world's first step).
With ``--against REV`` the same runs alternate with a ``git worktree`` of REV, one after the
other, and the medians and their ratio are printed (above 1: this checkout starts faster). The
target is the first step within 3 s for 8 agent processes.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from bench_core import HERE, _worktree


def _run(source: Path, n: int, tmp: Path, k: int, domain_id: int) -> float:
    config = tmp / f"startup_{n}.yaml"
    config.write_text(json.dumps({
        "name": f"startup-{n}-agents",
        "world": {"starts": [[1 + 2 * i, 1] for i in range(n)],
                  "goals": [{"x": [36, 36], "y": [36, 36]}], "max_steps": 20},
        "rewards": {"swarm": n > 1},
    }))
    out = tmp / f"run_{k}"
    shutil.rmtree(out, ignore_errors=True)
    env = dict(os.environ, PYTHONPATH=str(source), ROS_DOMAIN_ID=str(domain_id),
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    cmd = [sys.executable, "-m", "swarm_nf_ros.cli", "run", "--config", str(config),
           "--episodes", "1", "--out", str(out), "--quiet", "--no-record"]
    code = subprocess.run(
        cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE
    ).returncode
    if code != 0:
        raise SystemExit(f"ERROR: swarm-nf run from {source} failed (exit {code}); logs in {out}")
    return float(json.loads((out / "run.json").read_text())["startup_s"])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agents", type=int, default=8)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--against", metavar="REV")
    args = parser.parse_args(argv)
    tmp = Path(tempfile.mkdtemp(prefix="bench_startup-"))
    tree = None
    try:
        sides = [("this checkout", HERE)]
        if args.against:
            tree, short = _worktree(args.against, tmp)
            sides = [(short, tree), ("this checkout", HERE)]
        times: dict[str, list[float]] = {label: [] for label, _ in sides}
        k = 0
        for _ in range(args.repeats):
            for label, source in sides:
                k += 1
                times[label].append(_run(source, args.agents, tmp, k, 150 + k % 50))
        print(f"start-up to the first step, {args.agents} agent processes, "
              f"{args.repeats} interleaved runs each (s)")
        for label, _ in sides:
            t = times[label]
            print(f"  {label:<14} median {statistics.median(t):.2f}  "
                  f"(min {min(t):.2f}, max {max(t):.2f})")
        if len(sides) == 2:
            old, new = (statistics.median(times[label]) for label, _ in sides)
            print(f"  ratio {old / new:.2f}")
    finally:
        if tree is not None:
            subprocess.run(["git", "-C", str(HERE), "worktree", "remove", "--force", str(tree)],
                           check=False)
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
