"""Golden outputs: fixed-seed rollouts whose step counts and learner arrays must not change.

Each case trains one run of a preset (with a few overrides) for a fixed number of trials and keeps
what defines the outcome: every episode's step count, every agent's arrival steps, and each
agent's final learner arrays (critic and actor weights, the membership-function centres, the rule
table) with the state of its random stream. ``tests/core/test_golden.py`` replays every case and
compares; ``python -m tests.golden`` writes the files under ``tests/data/golden/`` (only when the
learner's results are meant to change, and say so in the commit).
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from swarm_nf_ros.config import apply_overrides, parse_override
from swarm_nf_ros.scenarios import get_scenario
from swarm_nf_ros.train import make_run, run_episode

GOLDEN_DIR = Path(__file__).parent / "data" / "golden"


@dataclass(frozen=True)
class Case:
    name: str
    scenario: str
    episodes: int
    overrides: tuple[str, ...] = ()
    seed: int = 0


# The continuous presets as they were when these files were first written (Table II's learner with
# v_init 10, Eq. 8 as printed, the crash in the critic; the transition swarm rule at +-0.02 * D).
_CONTINUOUS_BEFORE = (
    "learner.v_init=10", "learner.coefficients=positive", "learner.crash_critic=learn",
    "learner.repeat_heat=0",
)
_SWARM_BEFORE = (
    "rewards.swarm_rule=transition", "rewards.r_swarm=0.02", "rewards.r_a_swarm=-0.02",
    "rewards.a_swarm_distance=true",
)

# paper-II-swarm's learner with the position alone as its input (before departures 22 and 23).
_POSITION_ONLY = ("learner.inputs=position", "learner.neighbour_rules=product")

# paper-II-swarm's learner before departure 23 (the offset's functions 1.5 wide, v_init 100).
_SIGMA_15 = ("learner.neighbour_sigma=1.5", "learner.v_init=100")

# The crash rule these cases were written with: the critic skipped when the whole input is
# unchanged, which with the partner's offset as input misses a crash while the partner moves.
_STILL_INPUT = ("learner.crash_critic=skip-unchanged-input",)

CASES = (
    Case("paper-a", "paper-a", 300),
    Case("paper-b-swarm", "paper-b-swarm", 300, ("world.max_steps=2000",)),
    Case("paper-I-individual", "paper-I-individual", 100, _CONTINUOUS_BEFORE),
    Case("paper-II-swarm", "paper-II-swarm", 100,
         (*_CONTINUOUS_BEFORE, *_SWARM_BEFORE, *_POSITION_ONLY)),
    # The Section 3.2 presets (paper-II-swarm as it was with the position alone, with the
    # offset in product rules, and as it is now), and the progress rule.
    Case("paper-II-swarm-new-cell", "paper-II-swarm", 40,
         (*_POSITION_ONLY, "learner.v_init=100", "rewards.r_swarm=0.3",
          "rewards.r_a_swarm=-0.3")),
    Case("paper-II-swarm-neighbour", "paper-II-swarm", 20,
         ("learner.neighbour_rules=product", *_SIGMA_15, *_STILL_INPUT), seed=7),
    Case("paper-II-swarm-rules", "paper-II-swarm", 20, _STILL_INPUT, seed=7),
    # The maze presets with the crash the world reports (departure 20 as it is now).
    Case("paper-II-swarm-crash", "paper-II-swarm", 10, seed=7),
    Case("paper-II-individual-same-learner", "paper-II-individual-same-learner", 10, seed=7),
    Case("progress-rule", "paper-I-swarm", 40, ("rewards.swarm_rule=progress",), seed=6),
    # The variants the presets do not use, each on a short run.
    Case("neighbour-inputs", "paper-b-swarm", 20,
         ("world.max_steps=2000", "learner.inputs=position+neighbour"), seed=3),
    Case("weights-bounded", "paper-b-individual", 60,
         ("world.max_steps=2000", "learner.actor_normalization=weights",
          "learner.actor_bound=2.0"), seed=4),
    Case("continuous-pg-weights", "paper-II-individual", 30,
         (*_CONTINUOUS_BEFORE, "learner.actor_update=policy_gradient",
          "learner.actor_normalization=weights"), seed=5),
    Case("rules-product-position", "paper-II-swarm", 10,
         ("learner.neighbour_rules=product+position", *_SIGMA_15, *_STILL_INPUT), seed=8),
    Case("rules-additive-actor", "paper-II-swarm", 10,
         ("learner.neighbour_rules=additive-actor", *_SIGMA_15, *_STILL_INPUT), seed=9),
)


def rollout(case: Case) -> dict[str, np.ndarray]:
    """The case's run: per-episode steps and arrivals, and each learner's arrays at the end."""
    scenario = apply_overrides(get_scenario(case.scenario), [parse_override(o) for o in case.overrides])
    env, learners = make_run(scenario, case.seed)
    steps = []
    arrivals = []
    for _ in range(case.episodes):
        ep = run_episode(env, learners)
        steps.append(ep.steps)
        arrivals.append([-1 if a is None else a for a in ep.arrivals])
    out: dict[str, np.ndarray] = {
        "episode_steps": np.asarray(steps, dtype=np.int64),
        "arrivals": np.asarray(arrivals, dtype=np.int64),
    }
    for i, learner in enumerate(learners):
        arrays = learner.state_arrays()
        meta = json.loads(str(arrays.pop("meta")))
        out[f"agent_{i}/rng"] = np.array(json.dumps(meta["rng"], sort_keys=True))
        for key, value in arrays.items():
            out[f"agent_{i}/{key}"] = value
    return out


def path_of(case: Case) -> Path:
    return GOLDEN_DIR / f"{case.name}.npz"


def main(argv: list[str] | None = None) -> int:
    names = set(argv if argv is not None else sys.argv[1:])
    GOLDEN_DIR.mkdir(parents=True, exist_ok=True)
    for case in CASES:
        if names and case.name not in names:
            continue
        arrays = rollout(case)
        np.savez_compressed(path_of(case), **arrays)  # type: ignore[arg-type]
        print(f"{case.name}: {arrays['episode_steps'].sum()} steps -> {path_of(case)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
