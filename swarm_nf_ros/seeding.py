"""One seed per run spawns every random stream of that run.

Stream 1 + i is agent i's; stream 0 is the world's, which its ``reset(seed=...)`` takes (the
worlds draw no random numbers today). A stream is ``SeedSequence(seed,
spawn_key=(k,))``, which is exactly ``SeedSequence(seed).spawn(k + 1)[k]``, so an agent node can
build its own stream from the seed and its index alone, in any process, and get what the
headless runner gets.
"""

from __future__ import annotations

import numpy as np

__all__ = ["agent_rng", "run_seed"]


def run_seed(base_seed: int, run_index: int) -> int:
    """The seed of run ``run_index`` of an experiment seeded ``base_seed``."""
    return base_seed + run_index


def agent_rng(seed: int, agent_index: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(1 + agent_index,)))
