"""The paper's experiments as named presets (Section 3.1, Table I)."""

from __future__ import annotations

from dataclasses import replace

from swarm_nf_ros.config import (
    ExperimentConfig,
    LearnerConfig,
    Rect,
    RewardConfig,
    ScenarioConfig,
    WorldConfig,
)
from swarm_nf_ros.errors import UnknownScenarioError

__all__ = ["SCENARIOS", "get_scenario"]

_GOAL_B = (Rect(x=(31.0, 36.0), y=(31.0, 36.0)),)
_STARTS_B = ((1.0, 4.0), (3.0, 1.0))
# Simulation (c) names no starts for 3 and 4 agents: we keep (b)'s two and add cells that put
# every agent's nearest neighbour inside [min_dis, max_dis] at step 0.
_STARTS_C3 = (*_STARTS_B, (1.0, 1.0))
_STARTS_C4 = (*_STARTS_C3, (4.0, 4.0))

_INDIVIDUAL = RewardConfig(swarm=False)
_SWARM_PRINTED = RewardConfig(swarm=True, swarm_rule="printed")
_SWARM = RewardConfig(swarm=True, swarm_rule="transition", r_swarm=0.02, r_a_swarm=-0.02)
"""The swarm presets' rule: +0.02 on the step into band, -0.02 on the step out of it, 0 while
staying. 0.02 keeps every swarm bonus below what the goal is worth at the start (0.02 <
(1 - gamma) * 100 * 0.9^57 = 0.025). See the README, "Swarm rewards: what the paper prints and
what works"."""


def _build() -> dict[str, ScenarioConfig]:
    table_i = LearnerConfig()
    b_world = WorldConfig(starts=_STARTS_B, goals=_GOAL_B)
    presets = [
        ScenarioConfig(
            name="paper-a",
            description="Simulation (a): one agent from (1,1) to the goal cell (36,36).",
            learner=table_i,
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
                "Simulation (b) with swarm rewards +-0.02 on entering/leaving the band"
                " (rewards.swarm_rule: transition)."
            ),
            learner=table_i,
            world=b_world,
            rewards=_SWARM,
        ),
        ScenarioConfig(
            name="paper-b-swarm-printed",
            description="Simulation (b) with the swarm rewards of Eq. 13-15 as printed.",
            learner=table_i,
            world=b_world,
            rewards=_SWARM_PRINTED,
        ),
        ScenarioConfig(
            name="paper-c3",
            description="Simulation (c): three agents, (b)'s starts plus (1,1), swarm rewards.",
            learner=table_i,
            world=replace(b_world, starts=_STARTS_C3),
            rewards=_SWARM,
        ),
        ScenarioConfig(
            name="paper-c4",
            description="Simulation (c): four agents, paper-c3's starts plus (4,4), swarm rewards.",
            learner=table_i,
            world=replace(b_world, starts=_STARTS_C4),
            rewards=_SWARM,
        ),
        ScenarioConfig(
            name="paper-d",
            description=(
                "Simulation (d): paper-b-swarm's trained agents restarted from (1,22) and (19,1),"
                " evaluated without learning."
            ),
            learner=table_i,
            world=replace(b_world, starts=((1.0, 22.0), (19.0, 1.0))),
            rewards=_SWARM,
            experiment=ExperimentConfig(
                episodes=100, learning=False, route_episodes=(1,), pretrain="paper-b-swarm"
            ),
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
