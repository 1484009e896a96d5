"""What "Section 3.2 works" means, measured on one run's record (docs/section32.md).

Per run: trapped at the end (the last 200 trials' mean at or above twice the shortest route),
the greedy last arrival against 1.3 x the shortest route, the greedy in-band fraction, and the
trials until the 50-trial mean is at most twice the shortest route. research/criteria.py and
``swarm-nf sweep report`` both read runs through here.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from swarm_nf_ros.stats import permutation_p, trials_to_reach

__all__ = [
    "FIGURES", "FIGURE_NAMES", "RunFigures", "cliffs_delta", "compare", "converge_value",
    "greedy_value", "mean_interval", "ranks", "run_figures", "share_interval", "summary",
]

TRAP_WINDOW = 200
"""Trials at the end whose mean says whether a run is trapped."""
CONVERGE_WINDOW = 50
GREEDY_BOUND = 1.3
"""A greedy last arrival within this many times the shortest route counts as found."""


@dataclass(frozen=True)
class RunFigures:
    seed: int
    trapped: bool
    last_200_mean: float
    greedy_last: int | None
    greedy_in_band: float | None
    converge_trial: int | None
    mean_steps: float
    capped: int
    rules: list[int]
    mfs: list[int]
    episodes: int = 2000
    max_steps: int = 2000
    """The step cap, which a greedy episode that never arrives counts as."""
    shortest: int = 0

    @property
    def greedy_within(self) -> bool:
        return self.greedy_last is not None and self.greedy_last <= GREEDY_BOUND * self.shortest


def run_figures(run: dict[str, Any], shortest: int, max_steps: int = 2000) -> RunFigures:
    """The criteria of one results.json run (a :class:`swarm_nf_ros.results.RunRecord`)."""
    steps = run["episode_steps"]
    last = steps[-TRAP_WINDOW:]
    arrivals = run["greedy_steps"]
    greedy_last = None if any(a is None for a in arrivals) else max(arrivals)
    return RunFigures(
        seed=run["seed"],
        trapped=statistics.fmean(last) >= 2 * shortest,
        last_200_mean=statistics.fmean(last),
        greedy_last=greedy_last,
        greedy_in_band=run.get("greedy_in_band"),
        converge_trial=trials_to_reach(steps, 2 * shortest, CONVERGE_WINDOW),
        mean_steps=statistics.fmean(steps),
        capped=run["capped"],
        rules=[f["rules"] for f in run["fuzzy"]],
        mfs=[sum(f["mfs"]) for f in run["fuzzy"]],
        episodes=len(steps),
        max_steps=max_steps,
        shortest=shortest,
    )


def summary(shortest: int, runs: Sequence[RunFigures]) -> dict[str, Any]:
    bound = GREEDY_BOUND * shortest
    band = [r.greedy_in_band for r in runs if r.greedy_in_band is not None]
    reach = [r.converge_trial for r in runs]
    return {
        "runs": len(runs),
        "trapped": sum(r.trapped for r in runs),
        "greedy_ok": sum(r.greedy_last is not None and r.greedy_last <= bound for r in runs),
        "greedy_last": [r.greedy_last for r in runs],
        "in_band_mean": statistics.fmean(band) if band else None,
        "in_band": band,
        "converge": reach,
        "capped": sum(r.capped for r in runs),
        "rules": [x for r in runs for x in r.rules],
        "mfs": [x for r in runs for x in r.mfs],
    }


def converge_value(r: RunFigures, episodes: int | None = None) -> float:
    """Trials to converge; a run that never converged counts as its trial count + 1."""
    never = r.episodes if episodes is None else episodes
    return float(r.converge_trial if r.converge_trial is not None else never + 1)


def greedy_value(r: RunFigures, cap: int | None = None) -> float:
    """The greedy last arrival; an agent that never arrived counts as the step cap."""
    return float(r.greedy_last if r.greedy_last is not None else
                 (r.max_steps if cap is None else cap))


Value = Callable[[RunFigures], float]
FIGURES: dict[str, tuple[str, Value]] = {
    "trapped": ("trapped at the end (share)", lambda r: float(r.trapped)),
    "greedy_within": ("greedy <= 1.3 x shortest (share)", lambda r: float(r.greedy_within)),
    "in_band": ("greedy in-band fraction", lambda r: r.greedy_in_band or 0.0),
    "converge": ("trials to converge", converge_value),
    "greedy_last": ("greedy route (last arrival, steps)", greedy_value),
}
"""Each criterion as one number per run: its name in a SPEC's ``figures``, its label."""
FIGURE_NAMES = ("trapped", "greedy_within", "in_band", "converge")
"""The criteria a sweep report tests by default (``greedy_last`` on request)."""
SHARES = ("trapped", "greedy_within")


def compare(a: Sequence[RunFigures], b: Sequence[RunFigures]) -> dict[str, float]:
    """Permutation p-values (two-sided, difference of means) of a against b."""
    return {
        "greedy_last": permutation_p([greedy_value(r) for r in a], [greedy_value(r) for r in b]),
        "converge": permutation_p([converge_value(r) for r in a], [converge_value(r) for r in b]),
        "mean_steps": permutation_p([r.mean_steps for r in a], [r.mean_steps for r in b]),
        "in_band": permutation_p(
            [r.greedy_in_band or 0.0 for r in a], [r.greedy_in_band or 0.0 for r in b]
        ),
    }


def cliffs_delta(a: Sequence[float], b: Sequence[float]) -> float:
    """P(a > b) - P(a < b) over all pairs: -1 (every a below every b) to +1."""
    gt = sum(x > y for x in a for y in b)
    lt = sum(x < y for x in a for y in b)
    return (gt - lt) / (len(a) * len(b))


def ranks(values: Sequence[float]) -> list[float]:
    """1-based ranks, ties sharing their mean rank."""
    order = sorted(range(len(values)), key=lambda i: values[i])
    out = [0.0] * len(values)
    i = 0
    while i < len(order):
        j = i
        while j + 1 < len(order) and values[order[j + 1]] == values[order[i]]:
            j += 1
        for k in range(i, j + 1):
            out[order[k]] = (i + j) / 2 + 1
        i = j + 1
    return out


_Z95 = 1.959963984540054


def share_interval(successes: int, n: int) -> tuple[float, float]:
    """Wilson's 95% score interval of a share: never outside [0, 1], and not [0, 0] for
    0 of n."""
    if n == 0:
        raise ValueError("no runs")
    p = successes / n
    z2 = _Z95 * _Z95
    centre = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = _Z95 * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / (1 + z2 / n)
    low = 0.0 if successes == 0 else max(0.0, centre - half)
    high = 1.0 if successes == n else min(1.0, centre + half)
    return low, high


def mean_interval(values: Sequence[float], resamples: int = 10_000) -> tuple[float, float]:
    """A 95% percentile bootstrap interval of the mean (seeded, so the same every time)."""
    x = np.asarray(values, dtype=float)
    if x.size == 0:
        raise ValueError("no values")
    rng = np.random.default_rng(0)
    means = x[rng.integers(0, x.size, size=(resamples, x.size))].mean(axis=1)
    low, high = np.quantile(means, [0.025, 0.975])
    return float(low), float(high)
