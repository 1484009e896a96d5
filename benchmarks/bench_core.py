"""Speed of the learning core and the headless runner, optionally against another revision.

    python benchmarks/bench_core.py                       # this checkout only
    python benchmarks/bench_core.py --against 39461dc     # and the same benchmarks on REV
    python benchmarks/bench_core.py --against 39461dc --full   # plus the 10 x 2000 presets

Every figure is measured by the same code on both sides: each runs in a fresh interpreter that
imports ``swarm_nf_ros`` from this checkout or from a ``git worktree`` of REV (built in place if
it has compiled parts), one after the other and alternating, ``--repeats`` times; the best of the
repeats is printed with the ratio REV / this checkout (above 1: this checkout is faster). Single
timings on a shared machine vary by 10-40%; the interleaving keeps both sides under the same load.

Figures:

* learner step: one ``act`` + ``update`` (Eq. 1-12) on a net of 9, 400 and 3025 rules. Grid:
  Table I, a walk over the cells (inputs repeat). Continuous: the Section 3.2 learner (sigma 0.5,
  combined moves), membership functions 0.7 apart, unit moves in random directions (no growth
  while timing); the mean number of rules in the window is printed beside it.
* paper-a: one run of 2000 trials, one process.
* paper-II-swarm: 2 runs x 300 trials over the cores.
* with ``--full``: paper-a and paper-II-swarm, 10 runs x 2000 trials over the cores.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parents[1]

# --- the benchmarks (run inside a worker, against whichever swarm_nf_ros it imported) ---------


def _grid_learner(k: int) -> tuple[Any, list[tuple[float, float]]]:
    import numpy as np

    from swarm_nf_ros.config import LearnerConfig
    from swarm_nf_ros.core.actor_critic import FuzzyActorCritic

    side = max(2, round(math.sqrt(k)))
    learner = FuzzyActorCritic(LearnerConfig(), 2, np.random.default_rng(0))
    for x in range(1, side + 1):
        for y in range(1, side + 1):
            learner.reset((float(x), float(y)))
    rng = np.random.default_rng(1)
    moves = ((0, 1), (0, -1), (-1, 0), (1, 0))
    px = py = side // 2 or 1
    path = []
    for m in rng.integers(0, 4, 40_000):
        px = min(max(px + moves[m][0], 1), side)
        py = min(max(py + moves[m][1], 1), side)
        path.append((float(px), float(py)))
    return learner, path


def _continuous_learner(k: int) -> tuple[Any, list[tuple[float, float]]]:
    import numpy as np

    from swarm_nf_ros.core.actor_critic import FuzzyActorCritic
    from swarm_nf_ros.scenarios import TABLE_II

    side = max(2, round(math.sqrt(k)))
    spacing = 0.7  # just over the growth distance at sigma 0.5, F 0.4
    learner = FuzzyActorCritic(TABLE_II, 2, np.random.default_rng(0))
    for i in range(side):
        learner.reset((i * spacing, i * spacing))
    extent = (side - 1) * spacing
    rng = np.random.default_rng(1)
    px = py = extent / 2
    path = []
    for angle in rng.uniform(0, 2 * math.pi, 10_000):
        px = min(max(px + math.cos(angle), 0.0), extent)
        py = min(max(py + math.sin(angle), 0.0), extent)
        path.append((px, py))
    return learner, path


def bench_learner(space: str, k: int) -> dict[str, float]:
    learner, path = (_grid_learner if space == "grid" else _continuous_learner)(k)
    rules = learner.net.n_rules
    window = sum(len(learner.net.activation(x).rules) for x in path[:500]) / 500
    learner.reset(path[0])
    act, update = learner.act, learner.update
    t0 = time.perf_counter()
    for x in path[1:]:
        act()
        update(0.0, x, False)
    dt = time.perf_counter() - t0
    assert learner.net.n_rules == rules, "the net grew while timing"
    return {"us": dt / (len(path) - 1) * 1e6, "rules": rules, "window": window}


def _scenario(name: str, runs: int, episodes: int) -> Any:
    from swarm_nf_ros.config import apply_overrides, parse_override
    from swarm_nf_ros.scenarios import get_scenario

    return apply_overrides(
        get_scenario(name),
        [parse_override(f"experiment.runs={runs}"),
         parse_override(f"experiment.episodes={episodes}")],
    )


def bench_run(name: str, runs: int, episodes: int) -> dict[str, float]:
    from swarm_nf_ros.train import train, train_run

    scenario = _scenario(name, runs, episodes)
    t0 = time.perf_counter()
    if runs == 1:
        records = [train_run(scenario, 0)]
    else:
        records = train(scenario)["runs"]
    dt = time.perf_counter() - t0
    agent_steps = sum(sum(r["episode_steps"]) for r in records) * scenario.world.n_agents
    return {"s": dt, "agent_steps": agent_steps, "us_per_agent_step": dt / agent_steps * 1e6}


BENCHMARKS: dict[str, tuple[str, Callable[[], dict[str, float]]]] = {
    f"learner-{space}-{k}": (f"learner step, {space}, {k} rules (us)",
                             lambda space=space, k=k: bench_learner(space, k))
    for space in ("grid", "continuous") for k in (9, 400, 3025)
}
BENCHMARKS["paper-a-1x2000"] = (
    "paper-a, 1 run x 2000 trials (s)", lambda: bench_run("paper-a", 1, 2000)
)
BENCHMARKS["paper-II-swarm-2x300"] = (
    "paper-II-swarm, 2 runs x 300 trials (s)", lambda: bench_run("paper-II-swarm", 2, 300)
)
FULL = {
    "paper-a-10x2000": (
        "paper-a, 10 runs x 2000 trials (s)", lambda: bench_run("paper-a", 10, 2000)
    ),
    "paper-II-swarm-10x2000": (
        "paper-II-swarm, 10 runs x 2000 trials (s)", lambda: bench_run("paper-II-swarm", 10, 2000)
    ),
}
BENCHMARKS.update(FULL)


def _headline(name: str, result: dict[str, float]) -> float:
    return result["us"] if name.startswith("learner") else result["s"]


# --- the driver -------------------------------------------------------------------------------


def _worker(name: str, source: str) -> int:
    sys.path.insert(0, source)
    import swarm_nf_ros

    where = Path(swarm_nf_ros.__file__).resolve()
    if not where.is_relative_to(Path(source).resolve()):
        raise SystemExit(f"ERROR: imported swarm_nf_ros from {where}, not from {source}")
    print(json.dumps(BENCHMARKS[name][1]()))
    return 0


def _run_worker(name: str, source: Path) -> dict[str, float]:
    env = dict(os.environ, PYTHONPATH=str(source), PYTHONDONTWRITEBYTECODE="1")
    out = subprocess.run(
        [sys.executable, __file__, "--worker", name, "--source", str(source)],
        env=env, capture_output=True, text=True, check=False,
    )
    if out.returncode != 0:
        raise SystemExit(f"ERROR: {name} on {source} failed:\n{out.stderr.strip()}")
    return dict(json.loads(out.stdout.strip().splitlines()[-1]))


def _worktree(rev: str, root: Path) -> tuple[Path, str]:
    sha = subprocess.run(
        ["git", "-C", str(HERE), "rev-parse", "--short", rev], capture_output=True, text=True
    )
    if sha.returncode != 0:
        raise SystemExit(f"ERROR: --against {rev}: not a revision of {HERE}")
    short = sha.stdout.strip()
    tree = root / f"rev-{short}"
    subprocess.run(
        ["git", "-C", str(HERE), "worktree", "add", "--detach", "--quiet", str(tree), short],
        check=True,
    )
    if (tree / "swarm_nf_ros" / "core" / "_learner.pyx").exists():
        subprocess.run(
            [sys.executable, "setup.py", "--quiet", "build_ext", "--inplace"],
            cwd=tree, check=True, capture_output=True,
        )
    return tree, short


def _fmt(name: str, result: dict[str, float]) -> str:
    value = _headline(name, result)
    text = f"{value:.3f}" if value < 100 else f"{value:.1f}"
    if "window" in result:
        text += f" [{result['window']:.0f} in window]"
    return text


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--against", metavar="REV", help="also run every benchmark on REV")
    parser.add_argument("--repeats", type=int, default=3, help="runs per figure and side")
    parser.add_argument("--full", action="store_true", help="also the 10 x 2000 presets")
    parser.add_argument("--only", nargs="*", help="just these figures (names as in the table)")
    parser.add_argument("--worker", help=argparse.SUPPRESS)
    parser.add_argument("--source", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker:
        return _worker(args.worker, args.source)

    names = [n for n in BENCHMARKS if args.full or n not in FULL]
    if args.only:
        unknown = sorted(set(args.only) - set(BENCHMARKS))
        if unknown:
            known = ", ".join(BENCHMARKS)
            raise SystemExit(f"ERROR: --only {unknown[0]}: unknown (known: {known})")
        names = [n for n in BENCHMARKS if n in args.only]
    head = subprocess.run(["git", "-C", str(HERE), "rev-parse", "--short", "HEAD"],
                          capture_output=True, text=True).stdout.strip() or "?"
    dirty = subprocess.run(
        ["git", "-C", str(HERE), "status", "--porcelain", "--untracked-files=no"],
        capture_output=True, text=True,
    ).stdout.strip()
    here = f"{head}{'+changes' if dirty else ''}"
    print(f"python {sys.version.split()[0]}, {os.cpu_count()} cores, best of {args.repeats} "
          f"interleaved runs per figure")
    tmp = Path(tempfile.mkdtemp(prefix="bench_core-"))
    tree: Path | None = None
    try:
        sides: list[tuple[str, Path]] = [(here, HERE)]
        if args.against:
            tree, short = _worktree(args.against, tmp)
            sides = [(short, tree), (here, HERE)]
        header = f"{'figure':<44}" + "".join(f"{label:>26}" for label, _ in sides)
        print(header + (f"{'ratio':>8}" if len(sides) == 2 else ""))
        for name in names:
            best: dict[str, dict[str, float]] = {}
            for _ in range(args.repeats):
                for label, source in sides:
                    result = _run_worker(name, source)
                    if label not in best or _headline(name, result) < _headline(name, best[label]):
                        best[label] = result
            line = f"{BENCHMARKS[name][0]:<44}" + "".join(
                f"{_fmt(name, best[label]):>26}" for label, _ in sides
            )
            if len(sides) == 2:
                old, new = (_headline(name, best[label]) for label, _ in sides)
                line += f"{old / new:>8.2f}"
            print(line, flush=True)
    finally:
        if tree is not None:
            subprocess.run(["git", "-C", str(HERE), "worktree", "remove", "--force", str(tree)],
                           check=False)
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
