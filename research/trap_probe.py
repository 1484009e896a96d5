"""What a learner sees in a trapped trial: replay a run to trial N and print its last steps.

    python research/trap_probe.py --scenario paper-II-individual --seed 1 --trial 600 \
        [--set key=value ...] [--steps 12]

Per agent, the last ``--steps`` steps of trial N: position x, V(x) (Eq. 4), the four directions'
A_j (Eq. 5) and P_j (Eq. 6), the direction drawn, the reward and the TD error (Eq. 10).
"""

from __future__ import annotations

import argparse
import sys
from collections import deque

from swarm_nf_ros.config import apply_overrides, parse_override
from swarm_nf_ros.scenarios import get_scenario
from swarm_nf_ros.train import make_run, run_episode


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenario", required=True)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--trial", type=int, required=True)
    p.add_argument("--set", action="append", default=[], dest="overrides")
    p.add_argument("--steps", type=int, default=12)
    args = p.parse_args(argv)
    overrides = [parse_override(o) for o in args.overrides]
    scenario = apply_overrides(get_scenario(args.scenario), overrides)
    env, learners = make_run(scenario, args.seed)
    for _ in range(args.trial - 1):
        run_episode(env, learners)
    obs, _ = env.reset()
    names = env.possible_agents
    for i, a in enumerate(names):
        learners[i].reset(obs[a])
    logs = [deque(maxlen=args.steps) for _ in names]
    while env.agents:
        rows = {}
        actions = {}
        for a in env.agents:
            i = names.index(a)
            x = env.positions[a]
            lr = learners[i]
            rows[a] = (x, lr.value(x), lr.action_values(x), lr.probabilities(x))
            actions[a] = lr.act()
        obs, rew, term, _, info = env.step(actions)
        for a, x in obs.items():
            i = names.index(a)
            td = learners[i].update(rew[a], x, term[a])
            x0, v, av, pr = rows[a]
            logs[i].append((env.step_count, x0, v, av, pr, learners[i].last_action_index,
                            actions[a], rew[a], td, info[a].crash))
    print(f"{args.scenario} seed {args.seed} trial {args.trial}: {env.step_count} steps")
    for i, log in enumerate(logs):
        print(f"agent {i} (rules {learners[i].net.n_rules}):")
        print("  step   x              V(x)     A up/down/left/right         "
              "P up/down/left/right      j  move            r       TD")
        for step, x, v, av, pr, j, move, r, td, crash in log:
            mv = f"({move[0]:+.2f},{move[1]:+.2f})" if isinstance(move, tuple) else str(move)
            print(f"  {step:>5} ({x[0]:6.2f},{x[1]:6.2f}) {v:8.3f}  "
                  + " ".join(f"{a:6.3f}" for a in av) + "  "
                  + " ".join(f"{q:5.3f}" for q in pr)
                  + f"  {j}  {mv:<14} {r:6.2f} {td:8.4f}{'  crash' if crash else ''}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
