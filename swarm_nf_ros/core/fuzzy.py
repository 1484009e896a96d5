"""The self-multiplying fuzzy net of Section 2.1 (Eq. 1-3).

Each input dimension i has a growing list of Gaussian membership functions B_i^s with a fixed
width sigma. Rules are the Cartesian product of the per-dimension functions, so a net with L_i
functions in dimension i has K = prod_i L_i rules, and a rule's fitness is the product of its
memberships (Eq. 2). An additive net (``groups``) is the same within each group of dimensions:
its rules are the product over each group's functions, group by group (groups may overlap).
The arithmetic is compiled (``_learner.pyx``, class ``FuzzyNet``); this module documents it and
keeps a naive numpy evaluation of every rule as the reference.

The window. Evaluating all K rules would make every step cost O(K). It need not: only the
functions within ``radius = sigma * sqrt(-2 ln NEGLIGIBLE)`` of the input (9.6 sigma for
NEGLIGIBLE = 1e-20) are evaluated in each dimension, and a rule is left out when any of its
memberships is. What that leaves out, as a fraction eps of sum_k phi_k:

* Eq. 3 puts any two centres of a dimension more than d_F = sigma * sqrt(-2 ln F) apart and
  leaves every input a membership >= F in every dimension, so sum_k phi_k >= F**n.
* On either side of the input the j-th centre is at least (j - 1) d_F away, so one dimension's
  memberships sum to at most S = 2 sum_{j>=0} F**(j**2) (2.85 at F = 0.4), and those beyond
  the radius to at most T = 2 NEGLIGIBLE (1 + e**-13).
* So eps <= n T S**(n-1) / F**n, whatever K: 71 NEGLIGIBLE = 7e-19 for n = 2 inputs and
  7200 NEGLIGIBLE = 7e-17 for n = 4 at F = 0.4. V and A_j (Eq. 4, 5) move by at most eps times
  the spread of the weights involved (max_k |v_k - V|).

eps stays below float64's resolution of 1.1e-16 for both input sizes: the window at 1e-20 is what
double precision needs, not more (a cut at 1e-16, 8.6 sigma, would allow 7e-15 and 7e-13). The
test suite checks the window against :func:`dense_activation` to 1e-12.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from swarm_nf_ros._compiled import load

_learner = load("core._learner")

if TYPE_CHECKING:
    from swarm_nf_ros.core._learner import NEGLIGIBLE, Activation, FuzzyNet, window_radius
else:
    NEGLIGIBLE = _learner.NEGLIGIBLE
    Activation = _learner.Activation
    FuzzyNet = _learner.FuzzyNet
    window_radius = _learner.window_radius

__all__ = [
    "NEGLIGIBLE", "Activation", "FuzzyNet", "dense_activation", "dense_groups", "window_radius",
]


def dense_activation(net: FuzzyNet, x: Sequence[float]) -> npt.NDArray[np.float64]:
    """phi_k(x) of every rule k of ``net`` (Eq. 1, 2), evaluated the naive O(K) way."""
    mfs = net.rule_mfs
    phi = np.ones(net.n_rules)
    for dim, centres in enumerate(net.centres):
        c = np.asarray(centres, dtype=np.float64)
        sigma = net.sigmas[dim]
        b = np.exp(-((float(x[dim]) - c) ** 2) / (2.0 * sigma * sigma))  # Eq. 1
        mine = mfs[:, dim] >= 0  # an additive net's rules of the other groups: no function here
        phi[mine] *= b[mfs[mine, dim]]  # Eq. 2
    return phi


def dense_groups(net: FuzzyNet) -> list[npt.NDArray[np.bool_]]:
    """For each rule group of ``net`` (one unless it is additive), which rules belong to it."""
    mfs = net.rule_mfs
    out = []
    for start, end in net.groups:
        inside = np.zeros(net.n_inputs, dtype=bool)
        inside[start:end] = True
        out.append((mfs[:, inside] >= 0).all(axis=1) & (mfs[:, ~inside] == -1).all(axis=1))
    return out
