"""Tabular learners over the grid's cells: the standard methods the fuzzy actor-critic is judged
against. Each agent learns alone (independent learners), from its own cell, as the paper's
agent does from its own position.

* :class:`QLearning`: Watkins' one-step Q-learning,
  Q(s, a) += alpha (r + gamma max_b Q(s', b) - Q(s, a)), with r alone as the target on arrival.
* :class:`SarsaLambda`: SARSA(lambda) with replacing traces (Singh and Sutton 1996):
  delta = r + gamma Q(s', a') - Q(s, a), a' the action the policy then takes at s';
  e(s, a) = 1; Q += alpha delta e; e *= gamma lambda.

Both explore by Boltzmann over Q at the scenario's temperature (Eq. 6 with Q in place of A_j),
one uniform draw per decision from the agent's own stream, and act greedily with the first of
the largest values, as the fuzzy learner does. A step cut by the cap is not terminal: its
target bootstraps.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from swarm_nf_ros.config import BaselineConfig, LearnerConfig

__all__ = ["QLearning", "SarsaLambda", "TabularLearner", "make_tabular"]


class TabularLearner:
    """A Q table over the cells 1..width x 1..height and the four moves."""

    def __init__(
        self,
        baseline: BaselineConfig,
        learner: LearnerConfig,
        width: int,
        height: int,
        rng: np.random.Generator,
    ) -> None:
        self.baseline = baseline
        self.alpha = baseline.alpha
        self.gamma = learner.gamma
        self.temperature = learner.temperature
        self.width = width
        self.height = height
        q0 = learner.v_init if baseline.q_init is None else baseline.q_init
        self.q = np.full((width * height, learner.n_actions), q0, dtype=np.float64)
        """Q(s, a); state s = (x - 1) + (y - 1) * width."""
        self.rng = rng
        self.learning = True
        """False freezes the table (a greedy evaluation)."""
        self._s = -1
        self._a = -1

    def state(self, x: Sequence[float] | np.ndarray) -> int:
        """The table row of cell (x, y)."""
        cx, cy = int(x[0]), int(x[1])
        if not (1 <= cx <= self.width and 1 <= cy <= self.height and cx == x[0] and cy == x[1]):
            raise ValueError(f"({x[0]}, {x[1]}) is not a cell of the {self.width} x "
                             f"{self.height} grid")
        return (cx - 1) + (cy - 1) * self.width

    def choose(self, s: int, greedy: bool) -> int:
        """Boltzmann over Q(s, .) at the temperature, or the first of the largest."""
        row: list[float] = self.q[s].tolist()  # four values: plain floats are faster than numpy here
        top = max(row)
        if greedy:
            return row.index(top)
        t = self.temperature
        e = [math.exp((q - top) / t) for q in row]
        u = self.rng.random() * sum(e)
        action, acc = 0, e[0]
        while acc <= u and action < len(e) - 1:  # inverse CDF, as the fuzzy learner draws
            action += 1
            acc += e[action]
        return action

    def reset(self, x: Any) -> None:
        self._s = self.state(x)
        self._a = -1

    def act(self, greedy: bool = False) -> int:
        if self._s < 0:
            raise RuntimeError("act() before reset(): the learner has no current state")
        self._a = self.choose(self._s, greedy)
        return self._a

    def update(
        self, reward: float, x_next: Any, terminal: bool, crashed: bool = False
    ) -> float:
        """Learn from the step just taken; returns its TD error. A crash is learnt like any
        step (``crashed`` is accepted for the episode loop and not used)."""
        raise NotImplementedError


class QLearning(TabularLearner):
    """Watkins' one-step Q-learning."""

    def update(
        self, reward: float, x_next: Any, terminal: bool, crashed: bool = False
    ) -> float:
        s, a = self._s, self._a
        s2 = self.state(x_next)
        target = reward if terminal else reward + self.gamma * max(self.q[s2].tolist())
        td = target - float(self.q[s, a])
        if self.learning:
            self.q[s, a] += self.alpha * td
        self._s = s2
        return td


class SarsaLambda(TabularLearner):
    """SARSA(lambda) with replacing traces; the next action is drawn here, and ``act`` takes
    it."""

    def __init__(
        self,
        baseline: BaselineConfig,
        learner: LearnerConfig,
        width: int,
        height: int,
        rng: np.random.Generator,
    ) -> None:
        super().__init__(baseline, learner, width, height, rng)
        self.trace_decay = baseline.trace_decay
        self.e = np.zeros_like(self.q)
        """The eligibility traces, cleared at every episode's start."""
        self._next = -1

    def reset(self, x: Any) -> None:
        super().reset(x)
        self.e[:] = 0.0
        self._next = -1

    def act(self, greedy: bool = False) -> int:
        if self._next >= 0 and not greedy:
            self._a, self._next = self._next, -1
            return self._a
        self._next = -1
        return super().act(greedy)

    def update(
        self, reward: float, x_next: Any, terminal: bool, crashed: bool = False
    ) -> float:
        s, a = self._s, self._a
        s2 = self.state(x_next)
        if terminal:
            td = reward - float(self.q[s, a])
        else:
            self._next = self.choose(s2, False)
            td = reward + self.gamma * float(self.q[s2, self._next]) - float(self.q[s, a])
        if self.learning:
            self.e[s, a] = 1.0
            self.q += (self.alpha * td) * self.e
            self.e *= self.gamma * self.trace_decay
        self._s = s2
        return td


def make_tabular(
    baseline: BaselineConfig, learner: LearnerConfig, width: int, height: int,
    rng: np.random.Generator,
) -> TabularLearner:
    """The learner ``baseline.algorithm`` names."""
    cls = QLearning if baseline.algorithm == "qlearning" else SarsaLambda
    return cls(baseline, learner, width, height, rng)
