"""The baseline table of docs/baselines.md from results.json files.

    python research/baseline_table.py out/baselines/*/results.json

One markdown row per file: preset, learner (with a baseline's settings), runs x trials and
seeds, the first trial whose mean over the runs is below 100 steps, the greedy last arrival per
run against the shortest route, the mean greedy in-band fraction, capped trials and the
training agent-steps per second (each run in one process).
"""

from __future__ import annotations

import sys
from pathlib import Path

from swarm_nf_ros.results import read_results


def _learner(data: dict[str, object]) -> str:
    name = str(data.get("learner", "fuzzy"))
    baseline = data.get("baseline")
    if not isinstance(baseline, dict):
        return "fuzzy actor-critic"
    config = data["config"]
    assert isinstance(config, dict)
    q0 = baseline["q_init"] if baseline["q_init"] is not None else config["learner"]["v_init"]
    extra = f", lambda {baseline['trace_decay']:g}" if name == "sarsa" else ""
    label = "Q-learning" if name == "qlearning" else "SARSA(lambda)"
    return f"{label} (alpha {baseline['alpha']:g}{extra}, Q init {q0:g})"


def main(argv: list[str] | None = None) -> int:
    paths = [Path(p) for p in (sys.argv[1:] if argv is None else argv)]
    print("| preset | learner | runs x trials (seeds) | first trial mean < 100 | greedy last "
          "arrival per run (shortest) | greedy in-band | capped trials | agent-steps/s |")
    print("|---|---|---|---|---|---|---|---|")
    for path in paths:
        data = read_results(path)
        runs = data["runs"]
        s = data["summary"]
        seeds = [r["seed"] for r in runs]
        arrivals = ["-" if a is None else str(a) for a in s["greedy_last_arrival"]]
        band = s["mean_greedy_in_band"]
        rate = s.get("agent_steps_per_s")
        print(
            f"| {data['scenario']} | {_learner(dict(data))} | {len(runs)} x "
            f"{len(runs[0]['episode_steps'])} ({min(seeds)}-{max(seeds)}) | "
            f"{s['first_episode_mean_below_100'] or 'never'} | {' '.join(arrivals)} "
            f"({max(s['shortest_steps'])}) | {'-' if band is None else f'{band:.2f}'} | "
            f"{s['capped_episodes']} | {'-' if rate is None else f'{rate:,.0f}'} |"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
