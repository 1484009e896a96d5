"""The screen that chose the tabular baselines' learning rate and initial Q (docs/baselines.md).

    python research/baseline_screen.py --out out/baselines/screen

Every (algorithm, alpha, Q init) on each of paper-a, paper-b-individual and paper-b-swarm, on
seeds of their own (default 100-101, never the reported 0-9), a few hundred trials each. Prints
one markdown row per variant: the mean steps per trial over the screen's trials (the area under
the learning curve: lower is faster learning), the first trial whose mean over the runs is below
100, and the greedy last arrival per run. Per preset and algorithm the variant with the lowest
mean steps per trial is chosen (marked).
"""

from __future__ import annotations

import argparse
import itertools
import json
import statistics
from pathlib import Path

from swarm_nf_ros.config import BaselineConfig
from swarm_nf_ros.scenarios import resolve
from swarm_nf_ros.train import train

PRESETS = ("paper-a", "paper-b-individual", "paper-b-swarm")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--seed", type=int, default=100)
    p.add_argument("--runs", type=int, default=2)
    p.add_argument("--episodes", type=int, default=500)
    p.add_argument("--alphas", type=float, nargs="+", default=[0.1, 0.3, 0.5, 1.0])
    p.add_argument("--algorithms", nargs="+", default=["qlearning", "sarsa"])
    p.add_argument("--presets", nargs="+", default=list(PRESETS))
    p.add_argument("--workers", type=int, default=2)
    args = p.parse_args(argv)
    rows: list[tuple[str, str, float, float, float, int | None, list[int | None]]] = []
    for name, algorithm in itertools.product(args.presets, args.algorithms):
        scenario = resolve(name, None, [], episodes=args.episodes, runs=args.runs, seed=args.seed)
        for alpha, q_init in itertools.product(args.alphas, (0.0, scenario.learner.v_init)):
            baseline = BaselineConfig(  # type: ignore[arg-type]
                algorithm=algorithm, alpha=alpha, q_init=q_init
            )
            folder = args.out / f"{name}-{algorithm}-a{alpha:g}-q{q_init:g}"
            done = folder / "results.json"
            if done.exists():
                results = json.loads(done.read_text())
            else:
                results = dict(train(scenario, folder, args.workers, baseline=baseline))
            runs = results["runs"]
            mean = statistics.fmean(s for r in runs for s in r["episode_steps"])
            s = results["summary"]
            rows.append((name, algorithm, alpha, q_init, mean,
                         s["first_episode_mean_below_100"], s["greedy_last_arrival"]))
            print(f"  {name} {algorithm} alpha {alpha:g} Q init {q_init:g}: {mean:.0f}", flush=True)
    best = {}
    for row in rows:
        key = (row[0], row[1])
        if key not in best or row[4] < best[key][4]:
            best[key] = row
    print(f"\n{args.runs} runs x {args.episodes} trials, seeds {args.seed}-"
          f"{args.seed + args.runs - 1}; {len(rows)} variants\n")
    print("| preset | algorithm | alpha | Q init | mean steps per trial | first trial mean < 100 "
          "| greedy last arrival per run |")
    print("|---|---|---|---|---|---|---|")
    for row in rows:
        name, algorithm, alpha, q_init, mean, first, greedy = row
        mark = " **(chosen)**" if best[(name, algorithm)] is row else ""
        print(f"| {name} | {algorithm} | {alpha:g} | {q_init:g} | {mean:.0f}{mark} | "
              f"{first if first is not None else 'never'} | {greedy} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
