"""One episode of per-agent learners through the ``ParallelEnv`` API.

Any learner with the fuzzy actor-critic's three calls (``reset``, ``act``, ``update``; see
:class:`Learner`) runs here: :class:`swarm_nf_ros.core.actor_critic.FuzzyActorCritic` and the
tabular baselines (:mod:`swarm_nf_ros.baselines`). The loop is the headless runner's
(:func:`swarm_nf_ros.train.run_episode`), which drives the world classes directly for speed;
``tests/env/test_episode.py`` checks that the two give the same episode, step for step, for
the same seed.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Protocol

from swarm_nf_ros.env.parallel import SwarmParallelEnv
from swarm_nf_ros.results import EpisodeResult
from swarm_nf_ros.world import MOVES, Position

__all__ = ["Learner", "run_env_episode"]


class Learner(Protocol):
    """What an agent's learner offers the episode loop (Steps 1-9 of the paper)."""

    def reset(self, x: Any) -> None:
        """Observe the start."""

    def act(self, greedy: bool = False) -> int | tuple[float, float]:
        """A move index 0-3, or (continuous arena) a direction."""

    def update(self, reward: float, x_next: Any, terminal: bool, crashed: bool = False) -> Any:
        """Learn from the step's reward and the next observation; ``crashed``: the world says
        the move was a crash."""


def run_env_episode(
    env: SwarmParallelEnv,
    learners: Sequence[Learner],
    *,
    greedy: bool = False,
    record_route: bool = False,
) -> EpisodeResult:
    """One episode from the starts until every agent arrived or the cap, the learners fed
    through ``env``'s observations, rewards and terminations."""
    obs, _ = env.reset()
    names = env.possible_agents
    index = {a: i for i, a in enumerate(names)}
    continuous = env.scenario.world.space == "continuous"

    def to_env(action: int | tuple[float, float]) -> Any:
        if continuous and not isinstance(action, tuple):
            return MOVES[action]  # a discrete learner's move on the continuous arena
        return action

    for a in names:
        learners[index[a]].reset(obs[a])

    def where(x: Any) -> Position:
        return (float(x[0]), float(x[1]))

    route = [[where(obs[a])] for a in names] if record_route else None
    arrivals: list[int | None] = [None] * len(names)
    rewards = [0.0] * len(names)
    t = together = in_band = 0
    meet_step: int | None = None
    after = in_band_after = agent_steps = agent_in_band = 0
    while env.agents:
        travelling = list(env.agents)
        actions = {a: to_env(learners[index[a]].act(greedy)) for a in travelling}
        obs, rew, term, _trunc, info = env.step(actions)
        t += 1
        if len(travelling) > 1:
            band = bool(info[travelling[0]]["swarm_in_band"])
            together += 1
            in_band += band
            if meet_step is None and band:
                meet_step = t
            if meet_step is not None:
                after += 1
                in_band_after += band
            agent_steps += len(travelling)
            agent_in_band += sum(bool(info[a]["in_band"]) for a in travelling)
        for a, x in obs.items():
            i = index[a]
            learners[i].update(rew[a], x, term[a], bool(info[a]["crash"]))
            rewards[i] += rew[a]
            if term[a]:
                arrivals[i] = t
            if route is not None:
                route[i].append(where(x))
    return EpisodeResult(
        t, any(s is None for s in arrivals), arrivals, together, in_band, rewards, route,
        meet_step=meet_step, together_after_meeting=after, in_band_after_steps=in_band_after,
        agent_steps=agent_steps, agent_in_band_steps=agent_in_band,
    )
