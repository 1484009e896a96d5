"""The actor-critic on top of the fuzzy net (Section 2.2, Eq. 4-6 and 10-12).

One :class:`FuzzyActorCritic` is one agent's whole internal model. Its life in an episode::

    learner.reset(x0)                  # observe the start (Step 1-3)
    while not done:
        a = learner.act()              # Eq. 5, 6 (Step 4-5)
        r, x, done = world.step(a)
        learner.update(r, x, done)     # Eq. 10-12 (Step 6-7)

The headless runner and the ROS agent node both drive it exactly so, which is what makes their
runs identical for the same seed. The arithmetic of ``act`` and ``update`` is compiled
(``_learner.pyx``, class ``ActorCritic``, which this class extends with its configuration and
persistence): a step costs about a microsecond plus a few nanoseconds per active rule.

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
import os
import tempfile
import zipfile
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from swarm_nf_ros.config import LearnerConfig, from_mapping, to_mapping
from swarm_nf_ros._compiled import load

_learner = load("core._learner")
from swarm_nf_ros.core.fuzzy import dense_activation, dense_groups
from swarm_nf_ros.errors import CheckpointError, ConfigError

if TYPE_CHECKING:
    from swarm_nf_ros.core._learner import ActorCritic as _ActorCritic
else:
    _ActorCritic = _learner.ActorCritic

__all__ = ["FORMAT", "VERSION", "FuzzyActorCritic"]

FORMAT = "swarm_nf_ros.learner"
VERSION = 1
_STRUCTURAL = (
    "sigma", "threshold", "n_actions", "actions", "inputs", "neighbour_clip", "neighbour_sigma",
    "neighbour_rules",
)
_BIT_GENERATORS = {
    name: getattr(np.random, name) for name in ("PCG64", "PCG64DXSM", "MT19937", "Philox", "SFC64")
}
"""The bit generators a saved learner may name (the file never chooses arbitrary code)."""


class FuzzyActorCritic(_ActorCritic):
    """A fuzzy net with a critic V (Eq. 4) and an actor A_j (Eq. 5) learning by TD error.

    ``reset(x)``, ``act(greedy=False)`` and ``update(reward, x_next, terminal)`` run an episode
    (Step 1-9); ``value(x)``, ``action_values(x)`` and ``probabilities(x)`` evaluate Eq. 4-6 at
    a point; ``v`` and ``w`` are read-only views of the weights (``set_weights`` replaces them),
    ``net`` is the :class:`~swarm_nf_ros.core.fuzzy.FuzzyNet`. ``learning = False`` freezes v
    and w; the net still grows so that new inputs can be classified. After each step,
    ``last_td`` (Eq. 10), ``last_value`` (V(x(t))), ``last_action_value`` (A_j, or A_new of
    Eq. 9) and ``last_action_probability`` (Eq. 6, or Eq. 7) describe it.
    """

    def __init__(
        self,
        config: LearnerConfig,
        n_inputs: int = 2,
        rng: np.random.Generator | None = None,
    ) -> None:
        self.config = config
        super().__init__(config, n_inputs, rng if rng is not None else np.random.default_rng())

    def __reduce__(self) -> tuple[Any, ...]:
        """Copies and pickles carry the weights, the net, the stream and the episode's state."""
        return (
            _rebuild,
            (self.config, self.net.n_inputs, self.state_arrays(), self.rng, self.learning,
             self._episode_state()),
        )

    # --- dense reference (tests and benchmarks) --------------------------------------------

    def dense_value_and_actions(self, x: Any) -> tuple[float, list[float]]:
        """Eq. 4 and 5 summed over every rule, the naive O(K) way (an additive net's group by
        group, added up)."""
        phi = dense_activation(self.net, x)
        if len(self.net.groups) > 1:
            value, actions = 0.0, np.zeros(self.config.n_actions)
            roles = self.config.rule_roles(self.net.n_inputs)
            for group, (critic, actor) in zip(dense_groups(self.net), roles):
                if critic:
                    value += float(self.v[group] @ phi[group] / phi[group].sum())
                if actor:
                    actions += self.w[group].T @ phi[group] / phi[group].sum()
            return value, list(actions)
        value = float(self.v @ phi / phi.sum())
        num = self.w.T @ phi
        if self.config.actor_normalization == "firing":
            return value, list(num / phi.sum())
        return value, list(num / self.w.sum(axis=0))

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
            "v": np.array(self.v, dtype=np.float64),
            "w": np.array(self.w, dtype=np.float64),
            "w_sums": self.w_sums,
            "rule_mfs": self.net.rule_mfs,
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
            meta = json.loads(str(arrays["meta"]))
        except (KeyError, json.JSONDecodeError):
            raise CheckpointError(f"{path}: not a learner file (no metadata)") from None
        if not isinstance(meta, dict) or meta.get("format") != FORMAT:
            found = meta.get("format") if isinstance(meta, dict) else None
            raise CheckpointError(f"{path}: not a learner file (format {found!r})")
        if meta.get("version") != VERSION:
            raise CheckpointError(
                f"{path}: learner file version {meta.get('version')!r}, this code reads {VERSION}"
            )
        try:
            saved = from_mapping(LearnerConfig, meta.get("config"), "config")
        except ConfigError as exc:
            raise CheckpointError(f"{path}: {exc}") from None
        if config is not None:
            for name in _STRUCTURAL:
                if getattr(config, name) != getattr(saved, name):
                    raise CheckpointError(
                        f"{path}: saved with {name}={getattr(saved, name)!r}, "
                        f"asked for {getattr(config, name)!r}"
                    )
        for name, array in arrays.items():
            if name != "meta" and array.dtype.kind == "f" and not np.isfinite(array).all():
                bad = int(array.size - np.isfinite(array).sum())
                raise CheckpointError(
                    f"{path}: {bad} of {array.size} values of {name} are not finite (NaN or "
                    "infinite): not a learner to go on from")
        try:
            n_inputs = int(meta["n_inputs"])
            if rng is None:
                kind = str(meta.get("rng_kind", "PCG64"))
                if kind not in _BIT_GENERATORS:
                    raise ValueError(f"unknown bit generator {kind!r}")
                bit_gen = _BIT_GENERATORS[kind]()
                bit_gen.state = meta["rng"]
                rng = np.random.Generator(bit_gen)
            return _from_arrays(config if config is not None else saved, n_inputs, arrays, rng)
        except (KeyError, ValueError, TypeError) as exc:
            raise CheckpointError(f"{path}: inconsistent learner file ({exc})") from None


def _from_arrays(
    config: LearnerConfig, n_inputs: int, arrays: dict[str, np.ndarray], rng: np.random.Generator
) -> FuzzyActorCritic:
    learner = FuzzyActorCritic(config, n_inputs, rng)
    learner.net.restore(
        [arrays[f"centres_{i}"] for i in range(n_inputs)], arrays["rule_mfs"]
    )
    k = learner.net.n_rules
    if arrays["v"].shape != (k,) or arrays["w"].shape != (k, config.n_actions):
        raise ValueError("weight arrays do not match the rule count")
    learner.set_weights(arrays["v"], arrays["w"], arrays["w_sums"])
    return learner


def _rebuild(
    config: LearnerConfig,
    n_inputs: int,
    arrays: dict[str, np.ndarray],
    rng: np.random.Generator,
    learning: bool,
    episode: Any,
) -> FuzzyActorCritic:
    learner = _from_arrays(config, n_inputs, arrays, rng)
    learner.learning = learning
    learner._set_episode_state(episode)
    return learner
