"""The actor-critic on top of the fuzzy net (Section 2.2, Eq. 4-6 and 10-12).

One :class:`FuzzyActorCritic` is one agent's whole internal model. Its life in an episode::

    learner.reset(x0)                  # observe the start (Step 1-3)
    while not done:
        a = learner.act()              # Eq. 5, 6 (Step 4-5)
        r, x, done = world.step(a)
        learner.update(r, x, done)     # Eq. 10-12 (Step 6-7)

The headless runner and the ROS agent node both drive it exactly so, which is what makes their
runs identical for the same seed.

With ``actions: combined`` (Section 3.2) ``act()`` returns a direction instead of an index: the
primary direction a_1 is drawn by Eq. 6 over the four basis directions, a_2 is the better of the
two orthogonal to it, and the move is k_1 a_1 + k_2 a_2 (Eq. 8) with k_i = max(A_i, 0) from
Eq. 5, scaled to unit length; its value is ||k||_2 (Eq. 9, z = 2) and the probability of the
dominant pair P(a_1) + P(a_2) (Eq. 7). Eq. 12 then updates the actor weights of both a_1 and a_2,
each scaled by the part of the unit move that went along it, k_i / ||k||_2 (the move's
component along a_i): the TD error judges the move actually made, and each direction is credited
as much as it shaped that move. For an axis-aligned move (k_2 = 0) this is Eq. 12 exactly.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
import zipfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from swarm_nf_ros.config import LearnerConfig, from_mapping, to_mapping
from swarm_nf_ros.core.fuzzy import Activation, FuzzyNet
from swarm_nf_ros.errors import CheckpointError, ConfigError

__all__ = ["FORMAT", "VERSION", "FuzzyActorCritic"]

FORMAT = "swarm_nf_ros.learner"
VERSION = 1
_STRUCTURAL = ("sigma", "threshold", "n_actions", "actions", "inputs", "neighbour_clip")
_BASIS: tuple[tuple[float, float], ...] = ((0.0, 1.0), (0.0, -1.0), (-1.0, 0.0), (1.0, 0.0))
"""The four basis directions a_j of the combined moves: up, down, left, right."""
_ORTHOGONAL = ((2, 3), (2, 3), (0, 1), (0, 1))
"""For each basis direction, the two orthogonal to it."""


class FuzzyActorCritic:
    """A fuzzy net with a critic V (Eq. 4) and an actor A_j (Eq. 5) learning by TD error."""

    def __init__(
        self,
        config: LearnerConfig,
        n_inputs: int = 2,
        rng: np.random.Generator | None = None,
    ) -> None:
        self.config = config
        # Combined moves live in continuous space, where an input never repeats: no memo.
        self.net = FuzzyNet(
            n_inputs, config.sigma, config.threshold, memo=config.actions == "discrete"
        )
        self.rng = rng if rng is not None else np.random.default_rng()
        self.learning = True
        """False freezes v and w; the net still grows so that new inputs can be classified."""
        self.v: list[float] = []
        """Critic weights v_k, one per rule."""
        self.w: list[list[float]] = []
        """Actor weights w_kj, one row of m per rule."""
        self._w_sums = [0.0] * config.n_actions
        """sum_k w_kj, kept up to date for ``actor_normalization: weights``."""
        self._x: tuple[float, ...] | None = None
        self._act: Activation | None = None
        self._action: int | None = None
        self._credit: tuple[tuple[int, float], ...] = ()
        """Per actor column updated by Eq. 12 for the latest action, its share of the move."""
        self.last_td = 0.0
        """The TD error of the latest update (Eq. 10)."""
        self.last_value = 0.0
        """V(x(t)) used by the latest update (Eq. 4)."""
        self.last_action_value = 0.0
        """The value of the latest action: A_j, or A_new of Eq. 9 for a combined move."""
        self.last_action_probability = 0.0
        """Its probability: Eq. 6, or Eq. 7 for a combined move."""

    # --- network structure -----------------------------------------------------------------

    def _observe(self, x: tuple[float, ...]) -> tuple[Activation, bool]:
        """Step 2-3: grow the net for ``x`` (Eq. 3), weights of new rules from Table I."""
        act, created = self.net.observe(x)
        if created:
            cfg = self.config
            self.v.extend([cfg.v_init] * created)
            self.w.extend([[cfg.w_init] * cfg.n_actions for _ in range(created)])
            for j in range(cfg.n_actions):
                self._w_sums[j] += cfg.w_init * created
        return act, created > 0

    # --- Eq. 4-6 ---------------------------------------------------------------------------

    def value(self, act: Activation) -> float:
        """Eq. 4: V(x) = sum_k v_k phi_k / sum_k phi_k."""
        v = self.v
        total = 0.0
        for k, p in zip(act.rules, act.phi):
            total += v[k] * p
        return total / act.phi_sum

    def action_values(self, act: Activation) -> list[float]:
        """Eq. 5: A_j(x) = sum_k w_kj phi_k / (sum_k phi_k  or, as printed, sum_k w_kj)."""
        w = self.w
        n0 = n1 = n2 = n3 = 0.0  # m = 4 (LearnerConfig checks it), unrolled: the hot loop
        for k, p in zip(act.rules, act.phi):
            row = w[k]
            n0 += row[0] * p
            n1 += row[1] * p
            n2 += row[2] * p
            n3 += row[3] * p
        num = [n0, n1, n2, n3]
        if self.config.actor_normalization == "firing":
            return [n / act.phi_sum for n in num]
        # As printed: sum over every rule. Eq. 5 is undefined where that sum is 0.
        return [n / s if s != 0.0 else 0.0 for n, s in zip(num, self._w_sums)]

    def probabilities(self, values: Sequence[float]) -> list[float]:
        """Eq. 6: the Boltzmann distribution over actions at temperature T."""
        top = max(values)
        t = self.config.temperature
        e = [math.exp((a - top) / t) for a in values]
        z = sum(e)
        return [x / z for x in e]

    # --- an episode ------------------------------------------------------------------------

    def reset(self, x: Sequence[float]) -> None:
        """Observe the first state of an episode (Step 1-3)."""
        self._x = tuple(float(c) for c in x)
        self._act = self._observe(self._x)[0]
        self._action = None

    def act(self, greedy: bool = False) -> int | tuple[float, float]:
        """Step 4-5: choose an action in the current state, by Eq. 6 or by argmax.

        Returns the action index, or with ``actions: combined`` the unit direction of Eq. 8.
        """
        if self._act is None:
            raise RuntimeError("act() before reset(): the learner has no current state")
        values = self.action_values(self._act)
        top = max(values)
        t = self.config.temperature
        e = [math.exp((a - top) / t) for a in values]
        z = sum(e)
        if greedy:
            action = values.index(top)
        else:
            # Eq. 6 by inverse CDF on one uniform draw, unnormalised to save a division.
            u = self.rng.random() * z
            action = 0
            acc = e[0]
            last = len(e) - 1
            while acc <= u and action < last:
                action += 1
                acc += e[action]
        self._action = action
        if self.config.actions == "discrete":
            p = e[action] / z
            self._credit = ((action, self._gain(p)),)
            self.last_action_value = values[action]
            self.last_action_probability = p
            return action
        return self._combine(action, values, e, z)

    def _gain(self, p: float) -> float:
        """The factor of Eq. 12 for an action of probability p: 1 as printed, 1 - p as the
        taken action's part of the policy gradient (``actor_update: policy_gradient``)."""
        return 1.0 if self.config.actor_update == "printed" else 1.0 - p

    def _combine(
        self, primary: int, values: Sequence[float], e: Sequence[float], z: float
    ) -> tuple[float, float]:
        """Eq. 7-9: the move made of ``primary`` and the better direction orthogonal to it
        (``e``: the unnormalised Eq. 6 weights, ``z`` their sum)."""
        o1, o2 = _ORTHOGONAL[primary]
        if values[o1] == values[o2]:
            partner = o1 if self.rng.random() < 0.5 else o2
        else:
            partner = o1 if values[o1] > values[o2] else o2
        k1 = max(values[primary], 0.0)
        k2 = max(values[partner], 0.0)
        norm = math.hypot(k1, k2)  # Eq. 9, z = 2
        self.last_action_probability = (e[primary] + e[partner]) / z  # Eq. 7
        self.last_action_value = norm
        if norm == 0.0:  # no direction has a positive value: move along the one drawn
            self._credit = ((primary, self._gain(e[primary] / z)),)
            return _BASIS[primary]
        c1, c2 = k1 / norm, k2 / norm
        self._credit = (
            (primary, c1 * self._gain(e[primary] / z)), (partner, c2 * self._gain(e[partner] / z))
        )
        b1, b2 = _BASIS[primary], _BASIS[partner]
        return (c1 * b1[0] + c2 * b2[0], c1 * b1[1] + c2 * b2[1])  # Eq. 8, unit length

    def update(self, reward: float, x_next: Sequence[float], terminal: bool) -> float:
        """Step 6-7: TD error of the last action (Eq. 10) and the weight updates (Eq. 11, 12).

        ``terminal`` marks arrival at a goal: the episode ends for this agent, and the value of
        what follows is 0. Returns the TD error.
        """
        if self._x is None or self._act is None or self._action is None:
            raise RuntimeError("update() before act(): no action to learn from")
        nxt = x_next if type(x_next) is tuple else tuple(map(float, x_next))
        act_now = self._act
        act_next, grew = self._observe(nxt)
        if grew:
            act_now = self.net.activation(self._x)  # new rules may fire for x(t) too
        v_now = self.value(act_now)
        v_next = 0.0 if terminal else self.value(act_next)
        cfg = self.config
        td = reward + cfg.gamma * v_next - v_now  # Eq. 10
        if self.learning:
            v, w, sums = self.v, self.w, self._w_sums
            dv = cfg.beta_v * td
            steps = [(a, cfg.beta_w * td * share) for a, share in self._credit]
            bound = cfg.actor_bound
            rules, phi = act_now.rules, act_now.phi
            if bound is not None:
                for k, p in zip(rules, phi):
                    v[k] += dv * p  # Eq. 11
                    row = w[k]
                    for a, dw in steps:  # Eq. 12, bounded: w_kj stays in [-b, b]
                        old = row[a]
                        row[a] = min(bound, max(-bound, old + dw * p))
                        sums[a] += row[a] - old
            elif len(steps) == 1:
                ((a, dw),) = steps
                acc = sums[a]
                for k, p in zip(rules, phi):
                    v[k] += dv * p  # Eq. 11
                    w[k][a] += dw * p  # Eq. 12: only the action taken
                    acc += dw * p
                sums[a] = acc
            else:  # a combined move: its two directions (Eq. 7-9)
                (a1, dw1), (a2, dw2) = steps
                acc1, acc2 = sums[a1], sums[a2]
                for k, p in zip(rules, phi):
                    v[k] += dv * p  # Eq. 11
                    row = w[k]
                    row[a1] += dw1 * p  # Eq. 12, both directions of a combined move
                    row[a2] += dw2 * p
                    acc1 += dw1 * p
                    acc2 += dw2 * p
                sums[a1], sums[a2] = acc1, acc2
        self.last_td = td
        self.last_value = v_now
        self._x = nxt
        self._act = None if terminal else act_next
        self._action = None
        return td

    # --- dense reference (tests and benchmarks) --------------------------------------------

    def dense_value_and_actions(self, x: Sequence[float]) -> tuple[float, list[float]]:
        """Eq. 4 and 5 summed over every rule, the naive O(K) way."""
        phi = self.net.dense_activation(x)
        v = np.asarray(self.v)
        w = np.asarray(self.w).reshape(len(self.v), self.config.n_actions)
        value = float(v @ phi / phi.sum())
        num = w.T @ phi
        if self.config.actor_normalization == "firing":
            return value, list(num / phi.sum())
        return value, list(num / w.sum(axis=0))

    # --- persistence -----------------------------------------------------------------------

    def state_arrays(self) -> dict[str, np.ndarray]:
        """Everything that defines the learner, as arrays (the saved file's contents)."""
        meta = {
            "format": FORMAT,
            "version": VERSION,
            "config": to_mapping(self.config),
            "n_inputs": self.net.n_inputs,
            "rng": self.rng.bit_generator.state,
            "rng_kind": type(self.rng.bit_generator).__name__,
        }
        arrays: dict[str, np.ndarray] = {
            "meta": np.array(json.dumps(meta)),
            "v": np.asarray(self.v, dtype=np.float64),
            "w": np.asarray(self.w, dtype=np.float64).reshape(len(self.v), self.config.n_actions),
            "w_sums": np.asarray(self._w_sums, dtype=np.float64),
            "rule_mfs": np.asarray(self.net.rule_mfs, dtype=np.int64).reshape(
                len(self.v), self.net.n_inputs
            ),
        }
        for i, cs in enumerate(self.net.centres):
            arrays[f"centres_{i}"] = np.asarray(cs, dtype=np.float64)
        return arrays

    def save(self, path: str | Path) -> Path:
        """Write the learner to ``path`` (``.npz``) atomically: readers never see half a file."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as fh:
                np.savez(fh, **self.state_arrays())  # type: ignore[arg-type]
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        return path

    @classmethod
    def load(
        cls,
        path: str | Path,
        config: LearnerConfig | None = None,
        rng: np.random.Generator | None = None,
    ) -> FuzzyActorCritic:
        """Read a learner saved by :meth:`save`.

        ``config`` replaces the saved hyperparameters (for instance the temperature of an
        evaluation) but must agree on the net's structure; ``rng`` replaces the saved stream.
        """
        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as data:
                arrays = {k: data[k] for k in data.files}
        except FileNotFoundError:
            raise CheckpointError(f"{path}: no such learner file") from None
        except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
            raise CheckpointError(f"{path}: not a readable learner file ({exc})") from None
        try:
            meta: dict[str, Any] = json.loads(str(arrays["meta"]))
        except (KeyError, json.JSONDecodeError):
            raise CheckpointError(f"{path}: not a learner file (no metadata)") from None
        if meta.get("format") != FORMAT:
            raise CheckpointError(f"{path}: not a learner file (format {meta.get('format')!r})")
        if meta.get("version") != VERSION:
            raise CheckpointError(
                f"{path}: learner file version {meta.get('version')!r}, this code reads {VERSION}"
            )
        try:
            saved = from_mapping(LearnerConfig, meta["config"], "config")
        except ConfigError as exc:
            raise CheckpointError(f"{path}: {exc}") from None
        if config is not None:
            for name in _STRUCTURAL:
                if getattr(config, name) != getattr(saved, name):
                    raise CheckpointError(
                        f"{path}: saved with {name}={getattr(saved, name)!r}, "
                        f"asked for {getattr(config, name)!r}"
                    )
        n_inputs = int(meta["n_inputs"])
        if rng is None:
            bit_gen = getattr(np.random, str(meta.get("rng_kind", "PCG64")))()
            bit_gen.state = meta["rng"]
            rng = np.random.Generator(bit_gen)
        learner = cls(config if config is not None else saved, n_inputs, rng)
        try:
            centres = [arrays[f"centres_{i}"].tolist() for i in range(n_inputs)]
            learner.net.restore(centres, arrays["rule_mfs"].tolist())
            k = learner.net.n_rules
            m = learner.config.n_actions
            if arrays["v"].shape != (k,) or arrays["w"].shape != (k, m):
                raise ValueError("weight arrays do not match the rule count")
            learner.v = arrays["v"].tolist()
            learner.w = arrays["w"].tolist()
            learner._w_sums = arrays["w_sums"].tolist()
        except (KeyError, ValueError) as exc:
            raise CheckpointError(f"{path}: inconsistent learner file ({exc})") from None
        return learner
