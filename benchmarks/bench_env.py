"""Agent-steps per second of the learners on the grid, through the headless runner and through
the PettingZoo env, measured in one process with the cases interleaved.

    python benchmarks/bench_env.py [--scenario paper-b-individual] [--trials 40] [--repeats 3]

Cases, each from fresh learners of seed 0 for ``--trials`` trials (capped at 2000 steps):

* fuzzy, headless: :func:`swarm_nf_ros.train.run_episode` on the world class (what
  ``swarm-nf train`` runs), the reference of the ratios;
* fuzzy, env: the same episodes (``tests/env/test_episode.py``) through ``parallel_env``, with
  :func:`swarm_nf_ros.env.episode.run_env_episode`: the adapter's cost;
* qlearning, sarsa: the tabular baselines through the env, as ``--learner`` runs them.

Best of ``--repeats`` per case; the ratio is the reference's time per agent-step over the case's
(above 1: faster than the fuzzy learner's headless runner).
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

from swarm_nf_ros.baselines.runner import make_learners
from swarm_nf_ros.config import BaselineConfig, ScenarioConfig
from swarm_nf_ros.env.episode import run_env_episode
from swarm_nf_ros.env.parallel import SwarmParallelEnv
from swarm_nf_ros.scenarios import resolve
from swarm_nf_ros.train import make_run, run_episode


def _fuzzy_headless(scenario: ScenarioConfig, trials: int) -> int:
    world, learners = make_run(scenario, 0)
    return sum(run_episode(world, learners).travelling_agent_steps for _ in range(trials))


def _fuzzy_env(scenario: ScenarioConfig, trials: int) -> int:
    _, learners = make_run(scenario, 0)
    env = SwarmParallelEnv(scenario)
    return sum(run_env_episode(env, learners).travelling_agent_steps for _ in range(trials))


def _tabular(algorithm: str) -> Callable[[ScenarioConfig, int], int]:
    def run(scenario: ScenarioConfig, trials: int) -> int:
        baseline = BaselineConfig(algorithm, alpha=0.5)  # type: ignore[arg-type]
        learners = make_learners(scenario, baseline, 0)
        env = SwarmParallelEnv(scenario)
        return sum(run_env_episode(env, learners).travelling_agent_steps for _ in range(trials))

    return run


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenario", default="paper-b-individual")
    p.add_argument("--trials", type=int, default=40)
    p.add_argument("--repeats", type=int, default=3)
    args = p.parse_args(argv)
    scenario = resolve(args.scenario, None, ["world.max_steps=2000"])
    cases: dict[str, Callable[[ScenarioConfig, int], int]] = {
        "fuzzy, headless runner": _fuzzy_headless,
        "fuzzy, through the env": _fuzzy_env,
        "qlearning, through the env": _tabular("qlearning"),
        "sarsa, through the env": _tabular("sarsa"),
    }
    best: dict[str, float] = {}
    steps: dict[str, int] = {}
    for _ in range(args.repeats):
        for name, case in cases.items():
            t0 = time.perf_counter()
            steps[name] = case(scenario, args.trials)
            per_step = (time.perf_counter() - t0) / steps[name]
            best[name] = min(best.get(name, per_step), per_step)
    reference = best["fuzzy, headless runner"]
    print(f"{args.scenario}, {args.trials} trials from seed 0, best of {args.repeats}")
    print("| case | agent-steps | agent-steps/s | ratio to fuzzy, headless |")
    print("|---|---|---|---|")
    for name in cases:
        print(f"| {name} | {steps[name]} | {1 / best[name]:,.0f} | {reference / best[name]:.2f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
