"""The discrete arena of Section 3.1, shaped like PettingZoo's ``ParallelEnv``.

Rules (the paper leaves the collision rules unstated; these are ours, see the README):

* Cells are 1..width by 1..height with walls on four sides. Action 0, 1, 2, 3 moves one cell up
  (+y), down (-y), left (-x), right (+x); ``None`` stays (the ROS world's missing action).
* All agents move at once. A move out of the arena is a wall crash. A move into a cell another
  agent also moves into, into the cell of an agent that stays, or a swap of two agents' cells is an
  agent crash. Crashed agents stay where they were and get r_o; blocking may cascade and is
  resolved until no move conflicts. Following an agent that moves away is allowed.
* An agent entering a goal area gets r_goal and arrives: its episode ends, it leaves the arena
  (it blocks nobody and counts in nobody's swarm distance) and waits for the others.
* Swarm term (Eq. 13-15): after the moves, each agent that was travelling at the start of the step
  is "in band" if D, the distance to its nearest other such agent, satisfies
  min_dis <= D <= max_dis (Eq. 14). With two agents D is Eq. 13's pairwise distance; with more,
  "nearest neighbour" keeps both cohesion and separation local. ``rewards.swarm_rule`` says
  what the agent gets for it:

  - ``printed`` (Eq. 15 as printed): +r_swarm in band, r_a-swarm otherwise, on every step.
    An agent travelling alone gets no swarm term.
  - ``transition``: +r_swarm on the step the agent comes into band, r_a-swarm on the step it
    leaves the band, 0 while it stays in or stays out. Before the step, "in band" is judged
    among the agents travelling then; an agent travelling alone gets no swarm term.
  - ``shaping``: F = gamma * Phi(s') - Phi(s), Phi = r_swarm in band, r_a-swarm out of band,
    0 for an agent that has arrived (terminal) or travels alone. Phi(s') is judged among the
    agents still travelling after the step, so the sum of F over an episode telescopes to
    gamma^T Phi(s_T) - Phi(s_0) whatever the route.
  - ``new_cell``: as ``printed``, but only on a step into a cell the agent has not been in
    during this episode (a crashed agent stays, so it gets none).
* The episode ends when every agent has arrived, or is truncated at ``max_steps``.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from swarm_nf_ros.config import RewardConfig, WorldConfig

__all__ = ["MOVES", "GridWorld", "StepInfo"]

MOVES: tuple[tuple[int, int], ...] = ((0, 1), (0, -1), (-1, 0), (1, 0))
"""Action j as a cell offset: up, down, left, right."""

Position = tuple[float, float]


class StepInfo(NamedTuple):
    """What happened to one agent in one step."""

    crash: bool
    arrived: bool
    in_band: bool | None
    """Eq. 14 for this agent's nearest neighbour; None when no swarm term applied."""


class GridWorld:
    """N agents on a grid with walls, goal areas and the rewards of Table I."""

    metadata: dict[str, Any] = {"name": "swarm_nf_grid_v0", "is_parallelizable": True}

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
        self._band_before: dict[str, bool | None] = {}
        """Per travelling agent, in band among the agents travelling before the next step
        (None: alone). Used by ``transition`` and ``shaping``."""
        self._visited: dict[str, set[Position]] = {}
        """Per agent, the cells it has been in this episode. Used by ``new_cell``."""
        self.possible_agents = [f"agent_{i}" for i in range(world.n_agents)]
        self.agents: list[str] = []
        self.positions: dict[str, Position] = {}
        self.step_count = 0
        self.np_random = np.random.default_rng()
        self.swarm_in_band = False
        """After a step: every travelling agent's nearest neighbour was within the band."""
        self._goal_cells = frozenset(
            (float(x), float(y))
            for g in world.goals
            for x in range(math.ceil(g.x[0]), math.floor(g.x[1]) + 1)
            for y in range(math.ceil(g.y[0]), math.floor(g.y[1]) + 1)
        )

    # --- ParallelEnv API --------------------------------------------------------------------

    def reset(
        self, seed: int | np.random.SeedSequence | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, Position], dict[str, dict[str, Any]]]:
        """Put every agent on its start cell. ``seed`` reseeds the world's own generator."""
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
        self._visited = {a: {p} for a, p in self.positions.items()}
        return dict(self.positions), {a: {} for a in self.agents}

    def step(
        self, actions: dict[str, int | None]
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
        pos = self.positions
        width, height = self.world.width, self.world.height
        targets: dict[str, Position] = {}
        crashed: set[str] = set()
        staying: set[str] = set()
        for a in active:
            action = actions.get(a)
            if action is None:
                staying.add(a)
                continue
            dx, dy = MOVES[action]
            x, y = pos[a]
            tx, ty = x + dx, y + dy
            if 1 <= tx <= width and 1 <= ty <= height:
                targets[a] = (tx, ty)
            else:
                crashed.add(a)
                staying.add(a)
        if len(active) > 1:
            self._resolve_collisions(targets, staying, crashed)
        pos.update(targets)
        self.step_count += 1

        r = self.rewards
        goal_cells = self._goal_cells
        obs: dict[str, Position] = {}
        rewards: dict[str, float] = {}
        arrived: dict[str, bool] = {}
        for a in active:
            p = pos[a]
            inside = p in goal_cells
            obs[a] = p
            arrived[a] = inside
            rewards[a] = (r.crash if a in crashed else 0.0) + (r.goal if inside else 0.0)
        in_band: dict[str, bool | None] = dict.fromkeys(active)
        if len(active) > 1:
            for a in active:
                in_band[a] = self._in_band(a, active)
            self.swarm_in_band = all(in_band.values())
        else:
            self.swarm_in_band = False
        still = [a for a in active if not arrived[a]]
        band_after = self._band_states(still)
        if r.swarm:
            rule = r.swarm_rule
            for a in active:
                now = in_band[a]
                if rule == "printed":
                    if now is not None:
                        rewards[a] += r.r_swarm if now else r.r_a_swarm  # Eq. 15
                elif rule == "transition":
                    before = self._band_before.get(a)
                    if now is not None and before is not None and now != before:
                        rewards[a] += r.r_swarm if now else r.r_a_swarm
                elif rule == "new_cell":
                    seen = self._visited[a]
                    if now is not None and pos[a] not in seen:
                        rewards[a] += r.r_swarm if now else r.r_a_swarm
                else:  # shaping
                    phi_before = self._potential(self._band_before.get(a))
                    phi_after = self._potential(band_after.get(a))
                    rewards[a] += self.shaping_gamma * phi_after - phi_before
        self._band_before = band_after
        for a in active:
            self._visited[a].add(pos[a])

        truncated = self.step_count >= self.world.max_steps
        truncs = {a: truncated and not arrived[a] for a in active}
        infos = {a: StepInfo(a in crashed, arrived[a], in_band[a]) for a in active}
        self.agents = [a for a in active if not (arrived[a] or truncated)]
        return obs, rewards, arrived, truncs, infos

    # --- rules ------------------------------------------------------------------------------

    def _resolve_collisions(
        self, targets: dict[str, Position], staying: set[str], crashed: set[str]
    ) -> None:
        pos = self.positions
        changed = True
        while changed:
            changed = False
            claims: dict[Position, int] = {}
            for t in targets.values():
                claims[t] = claims.get(t, 0) + 1
            held = {pos[a] for a in staying}
            for a, t in list(targets.items()):
                blocked = claims[t] > 1 or t in held
                if not blocked:
                    for b, tb in targets.items():
                        if b != a and t == pos[b] and tb == pos[a]:
                            blocked = True  # a swap
                            break
                if blocked:
                    del targets[a]
                    staying.add(a)
                    crashed.add(a)
                    changed = True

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

    def _in_band(self, agent: str, among: list[str]) -> bool:
        d = self.nearest_distance(agent, among)
        return d is not None and self.rewards.min_dis <= d <= self.rewards.max_dis  # Eq. 14

    def _band_states(self, among: list[str]) -> dict[str, bool | None]:
        """Per agent of ``among``: in band among them, None when it is alone."""
        if len(among) < 2:
            return dict.fromkeys(among)
        return {a: self._in_band(a, among) for a in among}

    def _potential(self, band: bool | None) -> float:
        """Phi of ``swarm_rule: shaping``: 0 when alone or arrived (``band`` None)."""
        if band is None:
            return 0.0
        return self.rewards.r_swarm if band else self.rewards.r_a_swarm

    def _all_in_band(self, among: list[str]) -> bool:
        return len(among) > 1 and all(self._in_band(a, among) for a in among)

    def shortest_steps(self) -> list[int]:
        """Per agent, the fewest moves from its start into a goal area (walls only)."""
        out = []
        for sx, sy in self.world.starts:
            best = min(
                _axis_gap(sx, g.x) + _axis_gap(sy, g.y) for g in self.world.goals
            )
            out.append(int(best))
        return out


def _axis_gap(v: float, span: tuple[float, float]) -> float:
    lo, hi = math.ceil(span[0]), math.floor(span[1])
    return max(lo - v, 0.0, v - hi)
