"""What the grid and the continuous arena share: the ParallelEnv shape, the episode, and the
rewards of Table I / Table II with the swarm terms of Eq. 13-15.

A subclass says how agents move (:meth:`SwarmWorld._move`); everything after the moves is here:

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
* The episode ends when every agent has arrived, or is truncated at ``max_steps``.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from swarm_nf_ros.config import RewardConfig, WorldConfig

__all__ = ["Action", "Moves", "Position", "StepInfo", "SwarmWorld"]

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


class Moves(NamedTuple):
    """The outcome of every travelling agent's move in one step."""

    targets: dict[str, Position]
    """Where agents that moved are now (crashed or staying agents are absent)."""
    crashed: set[str]
    corner: set[str]
    """Of the crashed, those that hit a corner."""
    arrived: set[str]


_Band = tuple[bool, float] | None
"""(in band, D) of an agent among others; None when it is alone."""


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
        self._band_before: dict[str, _Band] = {}
        """Per travelling agent, its band state among the agents travelling before the next
        step. Used by ``transition`` and ``shaping``."""
        self._visited: dict[str, set[tuple[float, float]]] = {}
        """Per agent, the cells it has been in this episode. Used by ``new_cell``."""
        self.possible_agents = [f"agent_{i}" for i in range(world.n_agents)]
        self.agents: list[str] = []
        self.positions: dict[str, Position] = {}
        self.step_count = 0
        self.np_random = np.random.default_rng()
        self.swarm_in_band = False
        """After a step: every travelling agent's nearest neighbour was within the band."""

    # --- what a subclass provides -----------------------------------------------------------

    def _move(self, actions: dict[str, Action]) -> Moves:
        raise NotImplementedError

    def _cell(self, p: Position) -> tuple[float, float]:
        """The cell ``p`` lies in, for ``swarm_rule: new_cell``."""
        return p

    def shortest_steps(self) -> list[int]:
        """Per agent, the fewest moves from its start into a goal area (walls only)."""
        raise NotImplementedError

    # --- ParallelEnv API --------------------------------------------------------------------

    def reset(
        self, seed: int | np.random.SeedSequence | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, Position], dict[str, dict[str, Any]]]:
        """Put every agent on its start. ``seed`` reseeds the world's own generator."""
        if seed is not None:
            self.np_random = np.random.default_rng(seed)
        starts = (options or {}).get("starts") or self.world.starts
        if len(starts) != len(self.possible_agents):
            raise ValueError(f"expected {len(self.possible_agents)} starts, got {len(starts)}")
        self.agents = list(self.possible_agents)
        self.positions = {a: (float(x), float(y)) for a, (x, y) in zip(self.agents, starts)}
        self.step_count = 0
        self.swarm_in_band = self._all_in_band(self.agents)
        self._band_before = self._band_states(self.agents)
        self._visited = {a: {self._cell(p)} for a, p in self.positions.items()}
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
        moves = self._move(actions)
        pos = self.positions
        pos.update(moves.targets)
        self.step_count += 1

        r = self.rewards
        corner_cost = r.crash if r.corner is None else r.corner
        obs: dict[str, Position] = {}
        rewards: dict[str, float] = {}
        arrived: dict[str, bool] = {}
        for a in active:
            inside = a in moves.arrived
            obs[a] = pos[a]
            arrived[a] = inside
            crash = 0.0
            if a in moves.crashed:
                crash = corner_cost if a in moves.corner else r.crash
            rewards[a] = crash + (r.goal if inside else 0.0)
        band_now: dict[str, _Band] = dict.fromkeys(active)
        if len(active) > 1:
            for a in active:
                band_now[a] = self._band(a, active)
        in_band = {a: None if b is None else b[0] for a, b in band_now.items()}
        self.swarm_in_band = len(active) > 1 and all(in_band.values())
        still = [a for a in active if not arrived[a]]
        band_after = self._band_states(still)
        if r.swarm:
            rule = r.swarm_rule
            for a in active:
                now = band_now[a]
                if rule == "printed":
                    if now is not None:
                        rewards[a] += self._term(now)  # Eq. 15
                elif rule == "transition":
                    before = self._band_before.get(a)
                    if now is not None and before is not None and now[0] != before[0]:
                        rewards[a] += self._term(now)
                elif rule == "new_cell":
                    if now is not None and self._cell(pos[a]) not in self._visited[a]:
                        rewards[a] += self._term(now)
                else:  # shaping
                    phi_before = self._potential(self._band_before.get(a))
                    phi_after = self._potential(band_after.get(a))
                    rewards[a] += self.shaping_gamma * phi_after - phi_before
        self._band_before = band_after
        for a in active:
            self._visited[a].add(self._cell(pos[a]))

        truncated = self.step_count >= self.world.max_steps
        truncs = {a: truncated and not arrived[a] for a in active}
        infos = {
            a: StepInfo(a in moves.crashed, arrived[a], in_band[a], a in moves.corner)
            for a in active
        }
        self.agents = [a for a in active if not (arrived[a] or truncated)]
        return obs, rewards, arrived, truncs, infos

    # --- Eq. 13-15 --------------------------------------------------------------------------

    def nearest_distance(self, agent: str, among: list[str]) -> float | None:
        """D of Eq. 13 to ``agent``'s nearest other agent in ``among``; None if alone."""
        x, y = self.positions[agent]
        best: float | None = None
        for b in among:
            if b != agent:
                bx, by = self.positions[b]
                d = math.hypot(x - bx, y - by)
                if best is None or d < best:
                    best = d
        return best

    def _band(self, agent: str, among: list[str]) -> _Band:
        d = self.nearest_distance(agent, among)
        if d is None:
            return None
        return self.rewards.min_dis <= d <= self.rewards.max_dis, d  # Eq. 14

    def _band_states(self, among: list[str]) -> dict[str, _Band]:
        """Per agent of ``among``: its band state among them, None when it is alone."""
        if len(among) < 2:
            return dict.fromkeys(among)
        return {a: self._band(a, among) for a in among}

    def _term(self, band: tuple[bool, float]) -> float:
        """The swarm term for a band state: r_swarm in band, r_a-swarm (or -D) out of it."""
        inside, d = band
        if inside:
            return self.rewards.r_swarm
        r_a = self.rewards.r_a_swarm
        return r_a * d if self.rewards.a_swarm_distance else r_a

    def _potential(self, band: _Band) -> float:
        """Phi of ``swarm_rule: shaping``: 0 when alone or arrived (``band`` None)."""
        return 0.0 if band is None else self._term(band)

    def _all_in_band(self, among: list[str]) -> bool:
        if len(among) < 2:
            return False
        return all(b is not None and b[0] for b in (self._band(a, among) for a in among))
