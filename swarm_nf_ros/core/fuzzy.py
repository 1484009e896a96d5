"""The self-multiplying fuzzy net of Section 2.1 (Eq. 1-3).

Each input dimension i has a growing list of Gaussian membership functions B_i^s with a fixed
width sigma. Rules are the Cartesian product of the per-dimension functions, so a net with L_i
functions in dimension i has K = prod_i L_i rules, and a rule's fitness is the product of its
memberships (Eq. 2).

Evaluating all K rules would make every step cost O(K). It need not: a membership more than
``cutoff_sigmas`` widths from the input is below ``NEGLIGIBLE`` (1e-20), and a rule holding such a
membership has fitness below 1e-20 while the best rule's is at least F**n (Eq. 3 guarantees an
input always has a membership >= F in every dimension). Leaving such rules out changes every
normalised sum (Eq. 4, 5) by less than K * 1e-20 / F**n relative, far below float64's resolution
of the result, so only the few nearest centres of each dimension are evaluated. The test suite
checks the window against :meth:`FuzzyNet.dense_activation` to 1e-12.

The hot path works on Python floats: a window holds one to a few rules, where numpy's per-call
overhead would cost more than the arithmetic. Activations are memoised per input until the net
next grows (once covered, an input stays covered, and its window only changes when a function is
added), which on the grid makes most steps a dictionary look-up.
"""

from __future__ import annotations

import bisect
import itertools
import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

__all__ = ["NEGLIGIBLE", "Activation", "FuzzyNet"]

NEGLIGIBLE = 1e-20
"""Memberships below this are left out of the window (see the module docstring)."""
_MEMO_LIMIT = 1 << 16


class Activation(NamedTuple):
    """The rules that fire for one input: their ids, fitness phi_k (Eq. 2) and sum_k phi_k."""

    rules: tuple[int, ...]
    phi: tuple[float, ...]
    phi_sum: float


class FuzzyNet:
    """Per-dimension Gaussian membership functions and the rules they span (Eq. 1-3)."""

    def __init__(self, n_inputs: int, sigma: float, threshold: float, memo: bool = True) -> None:
        """``memo``: keep activations of inputs seen since the net last grew (worth it on the
        grid, where inputs repeat; continuous inputs never do)."""
        if n_inputs < 1:
            raise ValueError(f"n_inputs must be >= 1, got {n_inputs}")
        self.n_inputs = n_inputs
        self.sigma = sigma
        self.threshold = threshold
        self._two_sigma_sq = 2.0 * sigma * sigma
        self._radius = sigma * math.sqrt(-2.0 * math.log(NEGLIGIBLE))
        self.centres: list[list[float]] = [[] for _ in range(n_inputs)]
        """Per dimension, the centres c_i^s in creation order (s is the function's index)."""
        self._sorted: list[list[float]] = [[] for _ in range(n_inputs)]
        self._sorted_ids: list[list[int]] = [[] for _ in range(n_inputs)]
        self.rule_mfs: list[tuple[int, ...]] = []
        """Rule k's membership function index in each dimension; k is the creation order."""
        self._rule_of: dict[tuple[int, ...], int] = {}
        self._grid: list[list[int]] = []
        """With two inputs, rule k of functions (i, j) as ``_grid[i][j]`` (faster than the dict)."""
        self._memo: dict[tuple[float, ...], Activation] = {}
        """Activations of inputs seen since the net last grew; growth clears it."""
        self._memo_limit = _MEMO_LIMIT if memo else 0

    @property
    def mf_counts(self) -> list[int]:
        """L_i for each dimension."""
        return [len(c) for c in self.centres]

    @property
    def n_rules(self) -> int:
        """K = prod_i L_i."""
        return len(self.rule_mfs)

    def membership(self, dim: int, mf: int, x: float) -> float:
        """Eq. 1."""
        d = x - self.centres[dim][mf]
        return math.exp(-d * d / self._two_sigma_sq)

    def grow(self, x: Sequence[float]) -> int:
        """Eq. 3: add a function centred on x_i wherever max_s B_i^s(x_i) < F.

        Returns the number of rules created (0 when the net already covers ``x``).
        """
        return self.observe(x)[1]

    def activation(self, x: Sequence[float]) -> Activation:
        """The rules within the window around ``x`` and their fitness (Eq. 1, 2)."""
        return self._evaluate(x, grow=False)[0]

    def observe(self, x: Sequence[float]) -> tuple[Activation, int]:
        """Step 2-3 in one pass: grow the net for ``x`` (Eq. 3), then its activation.

        Returns the activation and the number of rules created.
        """
        return self._evaluate(x, grow=True)

    def _window(self, dim: int, xi: float) -> tuple[list[tuple[int, float]], float]:
        """(function index, B_i^s(x_i)) of every function of ``dim`` within the window, and
        the largest of those memberships (0 for an empty window)."""
        centres = self._sorted[dim]
        ids = self._sorted_ids[dim]
        lo = bisect.bisect_left(centres, xi - self._radius)
        hi = bisect.bisect_right(centres, xi + self._radius, lo)
        members = []
        best = 0.0
        for j in range(lo, hi):
            d = xi - centres[j]
            b = math.exp(-d * d / self._two_sigma_sq)  # Eq. 1
            members.append((ids[j], b))
            if b > best:
                best = b
        return members, best

    def _add_mf(self, dim: int, centre: float) -> int:
        self._memo.clear()
        mf = len(self.centres[dim])
        self.centres[dim].append(centre)
        pos = bisect.bisect_left(self._sorted[dim], centre)
        self._sorted[dim].insert(pos, centre)
        self._sorted_ids[dim].insert(pos, mf)
        # A new function makes a rule with every combination of the other dimensions' functions.
        others = [range(len(c)) if d != dim else (mf,) for d, c in enumerate(self.centres)]
        before = len(self.rule_mfs)
        for combo in itertools.product(*others):
            self._rule_of[combo] = len(self.rule_mfs)
            self.rule_mfs.append(combo)
        if self.n_inputs == 2:
            self._rebuild_grid()
        return len(self.rule_mfs) - before

    def _rebuild_grid(self) -> None:
        rows, cols = len(self.centres[0]), len(self.centres[1])
        rule_of = self._rule_of
        self._grid = [[rule_of[(i, j)] for j in range(cols)] for i in range(rows)]

    def _evaluate(self, x: Sequence[float], grow: bool) -> tuple[Activation, int]:
        key = x if type(x) is tuple else tuple(map(float, x))
        known = self._memo.get(key)
        if known is not None:
            # Evaluated since the net last grew: covered (Eq. 3 holds) and unchanged.
            return known, 0
        per_dim: list[list[tuple[int, float]]] = []
        created = 0
        for dim in range(self.n_inputs):
            xi = float(key[dim])
            members, best = self._window(dim, xi)
            # Eq. 3; the window holds every function with B >= NEGLIGIBLE < F.
            if grow and best < self.threshold:
                created += self._add_mf(dim, xi)
                members, best = self._window(dim, xi)
            if not members:
                return Activation((), (), 0.0), created
            per_dim.append(members)
        rules: list[int] = []
        phi: list[float] = []
        if self.n_inputs == 2:
            grid = self._grid
            ids = [j for j, _ in per_dim[1]]
            memberships = [b for _, b in per_dim[1]]
            for i, bi in per_dim[0]:
                row = grid[i]
                rules.extend([row[j] for j in ids])
                phi.extend([bi * bj for bj in memberships])  # Eq. 2
        else:
            rule_of = self._rule_of
            for combo in itertools.product(*per_dim):
                rules.append(rule_of[tuple(mf for mf, _ in combo)])
                phi.append(math.prod(b for _, b in combo))  # Eq. 2
        act = Activation(tuple(rules), tuple(phi), sum(phi))
        if self._memo_limit:
            if len(self._memo) >= self._memo_limit:
                self._memo.clear()
            self._memo[key] = act
        return act, created

    def dense_activation(self, x: Sequence[float]) -> npt.NDArray[np.float64]:
        """phi_k(x) of every rule k (Eq. 2), evaluated the naive O(K) way."""
        phi = np.ones(self.n_rules)
        mfs = np.asarray(self.rule_mfs, dtype=np.int64).reshape(self.n_rules, self.n_inputs)
        for dim in range(self.n_inputs):
            c = np.asarray(self.centres[dim])
            b = np.exp(-((float(x[dim]) - c) ** 2) / self._two_sigma_sq)
            phi *= b[mfs[:, dim]]
        return phi

    def restore(self, centres: Sequence[Sequence[float]], rule_mfs: Sequence[Sequence[int]]) -> None:
        """Rebuild from saved centres and rule table (see ``FuzzyActorCritic.load``)."""
        if len(centres) != self.n_inputs:
            raise ValueError(f"expected {self.n_inputs} centre lists, got {len(centres)}")
        self.centres = [[float(c) for c in cs] for cs in centres]
        self._sorted = []
        self._sorted_ids = []
        for cs in self.centres:
            order = sorted(range(len(cs)), key=cs.__getitem__)
            self._sorted.append([cs[s] for s in order])
            self._sorted_ids.append(order)
        self._memo.clear()
        self.rule_mfs = [tuple(int(s) for s in combo) for combo in rule_mfs]
        self._rule_of = {combo: k for k, combo in enumerate(self.rule_mfs)}
        expected = math.prod(len(cs) for cs in self.centres) if self.rule_mfs else 0
        if len(self._rule_of) != len(self.rule_mfs) or len(self.rule_mfs) != expected:
            raise ValueError("rule table is not the Cartesian product of the membership functions")
        if self.n_inputs == 2:
            try:
                self._rebuild_grid()
            except KeyError:
                raise ValueError("rule table is not the Cartesian product of the membership"
                                 " functions") from None
