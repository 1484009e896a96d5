"""Simple statistics over runs, for comparing learning curves (``swarm-nf compare``)."""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import numpy as np

__all__ = ["permutation_p", "trials_to_reach"]


def trials_to_reach(steps: Sequence[int], threshold: float, window: int = 50) -> int | None:
    """The first trial (1-based) from which the mean over ``window`` trials is <= ``threshold``;
    None if it never is."""
    x = np.asarray(steps, dtype=float)
    if len(x) < window:
        return None
    means = np.convolve(x, np.ones(window) / window, mode="valid")
    hits = np.flatnonzero(means <= threshold)
    return int(hits[0]) + 1 if hits.size else None


def permutation_p(a: Sequence[float], b: Sequence[float], draws: int = 100_000) -> float:
    """Two-sided permutation test of the difference in means of ``a`` and ``b``: the fraction of
    relabellings whose |mean difference| is at least the observed one. Exact (every relabelling)
    when there are at most 200,000 of them, else ``draws`` random ones (seeded, so repeatable)."""
    x = np.concatenate([np.asarray(a, dtype=float), np.asarray(b, dtype=float)])
    n, k = len(x), len(a)
    if k == 0 or k == n:
        raise ValueError("both groups need at least one value")
    observed = abs(x[:k].mean() - x[k:].mean())
    total = x.sum()
    tol = 1e-12 * max(1.0, abs(observed))
    if math.comb(n, k) <= 200_000:
        hits = count = 0
        for idx in itertools.combinations(range(n), k):
            s = x[list(idx)].sum()
            count += 1
            hits += abs(s / k - (total - s) / (n - k)) >= observed - tol
        return hits / count
    rng = np.random.default_rng(0)
    hits = 0
    for _ in range(draws):
        perm = rng.permutation(x)
        hits += abs(perm[:k].mean() - perm[k:].mean()) >= observed - tol
    return hits / draws
