"""What the grid and the continuous arena share: the ParallelEnv shape, the episode, and the
rewards of Table I / Table II with the swarm terms of Eq. 13-15.

The grid (grid.py) and the continuous arena (continuous.py) state how agents move; what follows
the moves is stated here. The step itself is compiled (``_physics.pyx``, class ``Physics``), the
one implementation of these rules; this class gives it the ParallelEnv API.

* An agent entering a goal area gets r_goal and arrives: its episode ends, it leaves the arena
  (it blocks nobody and counts in nobody's swarm distance) and waits for the others.
* Swarm term (Eq. 13-15): after the moves, each agent that was travelling at the start of the step
  is "in band" if D, the distance to its nearest other such agent, satisfies
  min_dis <= D <= max_dis (Eq. 14). With two agents D is Eq. 13's pairwise distance; with more,
  "nearest neighbour" keeps both cohesion and separation local. Out of band the term is
  r_a-swarm, or r_a-swarm * D with ``rewards.a_swarm_distance`` (Table II's "-dis" is
  r_a-swarm = -1). ``rewards.swarm_rule`` says
  when the agent gets it:

  - ``printed`` (Eq. 15 as printed): +r_swarm in band, the out-of-band term otherwise, on every
    step. An agent travelling alone gets no swarm term.
  - ``transition``: +r_swarm on the step the agent comes into band, the out-of-band term on the
    step it leaves the band, 0 while it stays in or stays out. Before the step, "in band" is
    judged among the agents travelling then; an agent travelling alone gets no swarm term.
  - ``shaping``: F = gamma * Phi(s') - Phi(s), Phi = r_swarm in band, the out-of-band term out
    of band, 0 for an agent that has arrived (terminal) or travels alone. Phi(s') is judged among
    the agents still travelling after the step, so the sum of F over an episode telescopes to
    gamma^T Phi(s_T) - Phi(s_0) whatever the route.
  - ``new_cell``: as ``printed``, but only on a step into a cell (on the continuous arena: a
    unit square) the agent has not been in during this episode.
  - ``progress``: as ``printed``, but only on a step that takes the agent nearer the goal than it
    has been in this episode, the distance measured along the free space
    (:mod:`swarm_nf_ros.world.distance`).
* The episode ends when every agent has arrived, or is truncated at ``max_steps``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from swarm_nf_ros._compiled import load
from swarm_nf_ros.config import RewardConfig, WorldConfig
from swarm_nf_ros.world.distance import goal_distance_field

if TYPE_CHECKING:
    from swarm_nf_ros.world._physics import Physics
else:
    Physics = load("world._physics").Physics

__all__ = ["Action", "Position", "StepInfo", "SwarmWorld"]

Position = tuple[float, float]
Action = int | tuple[float, float] | None
"""A grid move index (0-3), a direction (dx, dy) on the continuous arena, or None to stay."""


class StepInfo(NamedTuple):
    """What happened to one agent in one step."""

    crash: bool
    arrived: bool
    in_band: bool | None
    """Eq. 14 for this agent's nearest neighbour; None when no swarm term applied."""
    corner: bool = False
    """The crash was into a corner (Table II's r_c)."""


class SwarmWorld:
    """N agents in an arena with goal areas and the rewards of Table I or II."""

    metadata: dict[str, Any] = {"is_parallelizable": True}

    def __init__(
        self, world: WorldConfig, rewards: RewardConfig, gamma: float | None = None
    ) -> None:
        """``gamma``: the learners' discount, used by ``swarm_rule: shaping`` unless
        ``rewards.shaping_gamma`` is set (one of the two is needed for that rule)."""
        self.world = world
        self.rewards = rewards
        shaping_gamma = rewards.shaping_gamma if rewards.shaping_gamma is not None else gamma
        if rewards.swarm and rewards.swarm_rule == "shaping" and shaping_gamma is None:
            raise ValueError("swarm_rule shaping needs gamma or rewards.shaping_gamma")
        self.shaping_gamma = 1.0 if shaping_gamma is None else float(shaping_gamma)
        self._physics = Physics(world, rewards, self.shaping_gamma)
        if rewards.swarm and rewards.swarm_rule == "progress":
            self._physics.set_goal_distance_field(*goal_distance_field(world, self._physics))
        self.possible_agents = [f"agent_{i}" for i in range(world.n_agents)]
        self._index = {a: i for i, a in enumerate(self.possible_agents)}
        self.agents: list[str] = []
        """The agents still travelling in this episode."""
        self.positions: dict[str, Position] = {}
        self.step_count = 0
        self.swarm_in_band = False
        """After a step: every travelling agent's nearest neighbour was within the band."""

    def shortest_steps(self) -> list[int]:
        """Per agent, the fewest moves from its start into a goal area (walls only)."""
        raise NotImplementedError

    def nearest_distance(self, agent: str, among: list[str]) -> float | None:
        """D of Eq. 13 to ``agent``'s nearest other agent in ``among``; None if alone."""
        index = self._index
        return self._physics.nearest_distance(index[agent], [index[a] for a in among])

    def goal_distance(self, agent: str) -> float:
        """``agent``'s distance to the goal along the free space (``swarm_rule: progress``
        only; inf otherwise)."""
        return float(self._physics.goal_distance(self._index[agent]))

    # --- ParallelEnv API --------------------------------------------------------------------

    def reset(
        self, seed: int | np.random.SeedSequence | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, Position], dict[str, dict[str, Any]]]:
        """Put every agent on its start (``options["starts"]`` replaces the configured ones).
        The worlds draw no random numbers: ``seed`` is accepted for the ParallelEnv API."""
        starts = (options or {}).get("starts") or self.world.starts
        if len(starts) != len(self.possible_agents):
            raise ValueError(f"expected {len(self.possible_agents)} starts, got {len(starts)}")
        physics = self._physics
        physics.reset(starts)
        self.agents = list(self.possible_agents)
        self.positions = {a: physics.position(i) for i, a in enumerate(self.agents)}
        self.step_count = 0
        self.swarm_in_band = physics.swarm_in_band
        return dict(self.positions), {a: {} for a in self.agents}

    def step(
        self, actions: dict[str, Action]
    ) -> tuple[
        dict[str, Position],
        dict[str, float],
        dict[str, bool],
        dict[str, bool],
        dict[str, StepInfo],
    ]:
        """Move every travelling agent at once and hand out the rewards."""
        active = self.agents
        if not active:
            raise RuntimeError("step() on a finished episode: call reset()")
        physics = self._physics
        index = self._index
        for a in active:
            physics.set_action(index[a], actions.get(a))
        physics.step()
        self.step_count = physics.step_count
        self.swarm_in_band = physics.swarm_in_band
        truncated = physics.truncated
        positions = self.positions
        obs: dict[str, Position] = {}
        rewards: dict[str, float] = {}
        arrived: dict[str, bool] = {}
        truncs: dict[str, bool] = {}
        infos: dict[str, StepInfo] = {}
        for a in active:
            i = index[a]
            p = positions[a] = physics.position(i)
            reward, inside, crash, corner, in_band = physics.outcome(i)
            obs[a] = p
            rewards[a] = reward
            arrived[a] = inside
            truncs[a] = truncated and not inside
            infos[a] = StepInfo(crash, inside, in_band, corner)
        self.agents = [a for a in active if not (arrived[a] or truncated)]
        return obs, rewards, arrived, truncs, infos
