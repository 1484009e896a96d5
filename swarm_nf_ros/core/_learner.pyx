# cython: language_level=3, boundscheck=False, wraparound=False, initializedcheck=False
# cython: cdivision=True, nonecheck=False, embedsignature=True
"""The learner's arithmetic, compiled: the fuzzy net (Eq. 1-3) and the actor-critic (Eq. 4-12).

This is the only implementation of the equations; ``fuzzy.py`` and ``actor_critic.py`` wrap it
with configuration, persistence and the documented Python API. Every sum runs in the order the
equations list their terms (rules in window order, left to right), so a run is the same number
for number whatever machine runs it.

Storage: per input dimension the membership-function centres in creation order and sorted (for
the window's binary search); a rule table from each combination of functions to its rule id (ids
are creation order, so the saved arrays line up with the rule list); the critic weights v_k and
actor weights w_kj in arrays that grow in blocks. An activation (the rules in the window and
their fitness phi_k) is written into a reusable buffer, never into Python objects.
"""

from libc.math cimport exp
from libc.stdint cimport uint32_t, uint64_t
from libc.string cimport memset
from cpython.pycapsule cimport PyCapsule_GetPointer

import math
from typing import NamedTuple

import numpy as np

cdef extern from "numpy/random/bitgen.h":
    struct bitgen:
        void *state
        uint64_t (*next_uint64)(void *st) nogil
        uint32_t (*next_uint32)(void *st) nogil
        double (*next_double)(void *st) nogil
        uint64_t (*next_raw)(void *st) nogil
    ctypedef bitgen bitgen_t

cdef extern from *:
    """
    #ifndef SWARM_NF_SOURCE_SHA256
    #define SWARM_NF_SOURCE_SHA256 ""
    #endif
    """
    const char* SWARM_NF_SOURCE_SHA256

SOURCE_SHA256 = SWARM_NF_SOURCE_SHA256.decode("ascii")
"""The SHA-256 of this file when it was compiled (``swarm_nf_ros.core`` compares it)."""

cdef enum:
    MAX_INPUTS = 8
    N_ACTIONS = 4

cdef enum:
    _CRASH_LEARN = 0
    _CRASH_SKIP = 1
    _CRASH_SKIP_UNCHANGED = 2

_CRASH_RULES = {"learn": _CRASH_LEARN, "skip": _CRASH_SKIP,
                "skip-unchanged-input": _CRASH_SKIP_UNCHANGED}
"""``LearnerConfig.crash_critic``: ``skip`` skips the critic on a step the world calls a crash,
``skip-unchanged-input`` on a step whose whole input is unchanged (the rule before the world
reported crashes; with the partner's offset as input a crash while the partner moves counts as
a transition)."""

NEGLIGIBLE = 1e-20
"""Memberships below this are left out of the window (see ``swarm_nf_ros.core.fuzzy``)."""


def window_radius(double sigma):
    """How far from an input a centre may lie and still be evaluated: B = NEGLIGIBLE there."""
    return sigma * math.sqrt(-2.0 * math.log(NEGLIGIBLE))


class Activation(NamedTuple):
    """The rules that fire for one input: their ids, fitness phi_k (Eq. 2) and sum_k phi_k.

    ``group_ends`` and ``group_sums``: where each rule group's entries end in ``rules`` and the
    sum of their phi_k (one group unless the net is additive)."""

    rules: tuple
    phi: tuple
    phi_sum: float
    group_ends: tuple = ()
    group_sums: tuple = ()

cdef int[4][2] _ORTHOGONAL = [[2, 3], [2, 3], [0, 1], [0, 1]]
"""For each basis direction a_j (up, down, left, right), the two orthogonal to it."""
cdef int[4] _OPPOSITE = [1, 0, 3, 2]
"""For each basis direction, the one opposite it."""
cdef double[4][2] _BASIS = [[0.0, 1.0], [0.0, -1.0], [-1.0, 0.0], [1.0, 0.0]]
"""The four basis directions a_j of the combined moves: up, down, left, right."""

_py_hypot = math.hypot
"""Eq. 9's 2-norm. Python's (correctly rounded) hypot rather than libm's, which can differ in the
last bit: the learner's results are defined by it."""


cdef inline Py_ssize_t _bisect_left(const double* a, Py_ssize_t n, double v) noexcept nogil:
    cdef Py_ssize_t lo = 0, hi = n, mid
    while lo < hi:
        mid = (lo + hi) >> 1
        if a[mid] < v:
            lo = mid + 1
        else:
            hi = mid
    return lo


cdef inline Py_ssize_t _bisect_right(const double* a, Py_ssize_t lo, Py_ssize_t n, double v) noexcept nogil:
    cdef Py_ssize_t hi = n, mid
    while lo < hi:
        mid = (lo + hi) >> 1
        if v < a[mid]:
            hi = mid
        else:
            lo = mid + 1
    return lo


cdef class Window:
    """The rules that fire for one input: their ids, fitness phi_k (Eq. 2) and sum_k phi_k.

    A reusable buffer: the net writes an activation into it, the learner reads it."""

    cdef Py_ssize_t[::1] rules
    cdef double[::1] phi
    cdef Py_ssize_t n
    cdef double phi_sum
    cdef int n_groups
    cdef Py_ssize_t group_end[MAX_INPUTS]
    """Where each rule group's entries end (the first group's start at 0)."""
    cdef double group_sum[MAX_INPUTS]
    """Each rule group's sum_k phi_k."""

    def __cinit__(self):
        self.rules = np.empty(64, dtype=np.intp)
        self.phi = np.empty(64, dtype=np.float64)
        self.n = 0
        self.phi_sum = 0.0
        self.n_groups = 0

    cdef int reserve(self, Py_ssize_t size) except -1:
        cdef Py_ssize_t cap = self.rules.shape[0]
        if size > cap:
            while cap < size:
                cap *= 2
            self.rules = np.empty(cap, dtype=np.intp)
            self.phi = np.empty(cap, dtype=np.float64)
        return 0

    def as_activation(self):
        """The buffer's contents as an :class:`Activation`."""
        return Activation(
            tuple([self.rules[c] for c in range(self.n)]),
            tuple([self.phi[c] for c in range(self.n)]),
            self.phi_sum,
            tuple([self.group_end[g] for g in range(self.n_groups)]),
            tuple([self.group_sum[g] for g in range(self.n_groups)]),
        )


cdef class FuzzyNet:
    """Per-dimension Gaussian membership functions and the rules they span (Eq. 1-3).

    Rules are the Cartesian product of the per-dimension functions (K = prod_i L_i); rule k's
    fitness is the product of its memberships (Eq. 2). Only the functions within ``radius`` of
    the input in each dimension are evaluated (see ``swarm_nf_ros.core.fuzzy``). Every dimension
    has width ``sigma`` unless ``sigmas`` gives one per dimension (its window radius then follows
    each width).

    ``groups`` ((start, end) ranges of dimensions, default one group of all) makes the net
    additive: the rules are the product over each group's dimensions, group by group, and a rule
    has no membership function (index -1) in the dimensions outside its group. Groups may
    overlap (a coarse group over some dimensions beside a fine one over all)."""

    cdef readonly int n_inputs
    cdef readonly double sigma
    cdef readonly double threshold
    cdef readonly double radius
    cdef double _two_sigma_sq[MAX_INPUTS]
    cdef double _radius[MAX_INPUTS]
    cdef double _sigmas[MAX_INPUTS]
    cdef Py_ssize_t _count[MAX_INPUTS]
    cdef Py_ssize_t _mf_cap
    cdef double[:, ::1] _centres
    """Per dimension, the centres c_i^s in creation order (s is the function's index)."""
    cdef double[:, ::1] _sorted
    cdef Py_ssize_t[:, ::1] _sorted_ids
    cdef Py_ssize_t _n_rules
    cdef Py_ssize_t[:, ::1] _rule_mfs
    """Rule k's membership-function index in each dimension; k is the creation order."""
    cdef Py_ssize_t[::1] _table
    """Rule id of the function combination (s_0, ..., s_n-1) at sum_i s_i * stride_i."""
    cdef Py_ssize_t _tcap[MAX_INPUTS]
    cdef Py_ssize_t _stride[MAX_INPUTS][MAX_INPUTS]
    """Per group, each of its dimensions' stride in the group's part of the rule table."""
    cdef Py_ssize_t[:, ::1] _win_ids
    cdef double[:, ::1] _win_b
    cdef Py_ssize_t _win_n[MAX_INPUTS]
    cdef int _n_groups
    cdef int _gstart[MAX_INPUTS]
    cdef int _gend[MAX_INPUTS]
    """Rule group g spans dimensions _gstart[g] .. _gend[g] - 1 (groups may overlap)."""
    cdef Py_ssize_t[::1] _rule_group
    """Rule k's group."""
    cdef Py_ssize_t _toff[MAX_INPUTS]
    """Where group g's part of the rule table starts."""
    cdef Window _scratch

    def __cinit__(self, int n_inputs, double sigma, double threshold, radius=None, sigmas=None,
                  groups=None):
        if n_inputs < 1 or n_inputs > MAX_INPUTS:
            raise ValueError(f"n_inputs must be in 1..{MAX_INPUTS}, got {n_inputs}")
        widths = [sigma] * n_inputs if sigmas is None else [float(s) for s in sigmas]
        if len(widths) != n_inputs or not all(s > 0 for s in widths):
            raise ValueError(f"sigmas must be {n_inputs} widths > 0, got {sigmas!r}")
        ranges = [(0, n_inputs)] if groups is None else [(int(a), int(b)) for a, b in groups]
        covered = {d for a, b in ranges for d in range(a, b)}
        if (not 1 <= len(ranges) <= MAX_INPUTS or len(set(ranges)) != len(ranges)
                or not all(0 <= a < b <= n_inputs for a, b in ranges)
                or covered != set(range(n_inputs))):
            raise ValueError(f"groups must be distinct (start, end) ranges of dimensions covering "
                             f"all {n_inputs}, got {groups!r}")
        cdef int d, g
        self._n_groups = len(ranges)
        for g in range(self._n_groups):
            self._gstart[g], self._gend[g] = ranges[g]
        self.n_inputs = n_inputs
        self.sigma = sigma
        self.threshold = threshold
        self.radius = window_radius(sigma) if radius is None else radius
        for d in range(n_inputs):
            self._sigmas[d] = widths[d]
            self._two_sigma_sq[d] = 2.0 * widths[d] * widths[d]
            self._radius[d] = window_radius(widths[d]) if radius is None else radius
        self._mf_cap = 16
        self._centres = np.empty((n_inputs, self._mf_cap))
        self._sorted = np.empty((n_inputs, self._mf_cap))
        self._sorted_ids = np.empty((n_inputs, self._mf_cap), dtype=np.intp)
        self._win_ids = np.empty((n_inputs, self._mf_cap), dtype=np.intp)
        self._win_b = np.empty((n_inputs, self._mf_cap))
        self._n_rules = 0
        self._rule_mfs = np.empty((64, n_inputs), dtype=np.intp)
        self._rule_group = np.empty(64, dtype=np.intp)
        for d in range(MAX_INPUTS):
            self._count[d] = 0
            self._win_n[d] = 0
            self._tcap[d] = 1
            for g in range(MAX_INPUTS):
                self._stride[g][d] = 0
        for d in range(n_inputs):
            self._tcap[d] = 8
        self._rebuild_table()
        self._scratch = Window()

    # --- Python API ---------------------------------------------------------------------------

    @property
    def mf_counts(self):
        """L_i for each dimension."""
        return [self._count[d] for d in range(self.n_inputs)]

    @property
    def sigmas(self):
        """The width of each dimension's membership functions."""
        return [self._sigmas[d] for d in range(self.n_inputs)]

    @property
    def groups(self):
        """Each rule group's (start, end) range of dimensions (one group of all: the paper's
        product net)."""
        return [(self._gstart[g], self._gend[g]) for g in range(self._n_groups)]

    @property
    def n_rules(self):
        """K = prod_i L_i (summed over the groups of an additive net)."""
        return self._n_rules

    @property
    def centres(self):
        """Per dimension, the centres c_i^s in creation order."""
        return [list(self._centres[d, :self._count[d]]) for d in range(self.n_inputs)]

    @property
    def rule_mfs(self):
        """(K, n) array: rule k's membership-function index in each dimension."""
        return np.array(self._rule_mfs[:self._n_rules], dtype=np.int64).reshape(
            self._n_rules, self.n_inputs)

    def membership(self, int dim, Py_ssize_t mf, double x):
        """Eq. 1."""
        if not 0 <= dim < self.n_inputs or not 0 <= mf < self._count[dim]:
            raise IndexError(f"no membership function {mf} in dimension {dim}")
        cdef double d = x - self._centres[dim, mf]
        return exp(-d * d / self._two_sigma_sq[dim])

    def grow(self, x):
        """Eq. 3: add a function centred on x_i wherever max_s B_i^s(x_i) < F.

        Returns the number of rules created (0 when the net already covers ``x``)."""
        cdef double xs[MAX_INPUTS]
        self._read(x, xs)
        return self._evaluate(xs, True, self._scratch)

    def activation(self, x):
        """The rules within the window around ``x`` and their fitness (Eq. 1, 2), without
        growing the net."""
        cdef double xs[MAX_INPUTS]
        self._read(x, xs)
        self._evaluate(xs, False, self._scratch)
        return self._scratch.as_activation()

    def restore(self, centres, rule_mfs):
        """Rebuild from saved centres (per dimension, creation order) and the (K, n) rule table."""
        if len(centres) != self.n_inputs:
            raise ValueError(f"expected {self.n_inputs} centre lists, got {len(centres)}")
        cs = [np.asarray(c, dtype=np.float64).reshape(-1) for c in centres]
        mfs = np.asarray(rule_mfs, dtype=np.intp).reshape(-1, self.n_inputs)
        counts = [len(c) for c in cs]
        k = mfs.shape[0]
        cdef int d, g
        cdef Py_ssize_t s
        product = k == 0 or (
            bool((mfs < np.asarray(counts)).all()) and len(np.unique(mfs, axis=0)) == k)
        rows = 0
        group_of = np.full(k, -1, dtype=np.intp)
        for g in range(self._n_groups):
            inside = np.zeros(self.n_inputs, dtype=bool)
            inside[self._gstart[g]:self._gend[g]] = True
            mine = (mfs[:, inside] >= 0).all(axis=1) & (mfs[:, ~inside] == -1).all(axis=1)
            size = int(mine.sum())
            expected = math.prod(counts[self._gstart[g]:self._gend[g]])
            product = product and (size == expected or k == 0)
            group_of[mine] = g
            rows += size
        if not product or rows != k:
            raise ValueError("rule table is not the Cartesian product of the membership functions"
                             + (" within each group" if self._n_groups > 1 else ""))
        self._reserve_mfs(max(counts) if counts else 0)
        for d in range(self.n_inputs):
            self._count[d] = counts[d]
            order = np.argsort(cs[d], kind="stable")
            for s in range(counts[d]):
                self._centres[d, s] = cs[d][s]
                self._sorted[d, s] = cs[d][order[s]]
                self._sorted_ids[d, s] = order[s]
        self._n_rules = 0
        self._reserve_rules(k)
        np.asarray(self._rule_mfs)[:k] = mfs
        np.asarray(self._rule_group)[:k] = group_of
        self._n_rules = k
        for d in range(self.n_inputs):
            self._tcap[d] = 8
            while self._tcap[d] < counts[d]:
                self._tcap[d] *= 2
        self._rebuild_table()

    # --- internals ----------------------------------------------------------------------------

    cdef int _read(self, x, double* out) except -1:
        if len(x) != self.n_inputs:
            raise ValueError(f"expected an input of {self.n_inputs} values, got {len(x)}")
        cdef int d
        for d in range(self.n_inputs):
            out[d] = <double>x[d]
        return 0

    cdef void _set_strides(self) noexcept:
        """Each group's table part is laid out with its last dimension fastest."""
        cdef int d, g
        cdef Py_ssize_t s, offset = 0
        for g in range(self._n_groups):
            self._toff[g] = offset
            s = 1
            for d in range(self._gend[g] - 1, self._gstart[g] - 1, -1):
                self._stride[g][d] = s
                s *= self._tcap[d]
            offset += s

    cdef int _rebuild_table(self) except -1:
        cdef Py_ssize_t size = 0, part, k, flat
        cdef int d, g
        for g in range(self._n_groups):
            part = 1
            for d in range(self._gstart[g], self._gend[g]):
                part *= self._tcap[d]
            size += part
        self._table = np.full(size, -1, dtype=np.intp)
        self._set_strides()
        for k in range(self._n_rules):
            g = self._rule_group[k]
            flat = self._toff[g]
            for d in range(self._gstart[g], self._gend[g]):
                flat += self._rule_mfs[k, d] * self._stride[g][d]
            self._table[flat] = k
        return 0

    cdef int _reserve_mfs(self, Py_ssize_t size) except -1:
        if size <= self._mf_cap:
            return 0
        cdef Py_ssize_t cap = self._mf_cap
        while cap < size:
            cap *= 2
        n = self.n_inputs
        centres = np.empty((n, cap)); centres[:, :self._mf_cap] = self._centres
        srt = np.empty((n, cap)); srt[:, :self._mf_cap] = self._sorted
        ids = np.empty((n, cap), dtype=np.intp); ids[:, :self._mf_cap] = self._sorted_ids
        self._centres, self._sorted, self._sorted_ids = centres, srt, ids
        # the windows are copied too: growth happens while an input's windows are being filled
        win_ids = np.empty((n, cap), dtype=np.intp); win_ids[:, :self._mf_cap] = self._win_ids
        win_b = np.empty((n, cap)); win_b[:, :self._mf_cap] = self._win_b
        self._win_ids, self._win_b = win_ids, win_b
        self._mf_cap = cap
        return 0

    cdef int _reserve_rules(self, Py_ssize_t size) except -1:
        cdef Py_ssize_t cap = self._rule_mfs.shape[0]
        if size <= cap:
            return 0
        while cap < size:
            cap *= 2
        mfs = np.empty((cap, self.n_inputs), dtype=np.intp)
        mfs[:self._n_rules] = self._rule_mfs[:self._n_rules]
        groups = np.empty(cap, dtype=np.intp)
        groups[:self._n_rules] = self._rule_group[:self._n_rules]
        self._rule_mfs, self._rule_group = mfs, groups
        return 0

    cdef double _window(self, int dim, double xi) noexcept:
        """Fill the window of ``dim``: every function within ``radius`` of x_i and its B_i^s(x_i);
        return the largest of those memberships (0 for an empty window)."""
        cdef Py_ssize_t count = self._count[dim]
        cdef const double* centres = &self._sorted[dim, 0]
        cdef Py_ssize_t lo = _bisect_left(centres, count, xi - self._radius[dim])
        cdef Py_ssize_t hi = _bisect_right(centres, lo, count, xi + self._radius[dim])
        cdef Py_ssize_t j, c = 0
        cdef double d, b, best = 0.0, two_sigma_sq = self._two_sigma_sq[dim]
        for j in range(lo, hi):
            d = xi - centres[j]
            b = exp(-d * d / two_sigma_sq)  # Eq. 1
            self._win_ids[dim, c] = self._sorted_ids[dim, j]
            self._win_b[dim, c] = b
            c += 1
            if b > best:
                best = b
        self._win_n[dim] = c
        return best

    cdef Py_ssize_t _add_mf(self, int dim, double centre) except -1:
        """A new function in ``dim`` centred on ``centre``, and a rule with every combination of
        the functions of the other dimensions of its group (in lexicographic order). Returns the
        rules created."""
        cdef Py_ssize_t mf = self._count[dim]
        self._reserve_mfs(mf + 1)
        self._centres[dim, mf] = centre
        cdef Py_ssize_t pos = _bisect_left(&self._sorted[dim, 0], mf, centre)
        cdef Py_ssize_t j
        for j in range(mf, pos, -1):
            self._sorted[dim, j] = self._sorted[dim, j - 1]
            self._sorted_ids[dim, j] = self._sorted_ids[dim, j - 1]
        self._sorted[dim, pos] = centre
        self._sorted_ids[dim, pos] = mf
        self._count[dim] = mf + 1
        if self._count[dim] > self._tcap[dim]:
            while self._tcap[dim] < self._count[dim]:
                self._tcap[dim] *= 2
            self._rebuild_table()
        cdef Py_ssize_t created, total = 0
        cdef Py_ssize_t idx[MAX_INPUTS]
        cdef Py_ssize_t c, flat, k
        cdef int d, g, lo, hi
        for g in range(self._n_groups):  # the groups with ``dim``, in order
            lo, hi = self._gstart[g], self._gend[g]
            if not lo <= dim < hi:
                continue
            created = 1
            for d in range(lo, hi):
                if d != dim:
                    created *= self._count[d]
            if created == 0:
                continue
            self._reserve_rules(self._n_rules + created)
            for d in range(self.n_inputs):
                idx[d] = 0 if lo <= d < hi else -1
            idx[dim] = mf
            for c in range(created):
                k = self._n_rules
                flat = self._toff[g]
                for d in range(self.n_inputs):
                    self._rule_mfs[k, d] = idx[d]
                for d in range(lo, hi):
                    flat += idx[d] * self._stride[g][d]
                self._table[flat] = k
                self._rule_group[k] = g
                self._n_rules = k + 1
                # the next combination: the last dimension fastest, ``dim`` held at mf
                d = hi - 1
                while d >= lo:
                    if d != dim:
                        idx[d] += 1
                        if idx[d] < self._count[d]:
                            break
                        idx[d] = 0
                    d -= 1
            total += created
        return total

    cdef Py_ssize_t _evaluate(self, const double* x, bint grow, Window out) except -1:
        """Step 2-3 (with ``grow``: Eq. 3 first) and the activation of ``x`` (Eq. 1, 2) into
        ``out``. Returns the number of rules created."""
        cdef Py_ssize_t created = 0, size = 0
        cdef int d, n = self.n_inputs
        cdef double best
        for d in range(n):
            best = self._window(d, x[d])
            # Eq. 3; the window holds every function with B >= its cut-off, below F.
            if grow and best < self.threshold:
                created += self._add_mf(d, x[d])
                best = self._window(d, x[d])
            if self._win_n[d] == 0:
                out.n = 0
                out.phi_sum = 0.0
                out.n_groups = 0
                return created
        cdef int g, lo, hi
        cdef Py_ssize_t parts[MAX_INPUTS]
        for g in range(self._n_groups):  # each group's rules in the window: its product
            parts[g] = 1
            for d in range(self._gstart[g], self._gend[g]):
                parts[g] *= self._win_n[d]
            size += parts[g]
        out.reserve(size)
        cdef Py_ssize_t idx[MAX_INPUTS]
        cdef Py_ssize_t c = 0, end, flat
        cdef double p, part_sum, total = 0.0
        for g in range(self._n_groups):
            lo, hi = self._gstart[g], self._gend[g]
            for d in range(lo, hi):
                idx[d] = 0
            end = c + parts[g]
            part_sum = 0.0
            while c < end:
                p = self._win_b[lo, idx[lo]]
                flat = self._toff[g] + self._win_ids[lo, idx[lo]] * self._stride[g][lo]
                for d in range(lo + 1, hi):
                    p *= self._win_b[d, idx[d]]  # Eq. 2
                    flat += self._win_ids[d, idx[d]] * self._stride[g][d]
                out.rules[c] = self._table[flat]
                out.phi[c] = p
                part_sum += p
                total += p
                c += 1
                d = hi - 1
                while d >= lo:
                    idx[d] += 1
                    if idx[d] < self._win_n[d]:
                        break
                    idx[d] = 0
                    d -= 1
            out.group_end[g] = end
            out.group_sum[g] = part_sum
        out.n = size
        out.phi_sum = total
        out.n_groups = self._n_groups
        return created


cdef class ActorCritic:
    """The actor-critic on a fuzzy net (Eq. 4-12): ``reset``, then ``act`` / ``update`` per step.

    The base of :class:`swarm_nf_ros.core.actor_critic.FuzzyActorCritic`, which documents the
    API; this class holds the numbers and does the arithmetic."""

    cdef readonly FuzzyNet net
    cdef public bint learning
    cdef readonly double last_td
    cdef readonly double last_value
    cdef readonly double last_action_value
    cdef readonly double last_action_probability
    cdef readonly int last_action_index
    """The direction j drawn by Eq. 6 (or argmax) in the latest act(); -1 before any."""
    cdef double _v_init, _w_init, _beta_v, _beta_w, _gamma, _temperature, _bound, _epsilon
    cdef double _heat
    cdef double[::1] _fired
    """Per rule, its fitness summed over this trial's decisions so far (``repeat_heat``)."""
    cdef bint _bounded, _firing, _policy_gradient, _combined, _net, _heat_actor
    cdef int _crash_rule
    cdef bint _critic_in[MAX_INPUTS]
    cdef bint _actor_in[MAX_INPUTS]
    """Whether rule group g carries critic weights (Eq. 4, 11) and actor weights (Eq. 5, 12)."""
    cdef double[::1] _v
    cdef double[:, ::1] _w
    cdef double _w_sums[N_ACTIONS]
    cdef Py_ssize_t _n_weights
    cdef Window _now, _next, _tmp
    cdef double _x[MAX_INPUTS]
    cdef bint _has_x, _has_act
    cdef int _action
    cdef int _credit_n
    cdef int _credit_a[2]
    cdef double _credit_s[2]
    cdef object _bit_generator
    cdef object _rng_object
    cdef bitgen_t* _bitgen

    def __init__(self, config, int n_inputs, rng, radius=None):
        if config.n_actions != N_ACTIONS:
            raise ValueError(f"n_actions must be {N_ACTIONS}, got {config.n_actions}")
        self.net = FuzzyNet(n_inputs, config.sigma, config.threshold, radius,
                            config.input_sigmas(n_inputs), config.input_groups(n_inputs))
        cdef int g
        for g, (critic, actor) in enumerate(config.rule_roles(n_inputs)):
            self._critic_in[g], self._actor_in[g] = critic, actor
        self.learning = True
        self._v_init = config.v_init
        self._w_init = config.w_init
        self._beta_v = config.beta_v
        self._beta_w = config.beta_w
        self._gamma = config.gamma
        self._temperature = config.temperature
        self._epsilon = config.epsilon
        self._heat = config.repeat_heat
        self._heat_actor = config.heat_rules == "actor"
        self._bounded = config.actor_bound is not None
        self._bound = config.actor_bound if self._bounded else 0.0
        self._firing = config.actor_normalization == "firing"
        self._policy_gradient = config.actor_update == "policy_gradient"
        self._combined = config.actions == "combined"
        self._net = config.coefficients == "net"
        self._crash_rule = _CRASH_RULES[config.crash_critic]
        self._v = np.empty(64)
        self._w = np.empty((64, N_ACTIONS))
        self._fired = np.zeros(64)
        memset(self._w_sums, 0, sizeof(self._w_sums))
        self._n_weights = 0
        self._now, self._next, self._tmp = Window(), Window(), Window()
        self._has_x = self._has_act = False
        self._action = -1
        self._credit_n = 0
        self.last_td = self.last_value = 0.0
        self.last_action_value = self.last_action_probability = 0.0
        self.last_action_index = -1
        self._bind(rng)

    # --- the random stream --------------------------------------------------------------------

    cdef int _bind(self, rng) except -1:
        bit_generator = rng.bit_generator
        self._bitgen = <bitgen_t*>PyCapsule_GetPointer(bit_generator.capsule, "BitGenerator")
        self._bit_generator = bit_generator
        self._rng_object = rng
        return 0

    cdef inline double _uniform(self) noexcept:
        """One draw of the generator's ``random()``: the same number, the same state after."""
        return self._bitgen.next_double(self._bitgen.state)

    # --- weights ------------------------------------------------------------------------------

    cdef int _sync_weights(self) except -1:
        """New rules get Table I's initial weights (Step 7's v_k, w_kj)."""
        cdef Py_ssize_t k = self.net._n_rules, old = self._n_weights, cap, j
        if k == old:
            return 0
        if k < old:  # the net was restored smaller: keep the weights of the rules it has
            self._n_weights = k
            sums = np.asarray(self._w)[:k].sum(axis=0)
            for j in range(N_ACTIONS):
                self._w_sums[j] = sums[j]
            return 0
        cap = self._v.shape[0]
        if k > cap:
            while cap < k:
                cap *= 2
            v = np.empty(cap); v[:old] = self._v[:old]
            w = np.empty((cap, N_ACTIONS)); w[:old] = self._w[:old]
            fired = np.zeros(cap); fired[:old] = self._fired[:old]
            self._v, self._w, self._fired = v, w, fired
        for j in range(old, k):
            self._fired[j] = 0.0
            self._v[j] = self._v_init
            self._w[j, 0] = self._w[j, 1] = self._w[j, 2] = self._w[j, 3] = self._w_init
        for j in range(N_ACTIONS):
            self._w_sums[j] += self._w_init * (k - old)
        self._n_weights = k
        return 0

    cdef Py_ssize_t _observe(self, const double* x, Window out) except -1:
        """Step 2-3: grow the net for ``x`` (Eq. 3) and its activation into ``out``."""
        cdef Py_ssize_t created = self.net._evaluate(x, True, out)
        if self.net._n_rules != self._n_weights:
            self._sync_weights()
        return created

    # --- Eq. 4-6 ------------------------------------------------------------------------------

    cdef double _value(self, Window a) noexcept:
        """Eq. 4: V(x) = sum_k v_k phi_k / sum_k phi_k; an additive net's V is the sum of its
        groups' Eq. 4 (of the groups that carry the critic), each over its own rules."""
        cdef double total = 0.0, out = 0.0
        cdef Py_ssize_t c, start = 0
        cdef int g
        if a.n_groups <= 1:
            for c in range(a.n):
                total += self._v[a.rules[c]] * a.phi[c]
            return total / a.phi_sum
        for g in range(a.n_groups):
            if self._critic_in[g]:
                total = 0.0
                for c in range(start, a.group_end[g]):
                    total += self._v[a.rules[c]] * a.phi[c]
                out += total / a.group_sum[g]
            start = a.group_end[g]
        return out

    cdef inline void _weighted_sums(self, Window a, Py_ssize_t start, Py_ssize_t end,
                                    double* out) noexcept:
        """sum_k w_kj phi_k for each j over the window's entries start .. end - 1 (Eq. 5's
        numerators)."""
        cdef double n0 = 0.0, n1 = 0.0, n2 = 0.0, n3 = 0.0, p
        cdef Py_ssize_t c, k
        for c in range(start, end):
            k = a.rules[c]
            p = a.phi[c]
            n0 += self._w[k, 0] * p
            n1 += self._w[k, 1] * p
            n2 += self._w[k, 2] * p
            n3 += self._w[k, 3] * p
        out[0] = n0; out[1] = n1; out[2] = n2; out[3] = n3

    cdef void _action_values(self, Window a, double* values) noexcept:
        """Eq. 5: A_j(x) = sum_k w_kj phi_k / (sum_k phi_k, or as printed sum_k w_kj); an
        additive net's A_j is the sum of its groups' (firing-normalised) Eq. 5, of the groups
        that carry the actor."""
        cdef double part[N_ACTIONS]
        cdef double s
        cdef Py_ssize_t start = 0
        cdef int j, g
        if a.n_groups > 1:
            values[0] = values[1] = values[2] = values[3] = 0.0
            for g in range(a.n_groups):
                if self._actor_in[g]:
                    self._weighted_sums(a, start, a.group_end[g], part)
                    s = a.group_sum[g]
                    for j in range(N_ACTIONS):
                        values[j] += part[j] / s
                start = a.group_end[g]
            return
        self._weighted_sums(a, 0, a.n, values)
        if self._firing:
            for j in range(N_ACTIONS):
                values[j] = values[j] / a.phi_sum
        else:  # as printed: over every rule; undefined (here 0) where that sum is 0
            for j in range(N_ACTIONS):
                s = self._w_sums[j]
                values[j] = values[j] / s if s != 0.0 else 0.0

    cdef double _boltzmann(self, const double* values, double* e, double t) noexcept:
        """Eq. 6 at temperature t, unnormalised: e_j = exp((A_j - max A) / t); returns sum_j e_j."""
        cdef double top = values[0], z = 0.0
        cdef int j
        for j in range(1, N_ACTIONS):
            if values[j] > top:
                top = values[j]
        for j in range(N_ACTIONS):
            e[j] = exp((values[j] - top) / t)
            z += e[j]
        return z

    cdef double _temperature_at(self, Window a) noexcept:
        """T, or with ``repeat_heat`` T (1 + repeat_heat * n(x)): n(x) is how much x's rules have
        fired in this trial's decisions so far, weighted by their fitness at x."""
        if self._heat == 0.0:
            return self._temperature
        cdef double seen = 0.0, total = 0.0
        cdef Py_ssize_t c, start = 0
        cdef int g
        if self._heat_actor and a.n_groups > 1:  # the groups that carry the actor
            for g in range(a.n_groups):
                if self._actor_in[g]:
                    for c in range(start, a.group_end[g]):
                        seen += self._fired[a.rules[c]] * a.phi[c]
                    total += a.group_sum[g]
                start = a.group_end[g]
            return self._temperature * (1.0 + self._heat * (seen / total))
        for c in range(a.n):
            seen += self._fired[a.rules[c]] * a.phi[c]
        return self._temperature * (1.0 + self._heat * (seen / a.phi_sum))

    cdef double _policy(self, Window a, const double* values, double* e) noexcept:
        """What act() draws from in state ``a``: Eq. 6 unnormalised (returns its sum), or with an
        exploration floor the normalised mixture (1 - epsilon) P_j + epsilon / m (returns 1)."""
        cdef double z = self._boltzmann(values, e, self._temperature_at(a))
        cdef int j
        if self._epsilon > 0.0:
            for j in range(N_ACTIONS):
                e[j] = (1.0 - self._epsilon) * (e[j] / z) + self._epsilon / N_ACTIONS
            z = 1.0
        return z

    cdef inline double _gain(self, double p) noexcept:
        """Eq. 12's factor for an action of probability p: 1 as printed, 1 - p as the taken
        action's part of the policy gradient (``actor_update: policy_gradient``)."""
        return 1.0 - p if self._policy_gradient else 1.0

    # --- Python API: an episode ---------------------------------------------------------------

    def reset(self, x):
        """Observe the first state of an episode (Step 1-3)."""
        self.net._read(x, self._x)
        self._observe(self._x, self._now)
        if self._heat != 0.0:
            self._fired[:] = 0.0
        self._has_x = self._has_act = True
        self._action = -1

    def act(self, bint greedy=False):
        """Step 4-5: an action in the current state, by Eq. 6 or by argmax."""
        if not self._has_act:
            raise RuntimeError("act() before reset(): the learner has no current state")
        cdef double values[N_ACTIONS]
        cdef double e[N_ACTIONS]
        self._action_values(self._now, values)
        cdef double z = self._policy(self._now, values, e)
        cdef int action = 0, j
        cdef Py_ssize_t c
        cdef double u, acc, p
        if greedy:
            for j in range(1, N_ACTIONS):  # the first of the largest
                if values[j] > values[action]:
                    action = j
        else:
            # Eq. 6 by inverse CDF on one uniform draw, unnormalised to save a division.
            u = self._uniform() * z
            acc = e[0]
            while acc <= u and action < N_ACTIONS - 1:
                action += 1
                acc += e[action]
            if self._heat != 0.0:  # this decision counts towards the state's repetition
                for c in range(self._now.n):
                    self._fired[self._now.rules[c]] += self._now.phi[c]
        self._action = action
        self.last_action_index = action
        if not self._combined:
            p = e[action] / z
            self._credit_n = 1
            self._credit_a[0] = action
            self._credit_s[0] = self._gain(p)
            self.last_action_value = values[action]
            self.last_action_probability = p
            return action
        return self._combine(action, values, e, z)

    cdef tuple _combine(self, int primary, const double* values, const double* e, double z):
        """Eq. 7-9: the move made of ``primary`` and the better direction orthogonal to it, with
        k_i = max(A_i, 0) or (``coefficients: net``) max(A_i - A_opposite(i), 0)."""
        cdef int o1 = _ORTHOGONAL[primary][0], o2 = _ORTHOGONAL[primary][1], partner
        if values[o1] == values[o2]:
            partner = o1 if self._uniform() < 0.5 else o2
        else:
            partner = o1 if values[o1] > values[o2] else o2
        cdef double k1 = values[primary], k2 = values[partner]
        if self._net:  # k_i = A_i - A_opposite(i): the net preference along each axis
            k1 = k1 - values[_OPPOSITE[primary]]
            k2 = k2 - values[_OPPOSITE[partner]] if k1 > 0.0 else 0.0  # a draw against its
            # axis's preference moves along the drawn direction alone
        if 0.0 > k1:  # k_i = max(., 0)
            k1 = 0.0
        if 0.0 > k2:
            k2 = 0.0
        cdef double norm = _py_hypot(k1, k2)  # Eq. 9, z = 2
        self.last_action_probability = (e[primary] + e[partner]) / z  # Eq. 7
        self.last_action_value = norm
        if norm == 0.0:  # no direction has a positive value: move along the one drawn
            self._credit_n = 1
            self._credit_a[0] = primary
            self._credit_s[0] = self._gain(e[primary] / z)
            return (_BASIS[primary][0], _BASIS[primary][1])
        cdef double c1 = k1 / norm, c2 = k2 / norm
        self._credit_n = 2
        self._credit_a[0] = primary
        self._credit_s[0] = c1 * self._gain(e[primary] / z)
        self._credit_a[1] = partner
        self._credit_s[1] = c2 * self._gain(e[partner] / z)
        # Eq. 8, unit length
        return (c1 * _BASIS[primary][0] + c2 * _BASIS[partner][0],
                c1 * _BASIS[primary][1] + c2 * _BASIS[partner][1])

    def update(self, double reward, x_next, bint terminal, bint crashed=False):
        """Step 6-7: the TD error of the last action (Eq. 10) and the weight updates (Eq. 11, 12).
        ``crashed``: the world says the move was a crash (the agent stayed where it was)."""
        if not (self._has_x and self._has_act and self._action >= 0):
            raise RuntimeError("update() before act(): no action to learn from")
        cdef double xn[MAX_INPUTS]
        self.net._read(x_next, xn)
        cdef Window now = self._now
        if self._observe(xn, self._next):
            self.net._evaluate(self._x, False, self._tmp)  # new rules may fire for x(t) too
            now = self._tmp
        cdef double v_now = self._value(now)
        cdef double v_next = 0.0 if terminal else self._value(self._next)
        cdef double td = reward + self._gamma * v_next - v_now  # Eq. 10
        cdef int d
        cdef bint still = False  # a crash: no transition for the critic
        if self._crash_rule == _CRASH_SKIP:
            still = crashed and not terminal
        elif self._crash_rule == _CRASH_SKIP_UNCHANGED and not terminal:
            still = True
            for d in range(self.net.n_inputs):
                if xn[d] != self._x[d]:
                    still = False
                    break
        if self.learning:
            self._learn(now, td, not still)
        self.last_td = td
        self.last_value = v_now
        for d in range(self.net.n_inputs):
            self._x[d] = xn[d]
        if terminal:
            self._has_act = False
        else:
            self._now, self._next = self._next, self._now
        self._action = -1
        return td

    cdef inline void _actor_step(self, Py_ssize_t k, double p, double dw1, double dw2) noexcept:
        """Eq. 12 for rule k (fitness p) and the credited directions, one at a time; with
        ``actor_bound`` each w_kj stays in [-b, b]."""
        cdef int i, act
        cdef double old, y
        for i in range(self._credit_n):
            act = self._credit_a[i]
            old = self._w[k, act]
            y = old + (dw1 if i == 0 else dw2) * p
            if self._bounded:
                if not (y > -self._bound):
                    y = -self._bound
                if not (y < self._bound):
                    y = self._bound
            self._w[k, act] = y
            self._w_sums[act] += y - old

    cdef void _learn(self, Window a, double td, bint critic) noexcept:
        """Eq. 11 (unless ``critic`` is false) and Eq. 12 over the rules of ``a``."""
        cdef double dv = self._beta_v * td if critic else 0.0
        cdef double dw1 = self._beta_w * td * self._credit_s[0]
        cdef double dw2 = self._beta_w * td * self._credit_s[1] if self._credit_n == 2 else 0.0
        cdef int a1 = self._credit_a[0], a2 = self._credit_a[1], g
        cdef Py_ssize_t c, k, start = 0
        cdef double p, acc1, acc2
        cdef bint critic_g, actor_g
        if a.n_groups > 1:  # an additive net: each group's rules learn what their group carries
            for g in range(a.n_groups):
                critic_g, actor_g = self._critic_in[g], self._actor_in[g]
                for c in range(start, a.group_end[g]):
                    k = a.rules[c]
                    p = a.phi[c]
                    if critic_g:
                        self._v[k] += dv * p  # Eq. 11
                    if actor_g:
                        self._actor_step(k, p, dw1, dw2)
                start = a.group_end[g]
            return
        if self._bounded:
            for c in range(a.n):
                k = a.rules[c]
                p = a.phi[c]
                self._v[k] += dv * p  # Eq. 11
                self._actor_step(k, p, dw1, dw2)
        elif self._credit_n == 1:
            acc1 = self._w_sums[a1]
            for c in range(a.n):
                k = a.rules[c]
                p = a.phi[c]
                self._v[k] += dv * p  # Eq. 11
                self._w[k, a1] += dw1 * p  # Eq. 12: only the action taken
                acc1 += dw1 * p
            self._w_sums[a1] = acc1
        else:  # a combined move: its two directions (Eq. 7-9)
            acc1 = self._w_sums[a1]
            acc2 = self._w_sums[a2]
            for c in range(a.n):
                k = a.rules[c]
                p = a.phi[c]
                self._v[k] += dv * p  # Eq. 11
                self._w[k, a1] += dw1 * p  # Eq. 12, both directions of a combined move
                self._w[k, a2] += dw2 * p
                acc1 += dw1 * p
                acc2 += dw2 * p
            self._w_sums[a1] = acc1
            self._w_sums[a2] = acc2

    # --- Python API: inspection ---------------------------------------------------------------

    @property
    def rng(self):
        """The generator whose stream Eq. 6 draws from (the learner's own)."""
        return self._rng_object

    @rng.setter
    def rng(self, value):
        self._bind(value)

    def _evaluate_point(self, x):
        """The activation of ``x`` without growth, into a scratch buffer (raises if uncovered)."""
        cdef double xs[MAX_INPUTS]
        self.net._read(x, xs)
        self.net._evaluate(xs, False, self._tmp)
        self._sync_weights()  # rules grown by net.grow() directly get their initial weights
        if self._tmp.n == 0:
            raise ValueError(f"{tuple(x)} is not covered by the net: no rule fires")
        return self._tmp

    def value(self, x):
        """Eq. 4 at ``x``."""
        cdef Window a = self._evaluate_point(x)
        return self._value(a)

    def action_values(self, x):
        """Eq. 5 at ``x``: [A_1, ..., A_4]."""
        cdef double values[N_ACTIONS]
        cdef Window a = self._evaluate_point(x)
        self._action_values(a, values)
        return [values[j] for j in range(N_ACTIONS)]

    def probabilities(self, x):
        """Eq. 6 at ``x`` (with ``epsilon``, its mixture with the uniform): what act() draws
        from."""
        cdef double values[N_ACTIONS]
        cdef double e[N_ACTIONS]
        cdef Window a = self._evaluate_point(x)
        self._action_values(a, values)
        cdef double z = self._policy(a, values, e)
        return [e[j] / z for j in range(N_ACTIONS)]

    @property
    def v(self):
        """Critic weights v_k, one per rule (a read-only view)."""
        out = np.asarray(self._v)[:self._n_weights]
        out.flags.writeable = False
        return out

    @property
    def w(self):
        """Actor weights w_kj, one row of m per rule (a read-only view)."""
        out = np.asarray(self._w)[:self._n_weights]
        out.flags.writeable = False
        return out

    @property
    def w_sums(self):
        """sum_k w_kj per action, kept up to date for ``actor_normalization: weights``."""
        return np.array([self._w_sums[j] for j in range(N_ACTIONS)])

    def set_weights(self, v=None, w=None, w_sums=None):
        """Replace the critic and/or actor weights (one per rule). ``w_sums`` defaults to the
        column sums of the new ``w``."""
        cdef Py_ssize_t k = self.net._n_rules, j
        self._sync_weights()
        if v is not None:
            va = np.asarray(v, dtype=np.float64)
            if va.shape != (k,):
                raise ValueError(f"v must have shape ({k},), got {va.shape}")
            np.asarray(self._v)[:k] = va
        if w is not None:
            wa = np.asarray(w, dtype=np.float64)
            if wa.shape != (k, N_ACTIONS):
                raise ValueError(f"w must have shape ({k}, {N_ACTIONS}), got {wa.shape}")
            np.asarray(self._w)[:k] = wa
            if w_sums is None:
                w_sums = wa.sum(axis=0)
        if w_sums is not None:
            sa = np.asarray(w_sums, dtype=np.float64)
            if sa.shape != (N_ACTIONS,):
                raise ValueError(f"w_sums must have shape ({N_ACTIONS},), got {sa.shape}")
            for j in range(N_ACTIONS):
                self._w_sums[j] = sa[j]

    def _episode_state(self):
        """What a copy needs besides the arrays: the current input, the pending action and its
        credit, the latest figures."""
        return (
            tuple([self._x[d] for d in range(self.net.n_inputs)]) if self._has_x else None,
            self._has_act, self._action, self._credit_n,
            (self._credit_a[0], self._credit_a[1]), (self._credit_s[0], self._credit_s[1]),
            (self.last_td, self.last_value, self.last_action_value, self.last_action_probability),
            np.array(self._fired[:self._n_weights]),
        )

    def _set_episode_state(self, state):
        x, has_act, action, credit_n, credit_a, credit_s, last, fired = state
        self._has_x = x is not None
        if x is not None:
            self.net._read(x, self._x)
        self._has_act = has_act
        if has_act:  # the current activation is that of x under the current net
            self.net._evaluate(self._x, False, self._now)
        self._action = action
        self._credit_n = credit_n
        self._credit_a[0], self._credit_a[1] = credit_a
        self._credit_s[0], self._credit_s[1] = credit_s
        (self.last_td, self.last_value, self.last_action_value,
         self.last_action_probability) = last
        self._sync_weights()
        np.asarray(self._fired)[:len(fired)] = fired
