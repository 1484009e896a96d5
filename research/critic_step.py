"""How far one unit of TD error moves the critic at the states of the greedy route.

    python research/critic_step.py DIR [DIR ...] [--set key=value ...]

DIR is a ``swarm-nf train`` output (results.json, learners/run_<r>/agent_<i>.npz). At a state x
with rules k firing phi_k, Eq. 11 adds beta_v * TD * phi_k to each v_k, so V(x) (Eq. 4) moves by

    s(x) = beta_v * sum_g ( sum_{k in g} phi_k^2 / sum_{k in g} phi_k )

per unit TD error, summed over the rule groups g that carry the critic (one group in the
paper's net; two in departure 23's, each normalised over its own rules). Printed per DIR: the
mean of s(x) / beta_v (the step's gain, whatever beta_v is) and of s(x) over every agent's
greedy-route states of every run, with the gain's spread over runs; and the share of
sum_k phi_k that rules carrying no actor weights hold there (what ``repeat_heat`` with
``heat_rules: all`` counts beyond the actor's rules). The learners are the saved ones at the end
of training; the route is the run's greedy one.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from collections.abc import Sequence
from pathlib import Path

from swarm_nf_ros.config import ScenarioConfig, apply_overrides, from_mapping, parse_override
from swarm_nf_ros.core.actor_critic import FuzzyActorCritic
from swarm_nf_ros.core.observation import observe
from swarm_nf_ros.train import learner_path


def critic_gain(learner: FuzzyActorCritic, x: Sequence[float]) -> tuple[float, float]:
    """s(x) / beta_v of the module docstring for ``learner`` at ``x`` (no rule is grown), and
    the share of sum_k phi_k in groups that carry no actor weights."""
    act = learner.net.activation(list(x))
    ends = act.group_ends or (len(act.rules),)
    roles = learner.config.rule_roles(len(x))
    gain, critic_only, start = 0.0, 0.0, 0
    for end, (critic, actor) in zip(ends, roles, strict=True):
        phi = act.phi[start:end]
        if critic and phi:
            gain += sum(p * p for p in phi) / sum(phi)
        if not actor:
            critic_only += sum(phi)
        start = end
    return gain, critic_only / sum(act.phi)


def route_inputs(scenario: ScenarioConfig, route: list[list[list[float]]]) -> list[list[tuple]]:
    """Per agent, its inputs along the greedy route (an arrived agent's pose stays where it
    arrived, as the runner's observations have it)."""
    cfg = scenario.learner
    n = len(route)
    out: list[list[tuple]] = [[] for _ in range(n)]
    for i in range(n):
        for t in range(len(route[i]) - 1):  # the states the agent acted in
            poses = [tuple(route[j][min(t, len(route[j]) - 1)]) for j in range(n)]
            out[i].append(observe(cfg.inputs, cfg.neighbour_clip, poses, i))
    return out


def measure(folder: Path, overrides: Sequence[str]) -> tuple[list[float], list[float]]:
    """Per run, the mean gain and the mean critic-only share over its greedy-route states."""
    data = json.loads((folder / "results.json").read_text())
    scenario = from_mapping(ScenarioConfig, data["config"])
    scenario = apply_overrides(scenario, [parse_override(o) for o in overrides])
    gains, shares = [], []
    for r, run in enumerate(data["runs"]):
        values = []
        for i, xs in enumerate(route_inputs(scenario, run["greedy_route"])):
            learner = FuzzyActorCritic.load(
                learner_path(folder / "learners", r, i), scenario.learner)
            values += [critic_gain(learner, x) for x in xs]
        gains.append(statistics.fmean(g for g, _ in values))
        shares.append(statistics.fmean(s for _, s in values))
    return gains, shares


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("folders", nargs="+", type=Path)
    p.add_argument("--set", action="append", default=[], dest="overrides")
    args = p.parse_args(argv)
    print("| runs | beta_v | gain s(x) / beta_v (min-max over runs) | step s(x) "
          "| critic-only share of sum phi |")
    print("|---|---|---|---|---|")
    for folder in args.folders:
        gains, shares = measure(folder, args.overrides)
        data = json.loads((folder / "results.json").read_text())
        beta_v = data["config"]["learner"]["beta_v"]
        gain = statistics.fmean(gains)
        print(f"| {folder} | {beta_v:g} | {gain:.3f} ({min(gains):.3f}-{max(gains):.3f}) "
              f"| {beta_v * gain:.3f} | {statistics.fmean(shares):.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
