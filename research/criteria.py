"""What "Section 3.2 works" means, measured on results.json files (see docs/section32.md).

The criteria themselves live in :mod:`swarm_nf_ros.sweep.criteria` (``swarm-nf sweep report``
uses them too); this module reads them off ``swarm-nf train`` output folders.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

from swarm_nf_ros.sweep.criteria import (
    RunFigures,
    compare,
    converge_value,
    greedy_value,
    run_figures,
    summary,
)

__all__ = ["RunFigures", "compare", "converge_value", "greedy_value", "load", "run_figures",
           "summary"]


def load(paths: Sequence[Path]) -> tuple[int, list[RunFigures]]:
    """The runs of one or more results.json files of the same scenario (merged by seed)."""
    runs: dict[int, RunFigures] = {}
    shortest = 0
    for path in paths:
        data = json.loads(Path(path).read_text())
        shortest = max(data["summary"]["shortest_steps"])
        max_steps = data.get("config", {}).get("world", {}).get("max_steps", 2000)
        for run in data["runs"]:
            runs[run["seed"]] = run_figures(run, shortest, max_steps)
    return shortest, [runs[s] for s in sorted(runs)]
