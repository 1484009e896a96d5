"""Per trial of one run: steps, wall crashes and agent collisions per agent, and V at the start.

    python research/trial_trace.py --scenario paper-II-individual --seed 1 \
        --from 700 --to 760 [--set k=v]

A crash is an agent collision when the move would have touched no wall.
"""

from __future__ import annotations

import argparse
import sys

from swarm_nf_ros.config import apply_overrides, parse_override
from swarm_nf_ros.scenarios import get_scenario
from swarm_nf_ros.train import make_run


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenario", required=True)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--from", dest="first", type=int, default=1)
    p.add_argument("--to", dest="last", type=int, required=True)
    p.add_argument("--set", action="append", default=[], dest="overrides")
    args = p.parse_args(argv)
    overrides = [parse_override(o) for o in args.overrides]
    scenario = apply_overrides(get_scenario(args.scenario), overrides)
    env, learners = make_run(scenario, args.seed)
    names = env.possible_agents
    for trial in range(1, args.last + 1):
        obs, _ = env.reset()
        for i, a in enumerate(names):
            learners[i].reset(obs[a])
        v0 = [lr.value(obs[a]) for lr, a in zip(learners, names)]
        walls = [0] * len(names)
        agents = [0] * len(names)
        arrived = [None] * len(names)
        while env.agents:
            before = dict(env.positions)
            actions = {a: learners[names.index(a)].act() for a in env.agents}
            obs, rew, term, _, info = env.step(actions)
            for a, x in obs.items():
                i = names.index(a)
                learners[i].update(rew[a], x, term[a])
                if info[a].crash:
                    d = env.displacement(actions[a]) if hasattr(env, "displacement") else None
                    move = actions[a]
                    if isinstance(move, tuple):
                        hit = env.wall_contact(before[a], move)
                    else:
                        hit = 1.0
                    if hit is None:
                        agents[i] += 1
                    else:
                        walls[i] += 1
                if term[a]:
                    arrived[i] = env.step_count
        if trial >= args.first:
            print(f"trial {trial:>5}: steps {env.step_count:>5} arrivals {arrived} "
                  f"V(start) {[round(v, 2) for v in v0]} wall crashes {walls} collisions {agents}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
