"""What "Section 3.2 works" means, measured on results.json files (see docs/section32.md).

Per run: trapped at the end (the last 200 trials' mean at or above twice the shortest route),
the greedy last arrival against 1.3 x the shortest route, the greedy in-band fraction, and the
trials until the 50-trial mean is at most twice the shortest route.
"""

from __future__ import annotations

import json
import statistics
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from swarm_nf_ros.stats import permutation_p, trials_to_reach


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


def run_figures(run: dict[str, Any], shortest: int) -> RunFigures:
    steps = run["episode_steps"]
    last = steps[-200:]
    arrivals = run["greedy_steps"]
    greedy_last = None if any(a is None for a in arrivals) else max(arrivals)
    return RunFigures(
        seed=run["seed"],
        trapped=statistics.fmean(last) >= 2 * shortest,
        last_200_mean=statistics.fmean(last),
        greedy_last=greedy_last,
        greedy_in_band=run.get("greedy_in_band"),
        converge_trial=trials_to_reach(steps, 2 * shortest, 50),
        mean_steps=statistics.fmean(steps),
        capped=run["capped"],
        rules=[f["rules"] for f in run["fuzzy"]],
        mfs=[sum(f["mfs"]) for f in run["fuzzy"]],
    )


def load(paths: Sequence[Path]) -> tuple[int, list[RunFigures]]:
    """The runs of one or more results.json files of the same scenario (merged by seed)."""
    runs: dict[int, RunFigures] = {}
    shortest = 0
    for path in paths:
        data = json.loads(Path(path).read_text())
        shortest = max(data["summary"]["shortest_steps"])
        for run in data["runs"]:
            runs[run["seed"]] = run_figures(run, shortest)
    return shortest, [runs[s] for s in sorted(runs)]


def summary(shortest: int, runs: Sequence[RunFigures]) -> dict[str, Any]:
    bound = 1.3 * shortest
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


def converge_value(r: RunFigures, episodes: int = 2000) -> float:
    return float(r.converge_trial if r.converge_trial is not None else episodes + 1)


def greedy_value(r: RunFigures, cap: int = 2000) -> float:
    return float(r.greedy_last if r.greedy_last is not None else cap)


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
