"""The worlds as a PettingZoo ``ParallelEnv``: a thin adapter over :mod:`swarm_nf_ros.world`.

The world classes stay the one implementation of the arena, the moves and the rewards; this
class gives them gymnasium spaces, numpy observations and dict infos:

* observation: what the paper's agent observes, its own position (x, y) as a ``Box`` over the
  arena (cells 1..width x 1..height on the grid, [0, width] x [0, height] in continuous space);
  with ``learner.inputs: position+neighbour`` also the offset (dx, dy) to its nearest other
  agent, clipped to +-``neighbour_clip`` (:func:`swarm_nf_ros.core.observation.observe`).
* action: on the grid ``Discrete(5)``, the moves up, down, left, right (0-3, as
  :data:`swarm_nf_ros.world.MOVES`) and 4 to stay; in continuous space a direction (dx, dy),
  sampled from the ``Box`` [-1, 1]^2: the world moves ``step_length`` along any finite
  direction, and (0, 0) stays. A live agent given no action stays (as in the ROS world).
* terminations: the agent arrived in a goal area on this step; truncations: the episode hit
  ``world.max_steps`` with the agent still travelling. Either removes it from ``agents``.
* infos: per agent ``crash``, ``corner``, ``arrived``, ``in_band`` (Eq. 14 for its nearest
  neighbour, None when no swarm term applied) and ``swarm_in_band`` (every travelling agent's
  nearest neighbour in band after the step).

The worlds draw no random numbers: ``reset(seed=...)`` is accepted and an episode depends on
the actions alone.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from swarm_nf_ros.config import ScenarioConfig
from swarm_nf_ros.core.observation import observe
from swarm_nf_ros.env.render import HumanWindow, render_rgb
from swarm_nf_ros.errors import ConfigError, SwarmNfError
from swarm_nf_ros.scenarios import resolve
from swarm_nf_ros.world import Action, SwarmWorld, make_world

__all__ = ["STAY", "EnvError", "SwarmParallelEnv", "parallel_env"]

STAY = 4
"""The grid's ``Discrete(5)`` action that stays where it is."""

RENDER_MODES = ("human", "rgb_array")
RENDER_FPS = 10
"""Frames per second of ``render_mode="human"``: one step per 0.1 s, the ROS system's sim
time (``step_period``)."""


class EnvError(SwarmNfError, ValueError):
    """An action outside the agent's action space, or a step on a finished episode."""


class SwarmParallelEnv(ParallelEnv):  # type: ignore[misc]  # pettingzoo ships no types
    """One scenario's world (grid or continuous, 1-N agents) as a PettingZoo ``ParallelEnv``."""

    metadata: dict[str, Any] = {
        "name": "swarm_nf_v0", "render_modes": list(RENDER_MODES), "render_fps": RENDER_FPS,
        "is_parallelizable": True,
    }

    def __init__(self, scenario: ScenarioConfig, render_mode: str | None = None) -> None:
        if render_mode is not None and render_mode not in RENDER_MODES:
            raise ConfigError(f"render_mode: must be one of {[None, *RENDER_MODES]}, "
                              f"got {render_mode!r}")
        self.scenario = scenario
        self.render_mode = render_mode
        self.world: SwarmWorld = make_world(scenario.world, scenario.rewards, scenario.learner.gamma)
        """The world this env adapts; its state is the env's state."""
        self.possible_agents: list[str] = list(self.world.possible_agents)
        self.agents: list[str] = []
        self._index = {a: i for i, a in enumerate(self.possible_agents)}
        w = scenario.world
        self._grid = w.space == "grid"
        lo = 1.0 if self._grid else 0.0
        low = [lo, lo]
        high = [float(w.width), float(w.height)]
        learner = scenario.learner
        self._inputs = learner.inputs
        self._clip = learner.neighbour_clip
        if learner.inputs == "position+neighbour":
            low += [-learner.neighbour_clip] * 2
            high += [learner.neighbour_clip] * 2
        self.state_space = spaces.Box(np.tile(low[:2], (len(self.possible_agents), 1)),
                                      np.tile(high[:2], (len(self.possible_agents), 1)),
                                      dtype=np.float64)
        """Where :meth:`state` lies: every agent's position in the arena, shape (N, 2)."""
        self._window = HumanWindow(f"{self.metadata['name']}: {scenario.name}", RENDER_FPS) \
            if render_mode == "human" else None
        self.observation_spaces = {
            a: spaces.Box(np.array(low), np.array(high), dtype=np.float64)
            for a in self.possible_agents
        }
        self.action_spaces: dict[str, spaces.Space[Any]] = {
            a: spaces.Discrete(5) if self._grid
            else spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float64)
            for a in self.possible_agents
        }

    # --- spaces -------------------------------------------------------------------------------

    def observation_space(self, agent: str) -> spaces.Box:
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Space[Any]:
        return self.action_spaces[agent]

    # --- the episode --------------------------------------------------------------------------

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, dict[str, Any]]]:
        """Every agent on its start; ``options["starts"]`` replaces the configured starts."""
        world_seed = None if seed is None else np.random.SeedSequence(seed, spawn_key=(0,))
        self.world.reset(seed=world_seed, options=options)
        self.agents = list(self.world.agents)
        self._draw()
        return {a: self._observe(a) for a in self.agents}, {a: {} for a in self.agents}

    def step(
        self, actions: Mapping[str, Any]
    ) -> tuple[
        dict[str, np.ndarray],
        dict[str, float],
        dict[str, bool],
        dict[str, bool],
        dict[str, dict[str, Any]],
    ]:
        """Move every live agent at once (one given no action stays); the five dicts hold the
        agents that were live at the start of the step."""
        if not self.agents:
            raise EnvError("step() on a finished episode: call reset()")
        world_actions = {a: self._world_action(a, actions[a]) for a in self.agents if a in actions}
        positions, rewards, terminations, truncations, steps = self.world.step(world_actions)
        self.agents = list(self.world.agents)
        band = self.world.swarm_in_band
        obs = {a: self._observe(a) for a in positions}
        infos = {
            a: {"crash": s.crash, "corner": s.corner, "arrived": s.arrived, "in_band": s.in_band,
                "swarm_in_band": band}
            for a, s in steps.items()
        }
        self._draw()
        return obs, rewards, terminations, truncations, infos

    def render(self) -> np.ndarray | None:
        """The arena and the agents as an RGB array (``render_mode="rgb_array"``); with
        ``"human"`` it redraws the window (as every ``reset`` and ``step`` does) and returns
        None; without a render mode, None."""
        if self.render_mode == "rgb_array":
            return self._picture()
        self._draw()
        return None

    def close(self) -> None:
        """Close the window of ``render_mode="human"``, if one is open."""
        if self._window is not None:
            self._window.close()

    def state(self) -> np.ndarray:
        """Every agent's position, in ``possible_agents`` order (arrived agents stay where they
        arrived): shape (N, 2)."""
        positions = self.world.positions
        return np.array([positions[a] for a in self.possible_agents], dtype=np.float64)

    # --- the boundary -------------------------------------------------------------------------

    def _picture(self) -> np.ndarray:
        return render_rgb(self.scenario.world, self.world.positions, self.agents,
                          self.possible_agents)

    def _draw(self) -> None:
        if self._window is not None:
            self._window.show(self._picture())

    def _observe(self, agent: str) -> np.ndarray:
        positions = self.world.positions
        if self._inputs == "position":
            return np.array(positions[agent], dtype=np.float64)
        poses = [positions[b] for b in self.possible_agents]
        return np.array(observe(self._inputs, self._clip, poses, self._index[agent]),
                        dtype=np.float64)

    def _world_action(self, agent: str, action: Any) -> Action:
        if self._grid:
            if isinstance(action, bool) or not isinstance(action, int | np.integer) \
                    or not 0 <= action <= STAY:
                raise EnvError(f"{agent}: a grid action is an integer 0-4 (up, down, left, "
                               f"right, stay), got {action!r}")
            return None if action == STAY else int(action)
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (2,) or not np.isfinite(a).all():
            raise EnvError(f"{agent}: a continuous action is a finite direction (dx, dy), "
                           f"got {action!r}")
        return (float(a[0]), float(a[1]))


def parallel_env(
    scenario: str | None = None,
    config: str | Path | None = None,
    overrides: Sequence[str | Mapping[str, Any]] = (),
    render_mode: str | None = None,
) -> SwarmParallelEnv:
    """A preset (default paper-b-swarm) or a scenario YAML file, with ``section.key=value``
    overrides (:func:`swarm_nf_ros.scenarios.resolve`), as a PettingZoo ``ParallelEnv``."""
    return SwarmParallelEnv(resolve(scenario, config, overrides), render_mode)
