"""One episode of per-agent learners (Steps 1-9 of the paper), and the greedy evaluation.

This is the one episode loop: the headless runner (:mod:`swarm_nf_ros.train`), the PettingZoo
env (:mod:`swarm_nf_ros.env.episode`) and the tabular baselines all run it, so the formation
figures of an :class:`~swarm_nf_ros.results.EpisodeResult` are counted in one place. What it
drives is a :class:`Stepper`: :class:`WorldStepper` steps a world class directly and builds
each learner's input as :func:`swarm_nf_ros.core.observation.observe` does (the fast path), and
``env.episode.EnvStepper`` steps a ``SwarmParallelEnv``.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping, Sequence
from typing import Any, Protocol

from swarm_nf_ros.config import LearnerConfig
from swarm_nf_ros.core.observation import observe
from swarm_nf_ros.results import EpisodeResult
from swarm_nf_ros.world import Action, Position, StepInfo, SwarmWorld

__all__ = [
    "Learner", "StepOut", "Stepper", "WorldStepper", "evaluate_greedy", "run_episode",
]


class Learner(Protocol):
    """What an agent's learner offers the episode loop."""

    learning: bool

    def reset(self, x: Any) -> None:
        """Observe the start."""

    def act(self, greedy: bool = False) -> Any:
        """A move index 0-3, or (continuous arena) a direction."""

    def update(self, reward: float, x_next: Any, terminal: bool, crashed: bool = False) -> Any:
        """Learn from the step's reward and the next input; ``crashed``: the world says the
        move was a crash."""


StepOut = tuple[
    Mapping[str, Any], Mapping[str, float], Mapping[str, bool], Mapping[str, bool],
    Mapping[str, StepInfo],
]
"""Per agent travelling at the step's start: its next input, reward, whether it arrived
(terminal), whether the episode was cut, and what happened to it (the world's step, with the
learners' inputs in place of the positions)."""


class Stepper(Protocol):
    """A world as the episode loop sees it: ``start`` and ``step`` move it; ``state`` is the
    world they move, whose ``agents``, ``step_count``, ``swarm_in_band`` and ``positions`` the
    loop reads on every step."""

    possible_agents: Sequence[str]
    state: SwarmWorld

    def start(self) -> Mapping[str, Any]:
        """Every agent on its start; each agent's input."""

    def step(self, actions: dict[str, Any]) -> StepOut: ...


class WorldStepper:
    """A world class stepped directly, each learner's input built from every agent's pose
    (``learner.inputs``); an arrived agent's pose stays where it arrived. With the position
    alone as input, ``step`` is the world's own."""

    def __init__(self, world: SwarmWorld, learner: LearnerConfig) -> None:
        self.state = self.world = world
        self.possible_agents: Sequence[str] = world.possible_agents
        self._own_position = learner.inputs == "position"
        self._inputs = learner.inputs
        self._clip = learner.neighbour_clip
        self._index = {a: i for i, a in enumerate(self.possible_agents)}
        if self._own_position:
            self.step = world.step  # type: ignore[method-assign]

    def _input(self, agent: str) -> tuple[float, ...]:
        positions = self.world.positions
        poses = [positions[b] for b in self.possible_agents]
        return observe(self._inputs, self._clip, poses, self._index[agent])

    def start(self) -> Mapping[str, Any]:
        obs, _ = self.world.reset()
        if self._own_position:
            return obs
        return {a: self._input(a) for a in self.possible_agents}

    def step(self, actions: dict[str, Action]) -> StepOut:
        obs, rewards, arrived, truncated, infos = self.world.step(actions)
        return {a: self._input(a) for a in obs}, rewards, arrived, truncated, infos


def run_episode(
    stepper: Stepper,
    learners: Sequence[Learner],
    *,
    greedy: bool = False,
    record_route: bool = False,
) -> EpisodeResult:
    """One episode: every agent from its start until all arrived or the cap (Step 1-9)."""
    names = stepper.possible_agents
    index = {a: i for i, a in enumerate(names)}
    inputs = stepper.start()
    for a in names:
        learners[index[a]].reset(inputs[a])
    act = {a: learners[index[a]].act for a in names}
    update = {a: learners[index[a]].update for a in names}
    state = stepper.state
    positions = state.positions
    route = [[positions[a]] for a in names] if record_route else None
    step = stepper.step
    arrivals: list[int | None] = [None] * len(names)
    rewards = [0.0] * len(names)
    together = in_band = 0
    meet_step: int | None = None
    after = in_band_after = agent_steps = agent_in_band = 0
    while state.agents:
        travelling = state.agents
        actions: dict[str, Any] = {a: act[a](greedy) for a in travelling}
        inputs, rew, term, _trunc, info = step(actions)
        t = state.step_count
        if len(travelling) > 1:
            band = state.swarm_in_band
            together += 1
            in_band += band
            if meet_step is None and band:
                meet_step = t
            if meet_step is not None:
                after += 1
                in_band_after += band
            agent_steps += len(travelling)
            agent_in_band += sum(bool(info[a].in_band) for a in travelling)
        for a, x in inputs.items():
            r = rew[a]
            update[a](r, x, term[a], info[a].crash)
            i = index[a]
            rewards[i] += r
            if term[a]:
                arrivals[i] = t
            if route is not None:
                route[i].append(positions[a])
    return EpisodeResult(
        state.step_count, any(s is None for s in arrivals), arrivals, together, in_band,
        rewards, route, meet_step=meet_step, together_after_meeting=after,
        in_band_after_steps=in_band_after, agent_steps=agent_steps,
        agent_in_band_steps=agent_in_band,
    )


def evaluate_greedy(stepper: Stepper, learners: Sequence[Learner]) -> EpisodeResult:
    """One greedy episode (argmax, learning off) from the starts, with the routes. It runs on
    copies: the learners given stay exactly as they are."""
    evaluated = copy.deepcopy(list(learners))
    for learner in evaluated:
        learner.learning = False
    return run_episode(stepper, evaluated, greedy=True, record_route=True)
