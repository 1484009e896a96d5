"""Simple statistics over runs, for comparing learning curves (``swarm-nf compare``) and the
research tables: the convergence trial, permutation tests and Holm's correction."""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import numpy as np

__all__ = ["holm", "permutation_p", "trials_to_reach"]


def trials_to_reach(steps: Sequence[int], threshold: float, window: int = 50) -> int | None:
    """The first trial (1-based) at which the mean of the ``window`` trials ending there is
    <= ``threshold``; None if it never is (or there are fewer than ``window`` trials)."""
    x = np.asarray(steps, dtype=float)
    if len(x) < window:
        return None
    means = np.convolve(x, np.ones(window) / window, mode="valid")
    hits = np.flatnonzero(means <= threshold)
    return int(hits[0]) + window if hits.size else None


def permutation_p(a: Sequence[float], b: Sequence[float], draws: int = 100_000) -> float:
    """Two-sided permutation test of the difference in means of ``a`` and ``b``.

    Exact when there are at most 200,000 relabellings: the fraction of them (the observed one
    among them) whose |mean difference| is at least the observed one. Otherwise Monte Carlo
    over ``draws`` random relabellings (seeded, so repeatable): (hits + 1) / (draws + 1), the
    observed labelling counted as one draw, so p is never 0."""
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
    return (hits + 1) / (draws + 1)


def holm(pvalues: Sequence[float]) -> list[float]:
    """Holm's step-down adjustment of a family of p-values, in their given order: the i-th
    smallest is multiplied by (m - i + 1), kept at least as large as the one before it, and
    capped at 1. A test is rejected at level alpha when its adjusted p is <= alpha."""
    m = len(pvalues)
    order = sorted(range(m), key=lambda i: pvalues[i])
    out = [0.0] * m
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * pvalues[i]))
        out[i] = running
    return out
