"""The paper's experiments as named presets (Section 3.1 with Table I, Section 3.2 with Table II),
and the one way to turn a preset or a YAML file plus overrides into a scenario (:func:`resolve`),
which the CLI, the node parameters and the tests all use."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

from swarm_nf_ros.config import (
    ExperimentConfig,
    LearnerConfig,
    Rect,
    RewardConfig,
    ScenarioConfig,
    WorldConfig,
    apply_overrides,
    from_mapping,
    parse_override,
    read_yaml,
)
from swarm_nf_ros.errors import ConfigError, UnknownScenarioError

__all__ = [
    "DEFAULT_SCENARIO", "SCENARIOS", "SWARM_LEARNER", "TABLE_I_PG", "get_scenario", "load_yaml",
    "resolve",
]

DEFAULT_SCENARIO = "paper-b-swarm"

_GOAL_B = (Rect(x=(31.0, 36.0), y=(31.0, 36.0)),)
_STARTS_B = ((1.0, 4.0), (3.0, 1.0))
# Simulation (c) names no starts for 3 and 4 agents: we keep (b)'s two and add cells that put
# every agent's nearest neighbour inside [min_dis, max_dis] at step 0.
_STARTS_C3 = (*_STARTS_B, (1.0, 1.0))
_STARTS_C4 = (*_STARTS_C3, (4.0, 4.0))

_INDIVIDUAL = RewardConfig(swarm=False)
_SWARM_PRINTED = RewardConfig(swarm=True, swarm_rule="printed")
_SWARM = RewardConfig(swarm=True, swarm_rule="new_cell", r_swarm=0.3, r_a_swarm=-0.3)
"""The swarm presets' rewards: Eq. 15's +r_swarm in band / r_a-swarm out of band, at +-0.3
rather than Table I's +-1, paid only on a step into a cell the agent has not been in during the
episode (``swarm_rule: new_cell``): the move that carries the formation on is rewarded, staying
in formation on the spot is not. With :data:`SWARM_LEARNER`. Why: docs/swarm_rewards.md."""
TABLE_I_PG = LearnerConfig(actor_update="policy_gradient")
"""Table I's learner with Eq. 12's step scaled by 1 - P(a_t | x_t) (``actor_update:
policy_gradient``): an action that is already near-certain stops gaining weight, so a detour
that gathered a large weight early can still be unlearned (departure 18 in docs/departures.md,
with its measurement)."""
SWARM_LEARNER = LearnerConfig(gamma=0.998, v_init=100.0)
"""Table I's learner with gamma 0.998 and v_init = r_goal = 100. At 0.9 the goal 57 steps away
is worth 100 * 0.9^57 = 0.25 from the start, less than any swarm term that shapes routes; at
0.998 it is worth 89 and a step of detour costs 0.2% of it. The critic starts at the goal's
value, an upper bound of what a state is worth without swarm terms, so wandering earns negative
TD errors until the goal's value has come back; ``new_cell`` pays nothing for hovering, which
is what trapped Eq. 15 as printed at this gamma."""

# --- Section 3.2: the continuous square and the maze ---------------------------------------

TABLE_II = LearnerConfig(
    actions="combined", sigma=0.5, gamma=0.99, v_init=100.0, coefficients="net",
    crash_critic="skip", repeat_heat=1.0,
)
"""Table II's learner (its values are Table I's) with combined moves (Eq. 7-9) and the
departures that make continuous learning work, each chosen by a screen (docs/departures.md,
docs/section32.md): sigma 0.5 arena units, not 0.1 (about the paper's 105 membership functions);
gamma 0.99, not 0.9 (the goal 85 steps away is worth 43, not 0.013); v_init = r_goal = 100, the
critic's optimism above the crash scale; Eq. 8's coefficients from the net preference along each
axis (``coefficients: net``), so that a move keeps its direction when every preference is
negative; a crash teaches the actor, not the critic (``crash_critic: skip``), so the -10 does not
spread through the membership functions to every state near a wall; and a state revisited within
a trial explored at a rising temperature (``repeat_heat: 1``), so no two-step loop is frozen."""
_STARTS_II = ((1.0, 1.0), (2.0, 1.0))
_GOAL_II = (Rect(x=(35.0, 36.0), y=(35.0, 36.0)),)
_OPEN = WorldConfig(space="continuous", starts=_STARTS_II, goals=_GOAL_II, max_steps=2000)
MAZE_OBSTACLES = (
    Rect(x=(8.0, 9.0), y=(0.0, 28.0)),
    Rect(x=(17.0, 18.0), y=(8.0, 36.0)),
    Rect(x=(26.0, 27.0), y=(0.0, 28.0)),
)
"""The maze (the paper's Fig. 12 is not in its text): three walls one unit thick, alternately
from the bottom and the top, leave 8-unit gaps at the top, bottom and top; the route from
(1, 1) to the goal must snake through all three (drawn in docs/model.md)."""
_MAZE = WorldConfig(
    space="continuous", starts=_STARTS_II, goals=_GOAL_II, max_steps=2000,
    obstacles=MAZE_OBSTACLES,
)
_II_INDIVIDUAL = RewardConfig(swarm=False, crash=-10.0, corner=-20.0)
_II_SWARM_OPEN = RewardConfig(
    swarm=True, swarm_rule="new_cell", crash=-10.0, corner=-20.0, r_swarm=0.5, r_a_swarm=-0.5
)
"""Table II's rewards with the discrete presets' swarm rule: Eq. 15's +r_swarm in band,
r_a-swarm out of it, only on a step into a unit square not visited in the trial
(``swarm_rule: new_cell``), at +-0.5 (departure 17; the screen in docs/section32.md), in the
open square and, with the partner's offset as input, in the maze."""
TABLE_II_NEIGHBOUR = replace(
    TABLE_II, inputs="position+neighbour", neighbour_sigma=1.0,
    neighbour_rules="product+position-critic", v_init=50.0,
)
"""The maze's swarm learner: Table II's with the offset to the partner as two more inputs, their
membership functions 1.0 wide (departure 22). The product rules over all four inputs carry the
actor and half the critic; rules over the position alone carry the other half, so the value of
a place is learnt once for every offset (departure 23). v_init 50 in each half keeps the initial
V at 100. With the position alone, no swarm term kept the pair in formation through the maze
without trapping runs (departure 17)."""


def _build() -> dict[str, ScenarioConfig]:
    table_i = LearnerConfig()
    b_world = WorldConfig(starts=_STARTS_B, goals=_GOAL_B)
    # The swarm presets' results were measured with trials capped at 2000 steps (docs).
    swarm_world = replace(b_world, max_steps=2000)
    presets = [
        ScenarioConfig(
            name="paper-a",
            description="Simulation (a): one agent from (1,1) to the goal cell (36,36).",
            learner=TABLE_I_PG,
            world=WorldConfig(starts=((1.0, 1.0),), goals=(Rect(x=(36.0, 36.0), y=(36.0, 36.0)),)),
            rewards=_INDIVIDUAL,
        ),
        ScenarioConfig(
            name="paper-b-individual",
            description="Simulation (b) without swarm rewards: agents from (1,4), (3,1) to 31-36.",
            learner=table_i,
            world=b_world,
            rewards=_INDIVIDUAL,
        ),
        ScenarioConfig(
            name="paper-b-swarm",
            description=(
                "Simulation (b) with swarm rewards: Eq. 15 at +-0.3 on steps into new cells, "
                "gamma 0.998, v_init 100."
            ),
            learner=SWARM_LEARNER,
            world=swarm_world,
            rewards=_SWARM,
        ),
        ScenarioConfig(
            name="paper-b-swarm-printed",
            description="Simulation (b) with the swarm rewards of Eq. 13-15 as printed.",
            learner=table_i,
            world=swarm_world,
            rewards=_SWARM_PRINTED,
        ),
        ScenarioConfig(
            name="paper-c3",
            description="Simulation (c): three agents, (b)'s starts plus (1,1), swarm rewards.",
            learner=SWARM_LEARNER,
            world=replace(swarm_world, starts=_STARTS_C3),
            rewards=_SWARM,
        ),
        ScenarioConfig(
            name="paper-c4",
            description="Simulation (c): four agents, paper-c3's starts plus (4,4), swarm rewards.",
            learner=SWARM_LEARNER,
            world=replace(swarm_world, starts=_STARTS_C4),
            rewards=_SWARM,
        ),
        ScenarioConfig(
            name="paper-d",
            description=(
                "Simulation (d): paper-b-swarm's trained agents restarted from (1,22) and (19,1),"
                " learning on for 2000 trials (the paper's 2,000 in every simulation)."
            ),
            learner=SWARM_LEARNER,
            world=replace(swarm_world, starts=((1.0, 22.0), (19.0, 1.0))),
            rewards=_SWARM,
            experiment=ExperimentConfig(
                episodes=2000, learning=True, route_episodes=(1,), pretrain="paper-b-swarm"
            ),
        ),
        ScenarioConfig(
            name="paper-I-individual",
            description="Simulation I (i): continuous square, agents from (1,1), (2,1) to 35-36.",
            learner=TABLE_II,
            world=_OPEN,
            rewards=_II_INDIVIDUAL,
        ),
        ScenarioConfig(
            name="paper-I-swarm",
            description=(
                "Simulation I (ii): continuous square, swarm rewards +-0.5 on steps into"
                " new unit squares (swarm_rule: new_cell)."
            ),
            learner=TABLE_II,
            world=_OPEN,
            rewards=_II_SWARM_OPEN,
        ),
        ScenarioConfig(
            name="paper-II-individual",
            description="Simulation II (i): the maze, agents from (1,1), (2,1) to 35-36.",
            learner=TABLE_II,
            world=_MAZE,
            rewards=_II_INDIVIDUAL,
        ),
        ScenarioConfig(
            name="paper-II-swarm",
            description=(
                "Simulation II (ii): the maze, swarm rewards +-0.5 on steps into new unit"
                " squares (swarm_rule: new_cell); each agent also sees its partner's offset."
            ),
            learner=TABLE_II_NEIGHBOUR,
            world=_MAZE,
            rewards=_II_SWARM_OPEN,
        ),
        ScenarioConfig(
            name="paper-II-individual-same-learner",
            description=(
                "The maze without swarm rewards, with paper-II-swarm's learner (the partner's"
                " offset as input, rule groups): the control that differs from paper-II-swarm"
                " in the swarm rewards alone."
            ),
            learner=TABLE_II_NEIGHBOUR,
            world=_MAZE,
            rewards=_II_INDIVIDUAL,
        ),
    ]
    return {s.name: s for s in presets}


SCENARIOS: dict[str, ScenarioConfig] = _build()


def get_scenario(name: str) -> ScenarioConfig:
    """The preset called ``name``."""
    try:
        return SCENARIOS[name]
    except KeyError:
        known = ", ".join(SCENARIOS)
        raise UnknownScenarioError(f"unknown scenario {name!r} (known: {known})") from None


def load_yaml(path: str | Path) -> ScenarioConfig:
    """A scenario from a YAML file; ``scenario:`` names a preset to start from."""
    data = read_yaml(path)
    try:
        base_name = data.pop("scenario", None)
        data.setdefault("name", Path(path).stem)
        if base_name is None:
            return from_mapping(ScenarioConfig, data)
        if not isinstance(base_name, str):
            raise ConfigError(f"scenario: must be a preset name, got {base_name!r}")
        return apply_overrides(get_scenario(base_name), [data])
    except ConfigError as exc:
        raise type(exc)(f"{path}: {exc}") from None


def resolve(
    scenario: str | None = None,
    config: str | Path | None = None,
    overrides: Sequence[str | Mapping[str, Any]] = (),
    *,
    episodes: int | None = None,
    seed: int | None = None,
    runs: int | None = None,
) -> ScenarioConfig:
    """A preset (default :data:`DEFAULT_SCENARIO`) or a YAML file, then ``section.key=value``
    overrides (strings or nested mappings), then the experiment's episodes, seed and runs."""
    if scenario is not None and config is not None:
        raise ConfigError("give a preset or a scenario file, not both")
    base = load_yaml(config) if config is not None else get_scenario(scenario or DEFAULT_SCENARIO)
    updates: list[Mapping[str, Any]] = [
        parse_override(o) if isinstance(o, str) else o for o in overrides
    ]
    experiment = {k: v for k, v in (("episodes", episodes), ("seed", seed), ("runs", runs))
                  if v is not None}
    if experiment:
        updates.append({"experiment": experiment})
    return apply_overrides(base, updates) if updates else base
