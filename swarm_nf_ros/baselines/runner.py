"""One run of a tabular baseline through :func:`swarm_nf_ros.env.parallel_env`, recorded as a
results.json run (:class:`swarm_nf_ros.results.RunRecord`) like the fuzzy learner's, so that
``swarm-nf compare`` draws them together. ``swarm_nf_ros.train.train`` runs many in parallel.

Seeding is the fuzzy runner's: run r has seed + r and agent i draws from stream 1 + i of it
(:mod:`swarm_nf_ros.seeding`).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from swarm_nf_ros.baselines.tabular import TabularLearner, make_tabular
from swarm_nf_ros.config import BaselineConfig, ScenarioConfig
from swarm_nf_ros.env.episode import evaluate_env_greedy, run_env_episode
from swarm_nf_ros.env.parallel import SwarmParallelEnv
from swarm_nf_ros.errors import ConfigError
from swarm_nf_ros.results import RunRecord, run_record
from swarm_nf_ros.seeding import agent_rng, run_seed
from swarm_nf_ros.results import ProgressFn

__all__ = ["check_baseline", "train_baseline_run"]


def check_baseline(scenario: ScenarioConfig, baseline: BaselineConfig) -> None:
    """:class:`ConfigError` for a scenario the tabular learners cannot run."""
    name = baseline.algorithm
    if scenario.world.space != "grid":
        raise ConfigError(f"{name}: the tabular baselines need world.space: grid (their state "
                          f"is the agent's cell), got {scenario.world.space}")
    if scenario.learner.inputs != "position":
        raise ConfigError(f"{name}: the tabular baselines need learner.inputs: position, got "
                          f"{scenario.learner.inputs}")
    exp = scenario.experiment
    if exp.pretrain is not None or exp.init_from is not None:
        raise ConfigError(f"{name}: experiment.pretrain and init_from load fuzzy learners; a "
                          f"baseline starts from fresh tables")


def make_learners(
    scenario: ScenarioConfig, baseline: BaselineConfig, seed: int
) -> list[TabularLearner]:
    w = scenario.world
    return [make_tabular(baseline, scenario.learner, w.width, w.height, agent_rng(seed, i))
            for i in range(w.n_agents)]


def train_baseline_run(
    scenario: ScenarioConfig,
    run_index: int,
    out_dir: Path | None = None,
    progress: ProgressFn | None = None,
    *,
    baseline: BaselineConfig,
) -> RunRecord:
    """One run: its episodes through the env, then one greedy episode from the starts."""
    check_baseline(scenario, baseline)
    t0 = time.perf_counter()
    exp = scenario.experiment
    seed = run_seed(exp.seed, run_index)
    env = SwarmParallelEnv(scenario)
    env.reset(seed=seed)
    learners = make_learners(scenario, baseline, seed)
    for learner in learners:
        learner.learning = exp.learning
    recorded = set(exp.route_episodes) | {exp.episodes}
    steps: list[int] = []
    in_band: list[float | None] = []
    routes: dict[str, Any] = {}
    capped = agent_steps = 0
    for episode in range(1, exp.episodes + 1):
        ep = run_env_episode(env, learners, greedy=exp.greedy, record_route=episode in recorded)
        steps.append(ep.steps)
        capped += ep.capped
        agent_steps += ep.travelling_agent_steps
        in_band.append(ep.in_band_fraction)
        if ep.route is not None:
            routes[str(episode)] = ep.route
        if progress is not None:
            progress(ep.steps)
    greedy = evaluate_env_greedy(env, learners)  # argmax of Q, learning off, on copies
    return run_record(
        seed=seed,
        episode_steps=steps,
        capped=capped,
        episode_in_band=in_band,
        greedy=greedy,
        fuzzy=[],
        growth=[[] for _ in learners],
        routes=routes,
        wall_s=round(time.perf_counter() - t0, 3),
        agent_steps=agent_steps,
    )
