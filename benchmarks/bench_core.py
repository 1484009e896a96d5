"""Speed of the learning core, as figures measured in one run.

1. Cost of one learner step (act + update, Eq. 1-12) at rule counts from 10 to 3000, windowed
   (what the code does) next to a naive evaluation of every rule (numpy, O(K)); the ratio of the
   3000-rule cost to the 10-rule cost says whether a step is flat in K.
   The same for the continuous learner (Section 3.2: sigma 0.5, combined moves, Eq. 7-9), whose
   window holds every rule within 9.6 sigma of the input in each dimension: its cost grows until
   the net is wider than the window (about 14 x 14 rules) and is flat from there on.
2. Agent-steps/s of the learner alone, and of whole episodes in the grid world.
3. Optionally (``--paper-a``) the wall time of the full paper-a reproduction, 10 runs x 2000
   trials over all cores.

    python benchmarks/bench_core.py [--paper-a] [--steps N]
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time

import numpy as np

from swarm_nf_ros.config import LearnerConfig
from swarm_nf_ros.core.actor_critic import FuzzyActorCritic
from swarm_nf_ros.scenarios import get_scenario
from swarm_nf_ros.train import make_run, run_episode, train


def _learner_with_rules(k: int, seed: int = 0) -> tuple[FuzzyActorCritic, int]:
    """A learner whose net covers an L x L grid of cells, L = round(sqrt(k))."""
    side = max(2, round(math.sqrt(k)))
    learner = FuzzyActorCritic(LearnerConfig(), 2, np.random.default_rng(seed))
    for x in range(1, side + 1):
        for y in range(1, side + 1):
            learner.reset((float(x), float(y)))
    return learner, side


def _walk(side: int, n: int, seed: int) -> list[tuple[float, float]]:
    rng = np.random.default_rng(seed)
    moves = np.array([(0, 1), (0, -1), (-1, 0), (1, 0)])
    pos = np.array([side // 2, side // 2])
    out = []
    for m in rng.integers(0, 4, n):
        pos = np.clip(pos + moves[m], 1, side)
        out.append((float(pos[0]), float(pos[1])))
    return out


def windowed_step_cost(k: int, steps: int, jitter: float = 0.0) -> tuple[int, float]:
    """``jitter`` > 0 moves every input off the grid by up to that much (still covered, so the
    net does not grow): each input is new, and no step is served from the memo."""
    learner, side = _learner_with_rules(k)
    path = _walk(side, steps, 1)
    if jitter:
        noise = np.random.default_rng(3).uniform(-jitter, jitter, (len(path), 2))
        path = [(x + float(dx), y + float(dy)) for (x, y), (dx, dy) in zip(path, noise)]
    learner.reset(path[0])
    t0 = time.perf_counter()
    for x in path[1:]:
        learner.act()
        learner.update(0.0, x, False)
    return learner.net.n_rules, (time.perf_counter() - t0) / (len(path) - 1)


def continuous_step_cost(k: int, steps: int, seed: int = 0) -> tuple[int, float]:
    """One continuous learner step (Table II preset) on a net of about ``k`` rules: membership
    functions 0.7 apart (just over the growth distance at sigma 0.5, F 0.4) on a square, and a
    walk of unit moves in random directions inside it (no growth while timing)."""
    from swarm_nf_ros.scenarios import TABLE_II

    side = max(2, round(math.sqrt(k)))
    spacing = 0.7
    learner = FuzzyActorCritic(TABLE_II, 2, np.random.default_rng(seed))
    for i in range(side):
        learner.reset((i * spacing, i * spacing))
    extent = (side - 1) * spacing
    rng = np.random.default_rng(seed + 1)
    pos = np.array([extent / 2, extent / 2])
    path = []
    for angle in rng.uniform(0, 2 * math.pi, steps):
        pos = np.clip(pos + (math.cos(angle), math.sin(angle)), 0.0, extent)
        path.append((float(pos[0]), float(pos[1])))
    learner.reset(path[0])
    rules = learner.net.n_rules
    t0 = time.perf_counter()
    for x in path[1:]:
        learner.act()
        learner.update(0.0, x, False)
    assert learner.net.n_rules == rules, "the net grew while timing"
    return rules, (time.perf_counter() - t0) / (len(path) - 1)


def naive_step_cost(k: int, steps: int) -> float:
    """The same steps with Eq. 2, 4, 5, 11, 12 summed over every rule."""
    learner, side = _learner_with_rules(k)
    cfg = learner.config
    net = learner.net
    v = np.asarray(learner.v)
    w = np.asarray(learner.w)
    rng = np.random.default_rng(2)
    path = _walk(side, steps, 1)
    phi = net.dense_activation(path[0])
    t0 = time.perf_counter()
    for x in path[1:]:
        a_vals = (w.T @ phi) / phi.sum()  # Eq. 5
        e = np.exp((a_vals - a_vals.max()) / cfg.temperature)  # Eq. 6
        action = int(np.searchsorted(np.cumsum(e), rng.random() * e.sum()))
        phi_next = net.dense_activation(x)
        td = cfg.gamma * (v @ phi_next) / phi_next.sum() - (v @ phi) / phi.sum()  # Eq. 10
        v += cfg.beta_v * td * phi  # Eq. 11
        w[:, min(action, 3)] += cfg.beta_w * td * phi  # Eq. 12
        phi = phi_next
    return (time.perf_counter() - t0) / (len(path) - 1)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20_000, help="steps per measurement")
    parser.add_argument("--repeats", type=int, default=5, help="repeats; the best is shown")
    parser.add_argument("--paper-a", action="store_true", help="also time paper-a 10 x 2000")
    args = parser.parse_args(argv)

    print(f"python {sys.version.split()[0]}, numpy {np.__version__}, {os.cpu_count()} cores")
    print("\n1. cost of one learner step (act + update) against the rule count")
    print("(windowed: as on the grid, inputs repeat; new inputs: every input off-grid and unseen,"
          " so the window is evaluated each step)")
    print(f"{'rules':>7} {'windowed us':>12} {'new inputs us':>14} {'naive us':>10} "
          f"{'naive/windowed':>15}")
    costs = {}
    fresh_costs = {}
    for k in (10, 30, 100, 300, 1000, 3000):
        # Best of several interleaved repeats: the figure least disturbed by other load.
        runs = [windowed_step_cost(k, args.steps) for _ in range(args.repeats)]
        rules, cost = runs[0][0], min(c for _, c in runs)
        fresh = min(windowed_step_cost(k, args.steps, 0.05)[1] for _ in range(args.repeats))
        naive = min(naive_step_cost(k, max(1000, args.steps // 20)) for _ in range(args.repeats))
        costs[k] = cost
        fresh_costs[k] = fresh
        print(f"{rules:>7} {cost * 1e6:>12.2f} {fresh * 1e6:>14.2f} {naive * 1e6:>10.2f} "
              f"{naive / cost:>15.1f}")
    print(f"windowed cost ratio, 3000 rules / 10 rules: {costs[3000] / costs[10]:.2f}"
          f" (new inputs: {fresh_costs[3000] / fresh_costs[10]:.2f}; target <= 1.2)")

    print("\ncontinuous learner (Table II preset: sigma 0.5, combined moves, Eq. 7-9)")
    print(f"{'rules':>7} {'us per step':>12}")
    ccosts = {}
    for k in (9, 100, 400, 1000, 2500, 3025):
        runs = [continuous_step_cost(k, max(2000, args.steps // 4)) for _ in range(args.repeats)]
        rules, cost = runs[0][0], min(c for _, c in runs)
        ccosts[k] = cost
        print(f"{rules:>7} {cost * 1e6:>12.2f}")
    print(f"continuous cost ratio, 3025 rules / 400 rules: {ccosts[3025] / ccosts[400]:.2f}"
          f" (flat once the net is wider than the window); 3025 / 9: "
          f"{ccosts[3025] / ccosts[9]:.1f}")

    print("\n2. throughput")
    _, cost = windowed_step_cost(1296, args.steps)
    print(f"learner alone (1296 rules): {1 / cost:,.0f} agent-steps/s")
    scenario = get_scenario("paper-a")
    env, learners = make_run(scenario, 0)
    t0 = time.perf_counter()
    total = 0
    for _ in range(200):
        total += run_episode(env, learners).steps
    dt = time.perf_counter() - t0
    print(f"paper-a episodes 1-200 in the grid world: {total / dt:,.0f} agent-steps/s "
          f"({total} steps, {dt:.2f} s)")

    if args.paper_a:
        print("\n3. the full paper-a reproduction (10 runs x 2000 trials, all cores)")
        t0 = time.perf_counter()
        res = train(scenario)
        dt = time.perf_counter() - t0
        steps = sum(sum(r["episode_steps"]) for r in res["runs"])
        print(f"wall {dt:.1f} s (target <= 30 s), {steps:,} agent-steps, "
              f"greedy routes {res['summary']['greedy_last_arrival']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
