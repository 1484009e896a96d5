"""A sweep's wall time against today's pool: N cells of paper-a, start-up included.

    python benchmarks/bench_sweep.py [--cells 40] [--episodes 200] [--repeats 3] [--ray]
        [--overhead-tasks 200]

Each repeat runs, one after the other (interleaved, so that a change in the machine's load
falls on all of them alike), as fresh processes:

- ``pool``: ``swarm-nf train --scenario paper-a --runs N --episodes E --workers 2`` (seeds 0 to
  N - 1 over the forkserver pool);
- ``sweep``: ``swarm-nf sweep`` of one variant over the same seeds on the local Dask cluster of
  2 workers, into a fresh folder (its cells are checked to equal the pool's runs);
- with ``--ray``: the same cells as bare Ray tasks (``ray.init(num_cpus=2)``, one task per cell
  calling the sweep's cell function), to compare the engines on the same work.

It prints every wall time, the medians, and each one's ratio to the pool's (the target: the
sweep's at most 1.05). Then, per engine, the start-up (the engine and 2 workers that have
imported the runner) and the overhead per task (``--overhead-tasks`` tasks that return a cell's
worth of bytes, 240 kB, and do nothing else).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]
SWARM_NF = [sys.executable, "-c", "from swarm_nf_ros.cli import script; script()"]

RAY_CELLS = """
import json, sys
import ray
from swarm_nf_ros.sweep.cell import run_cell
from swarm_nf_ros.sweep.version import code_version
configs = json.loads(open(sys.argv[1]).read())
ray.init(num_cpus=2, include_dashboard=False, logging_level="ERROR", log_to_driver=False)
task = ray.remote(max_retries=2)(run_cell)
expected = code_version().identity()
results = ray.get([task.remote(c, expected) for c in configs])
ray.shutdown()
print(len(results))
"""

OVERHEAD = """
import sys, time

PAYLOAD = bytes(240_000)


def cell_sized(i):
    return PAYLOAD


def warm(i):
    import swarm_nf_ros.sweep.cell  # noqa: F401  (what a worker imports for a real cell)
    return i


def ray_side(n):
    t0 = time.perf_counter()
    import ray
    ray.init(num_cpus=2, include_dashboard=False, logging_level="ERROR", log_to_driver=False)
    ray.get([ray.remote(warm).remote(i) for i in range(2)])
    t1 = time.perf_counter()
    ray.get([ray.remote(cell_sized).remote(i) for i in range(n)])
    t2 = time.perf_counter()
    ray.shutdown()
    return t1 - t0, (t2 - t1) / n


def dask_side(n):
    t0 = time.perf_counter()
    from swarm_nf_ros.sweep.engine import open_engine
    with open_engine(None, 2) as engine:
        client = engine.client
        client.gather([client.submit(warm, i, pure=False) for i in range(2)])
        t1 = time.perf_counter()
        client.gather([client.submit(cell_sized, i, pure=False) for i in range(n)])
        t2 = time.perf_counter()
    return t1 - t0, (t2 - t1) / n


if __name__ == "__main__":
    side = ray_side if sys.argv[1] == "ray" else dask_side
    start, per = side(int(sys.argv[2]))
    print(f"{start:.3f} {per * 1000:.2f}")
"""


def _timed(argv: list[str], cwd: Path) -> float:
    t0 = time.perf_counter()
    proc = subprocess.run(argv, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                          text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"ERROR: {' '.join(argv[3:])} failed (exit {proc.returncode}): "
                         f"{proc.stderr.strip().splitlines()[-1:]}")
    return wall


def _same_runs(pool: Path, sweep: Path) -> None:
    runs = json.loads((pool / "results.json").read_text())["runs"]
    want = {r["seed"]: {k: v for k, v in r.items() if k != "wall_s"} for r in runs}
    got = {}
    for path in (sweep / "cells").glob("*.json"):
        run = json.loads(path.read_text())["run"]
        got[run["seed"]] = {k: v for k, v in run.items() if k != "wall_s"}
    if got != want:
        raise SystemExit("ERROR: the sweep's cells differ from the pool's runs")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--cells", type=int, default=40)
    p.add_argument("--episodes", type=int, default=200)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--ray", action="store_true", help="also the same cells as bare Ray tasks")
    p.add_argument("--overhead-tasks", type=int, default=200)
    args = p.parse_args(argv)
    tmp = Path(tempfile.mkdtemp(prefix="bench_sweep-"))
    spec = tmp / "bench.yaml"
    spec.write_text(json.dumps({"scenarios": ["paper-a"], "variants": {"base": []},
                                "seeds": {"from": 0, "count": args.cells},
                                "episodes": args.episodes}))
    sys.path.insert(0, str(HERE))
    from swarm_nf_ros.config import to_mapping
    from swarm_nf_ros.sweep.spec import load_spec

    configs = tmp / "configs.json"
    configs.write_text(json.dumps([to_mapping(c.config) for c in load_spec(spec).cells]))
    walls: dict[str, list[float]] = {"pool": [], "sweep": []}
    if args.ray:
        walls["ray"] = []
    print(f"{args.cells} cells of paper-a x {args.episodes} trials, 2 workers, "
          f"{args.repeats} repeat(s); load average {os.getloadavg()[0]:.1f} at the start")
    for k in range(args.repeats):
        pool = tmp / f"pool-{k}"
        walls["pool"].append(_timed([*SWARM_NF, "train", "--scenario", "paper-a", "--runs",
                                     str(args.cells), "--episodes", str(args.episodes),
                                     "--workers", "2", "--no-plots", "--quiet", "--out",
                                     str(pool)], tmp))
        out = tmp / f"sweep-{k}"
        walls["sweep"].append(_timed([*SWARM_NF, "sweep", str(spec), "--out", str(out),
                                      "--workers", "2", "--quiet"], tmp))
        _same_runs(pool, out)
        if args.ray:
            walls["ray"].append(_timed([sys.executable, "-c", RAY_CELLS, str(configs)], tmp))
        print("  repeat " + str(k + 1) + ": " + ", ".join(
            f"{name} {w[-1]:.2f} s" for name, w in walls.items()), flush=True)
    base = statistics.median(walls["pool"])
    print("| run | wall times (s) | median (s) | ratio to the pool |")
    print("|---|---|---|---|")
    for name, w in walls.items():
        med = statistics.median(w)
        print(f"| {name} | {' '.join(f'{x:.2f}' for x in w)} | {med:.2f} | {med / base:.3f} |")
    print(f"\nper engine: start-up (2 workers that imported the runner) and overhead per task "
          f"({args.overhead_tasks} tasks returning 240 kB); load average "
          f"{os.getloadavg()[0]:.1f}")
    print("| engine | start-up (s) | per task (ms) |")
    print("|---|---|---|")
    for engine in ["dask", *(["ray"] if args.ray else [])]:
        for _ in range(args.repeats):
            out = subprocess.run([sys.executable, "-c", OVERHEAD, engine,
                                  str(args.overhead_tasks)], cwd=tmp, capture_output=True,
                                 text=True)
            if out.returncode != 0:
                raise SystemExit(f"ERROR: {engine} overhead: {out.stderr.strip()[-300:]}")
            start, per = out.stdout.split()
            print(f"| {engine} | {float(start):.2f} | {float(per):.1f} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
