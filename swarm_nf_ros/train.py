"""The headless runner: R independent runs of E episodes, in parallel over the cores.

A run is seeded by ``seed + r``; its world and each agent draw from streams spawned from that seed
(:mod:`swarm_nf_ros.seeding`), so a run's results depend on its seed alone, never on the number
of workers or on which process ran it.
"""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import functools
import multiprocessing as mp
import os
import statistics
import threading
import time
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from swarm_nf_ros.config import BaselineConfig, ScenarioConfig, to_mapping
from swarm_nf_ros.core.actor_critic import FuzzyActorCritic
from swarm_nf_ros import episode
from swarm_nf_ros.core.observation import input_size
from swarm_nf_ros.episode import WorldStepper
from swarm_nf_ros.errors import ConfigError
from swarm_nf_ros.progress import episode_progress
from swarm_nf_ros.results import (
    EpisodeResult,
    PretrainRecord,
    ProgressFn,
    Results,
    RunRecord,
    Summary,
    run_record,
    write_results,
)
from swarm_nf_ros.scenarios import get_scenario
from swarm_nf_ros.seeding import agent_rng, run_seed
from swarm_nf_ros.world import SwarmWorld, make_world

__all__ = [
    "EpisodeResult",
    "evaluate_greedy",
    "evaluate_saved",
    "learner_path",
    "make_run",
    "run_episode",
    "summarize",
    "train",
    "train_run",
]

T = TypeVar("T")

def make_run(
    scenario: ScenarioConfig, seed: int
) -> tuple[SwarmWorld, list[FuzzyActorCritic]]:
    """The world and fresh learners of one run, each on its own stream of ``seed``."""
    env = make_world(scenario.world, scenario.rewards, scenario.learner.gamma)
    env.reset(seed=np.random.SeedSequence(seed, spawn_key=(0,)))
    learners = [
        FuzzyActorCritic(scenario.learner, input_size(scenario.learner.inputs), agent_rng(seed, i))
        for i in range(scenario.world.n_agents)
    ]
    return env, learners


def run_episode(
    env: SwarmWorld,
    learners: Sequence[FuzzyActorCritic],
    *,
    greedy: bool = False,
    record_route: bool = False,
) -> EpisodeResult:
    """One episode of ``env`` (:func:`swarm_nf_ros.episode.run_episode` on the world)."""
    return episode.run_episode(WorldStepper(env, learners[0].config), learners, greedy=greedy,
                               record_route=record_route)


def evaluate_greedy(env: SwarmWorld, learners: Sequence[FuzzyActorCritic]) -> EpisodeResult:
    """One greedy episode (argmax of Eq. 5, learning off) from the starts, with the routes,
    on copies of the learners (:func:`swarm_nf_ros.episode.evaluate_greedy`)."""
    return episode.evaluate_greedy(WorldStepper(env, learners[0].config), learners)


def evaluate_saved(scenario: ScenarioConfig, paths: Sequence[Path]) -> EpisodeResult:
    """:func:`evaluate_greedy` of the learners saved at ``paths`` (one per agent, in order),
    say those a ROS run's agent nodes wrote."""
    if len(paths) != scenario.world.n_agents:
        raise ConfigError(f"{scenario.name} has {scenario.world.n_agents} agents, got "
                          f"{len(paths)} learner files")
    env, _ = make_run(scenario, scenario.experiment.seed)
    learners = [FuzzyActorCritic.load(p, scenario.learner) for p in paths]  # their own streams
    return evaluate_greedy(env, learners)


def learner_path(root: Path, run_index: int, agent_index: int) -> Path:
    return root / f"run_{run_index}" / f"agent_{agent_index}.npz"


def _load_learners(
    scenario: ScenarioConfig, root: Path, run_index: int, seed: int
) -> list[FuzzyActorCritic]:
    return [
        FuzzyActorCritic.load(
            learner_path(root, run_index, i), scenario.learner, agent_rng(seed, i)
        )
        for i in range(scenario.world.n_agents)
    ]


def _pretrain_scenario(scenario: ScenarioConfig) -> ScenarioConfig:
    exp = scenario.experiment
    assert exp.pretrain is not None
    base = get_scenario(exp.pretrain)
    if base.world.n_agents != scenario.world.n_agents:
        raise ConfigError(
            f"experiment.pretrain: {exp.pretrain} has {base.world.n_agents} agents, "
            f"{scenario.name} has {scenario.world.n_agents}"
        )
    episodes = exp.pretrain_episodes or base.experiment.episodes
    return dataclasses.replace(
        base,
        experiment=dataclasses.replace(
            base.experiment, runs=exp.runs, seed=exp.seed, episodes=episodes
        ),
    )


def train_run(
    scenario: ScenarioConfig,
    run_index: int,
    out_dir: Path | None = None,
    progress: ProgressFn | None = None,
) -> RunRecord:
    """One run: its episodes, then one greedy episode from the starts. A results.json entry."""
    t0 = time.perf_counter()
    exp = scenario.experiment
    seed = run_seed(exp.seed, run_index)
    env, learners = make_run(scenario, seed)
    pretrained: PretrainRecord | None = None
    if exp.init_from is not None or exp.pretrain is not None:
        if exp.init_from is not None:
            root = Path(exp.init_from)
        else:
            pre = _pretrain_scenario(scenario)
            if out_dir is None:
                raise ConfigError("experiment.pretrain: needs an output folder for the learners")
            pre_dir = out_dir / "pretrain"
            pretrained = PretrainRecord(**train_run(pre, run_index, pre_dir, progress),
                                        scenario=pre.name)
            root = pre_dir / "learners"
        learners = _load_learners(scenario, root, run_index, seed)
    for learner in learners:
        learner.learning = exp.learning

    recorded = set(exp.route_episodes) | {exp.episodes}
    steps: list[int] = []
    capped = 0
    routes: dict[str, Any] = {}
    growth: list[list[list[int]]] = [[] for _ in learners]
    in_band: list[float | None] = []
    total_steps = agent_steps = 0
    for episode in range(1, exp.episodes + 1):
        ep = run_episode(env, learners, greedy=exp.greedy, record_route=episode in recorded)
        steps.append(ep.steps)
        agent_steps += ep.travelling_agent_steps
        capped += ep.capped
        total_steps += ep.steps
        in_band.append(ep.in_band_fraction)
        for i, learner in enumerate(learners):
            growth[i].append([total_steps, *learner.net.mf_counts, learner.net.n_rules])
        if ep.route is not None:
            routes[str(episode)] = ep.route
        if progress is not None:
            progress(ep.steps)

    greedy = evaluate_greedy(env, learners)

    if out_dir is not None:
        for i, learner in enumerate(learners):
            learner.save(learner_path(out_dir / "learners", run_index, i))
    record = run_record(
        seed=seed,
        episode_steps=steps,
        capped=capped,
        episode_in_band=in_band,
        greedy=greedy,
        fuzzy=[{"mfs": lr.net.mf_counts, "rules": lr.net.n_rules} for lr in learners],
        growth=growth,
        routes=routes,
        wall_s=round(time.perf_counter() - t0, 3),
        agent_steps=agent_steps,
    )
    if pretrained is not None:
        record["pretrain"] = pretrained
    return record


def summarize(scenario: ScenarioConfig, runs: Sequence[RunRecord]) -> Summary:
    """Figures over runs: the mean learning curve and how the greedy routes came out."""
    curves = np.array([r["episode_steps"] for r in runs], dtype=float)
    mean = curves.mean(axis=0)
    shortest = make_world(
        scenario.world, scenario.rewards, scenario.learner.gamma
    ).shortest_steps()
    last_arrivals = [_last_arrival(r["greedy_steps"]) for r in runs]
    fractions = _given(r["greedy_in_band"] for r in runs)
    after = _given(r["greedy_in_band_after_meeting"] for r in runs)
    per_agent = _given(r["greedy_agent_in_band"] for r in runs)
    together = [r for r in runs if r["greedy_in_band"] is not None]
    meets = _given(r["greedy_meet_step"] for r in together)
    return Summary(
        mean_episode_steps=[round(float(m), 3) for m in mean],
        first_episode_mean_below_100=_first_below(mean, 100),
        first_episode_mean_below_twice_shortest=_first_below(mean, 2 * max(shortest)),
        shortest_steps=shortest,
        greedy_last_arrival=last_arrivals,
        runs_greedy_shortest=sum(a is not None and a <= max(shortest) for a in last_arrivals),
        runs_greedy_arrived=sum(a is not None for a in last_arrivals),
        capped_episodes=sum(r["capped"] for r in runs),
        mean_greedy_in_band=round(statistics.fmean(fractions), 4) if fractions else None,
        mean_greedy_agent_in_band=_mean(per_agent),
        median_greedy_meet_step=statistics.median(meets) if meets else None,
        runs_greedy_never_met=len(together) - len(meets),
        mean_greedy_in_band_after_meeting=_mean(after),
        agent_steps_per_s=_rate([r.get("agent_steps") for r in runs], [r["wall_s"] for r in runs]),
    )


def _rate(counts: Sequence[int | None], seconds: Sequence[float]) -> float | None:
    """Sum of counts over sum of seconds; None unless every run has its count."""
    if any(c is None for c in counts) or sum(seconds) <= 0:
        return None
    return round(sum(c for c in counts if c is not None) / sum(seconds), 1)


def _given(values: Iterable[T | None]) -> list[T]:
    return [v for v in values if v is not None]


def _first_below(mean: np.ndarray, threshold: float) -> int | None:
    """The first trial (1-based) whose mean over the runs is below ``threshold``."""
    below = np.flatnonzero(mean < threshold)
    return int(below[0]) + 1 if below.size else None


def _mean(values: Sequence[float]) -> float | None:
    return round(statistics.fmean(values), 4) if values else None


def _last_arrival(arrivals: Sequence[int | None]) -> int | None:
    """The step on which the last agent arrived; None if any did not."""
    return None if any(a is None for a in arrivals) else max(a for a in arrivals if a is not None)


_counter: Any = None


def _init_worker(counter: Any, trainer_pid: int) -> None:
    global _counter
    _counter = counter
    threading.Thread(target=_exit_without, args=(trainer_pid,), daemon=True).start()


def _exit_without(trainer_pid: int) -> None:
    """In a worker: end when the trainer is gone (killed, say), instead of running on unseen.
    The workers' parent is the forkserver, which outlives the trainer while they run."""
    while True:
        time.sleep(1.0)
        try:
            os.kill(trainer_pid, 0)
        except ProcessLookupError:
            os._exit(1)
        except PermissionError:
            pass


def _count_episode(_steps: int) -> None:
    with _counter.get_lock():
        _counter.value += 1


RunFn = Callable[[ScenarioConfig, int, Path | None, ProgressFn | None], RunRecord]
"""One run of a scenario: :func:`train_run`, or a baseline's."""


def _worker(
    run: RunFn, scenario: ScenarioConfig, run_index: int, out_dir: Path | None
) -> RunRecord:
    return run(scenario, run_index, out_dir, _count_episode)


def _episodes_per_run(scenario: ScenarioConfig) -> int:
    exp = scenario.experiment
    if exp.pretrain is not None and exp.init_from is None:
        return exp.episodes + _pretrain_scenario(scenario).experiment.episodes
    return exp.episodes


def train(
    scenario: ScenarioConfig,
    out_dir: Path | None = None,
    workers: int | None = None,
    progress: bool = False,
    baseline: BaselineConfig | None = None,
) -> Results:
    """All runs of ``scenario``; results.json's contents (written if ``out_dir`` is given).
    ``progress``: a bar on a terminal, a line every few seconds elsewhere. ``baseline``: run
    that tabular learner (:mod:`swarm_nf_ros.baselines`) instead of the fuzzy actor-critic."""
    run: RunFn = train_run
    if baseline is not None:
        from swarm_nf_ros.baselines.runner import check_baseline, train_baseline_run

        check_baseline(scenario, baseline)
        run = functools.partial(train_baseline_run, baseline=baseline)
    exp = scenario.experiment
    workers = max(1, min(workers or os.cpu_count() or 1, exp.runs))
    total = exp.runs * _episodes_per_run(scenario)
    bar = episode_progress(total, scenario.name) if progress else None
    t0 = time.perf_counter()
    try:
        if workers == 1:

            def tick(steps: int) -> None:
                if bar is not None:
                    bar.episode_done(steps)

            runs = [run(scenario, r, out_dir, tick) for r in range(exp.runs)]
        else:
            # forkserver, not fork: the caller may hold DDS threads (rclpy), which a fork copies
            # in whatever state they are in.
            ctx = mp.get_context("forkserver")
            counter = ctx.Value("l", 0)
            with cf.ProcessPoolExecutor(
                workers, ctx, _init_worker, (counter, os.getpid())
            ) as pool:
                futures = [pool.submit(_worker, run, scenario, r, out_dir) for r in range(exp.runs)]
                pending = set(futures)
                done_before = 0
                while pending:
                    _, pending = cf.wait(pending, timeout=0.25)
                    if bar is not None:
                        for _ in range(counter.value - done_before):
                            bar.episode_done(None)
                        done_before = counter.value
                runs = [f.result() for f in futures]
    finally:
        if bar is not None:
            bar.close()
    results = Results(
        scenario=scenario.name,
        config=to_mapping(scenario),
        runs=runs,
        summary=summarize(scenario, runs),
        wall_s=round(time.perf_counter() - t0, 3),
        workers=workers,
        learner="fuzzy" if baseline is None else baseline.algorithm,
    )
    if baseline is not None:
        results["baseline"] = to_mapping(baseline)
    if out_dir is not None:
        write_results(out_dir / "results.json", results)
    return results
