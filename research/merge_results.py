"""Several results.json of one scenario and learner (say one run per file, seeds 0, 1, ...) as
one results.json, with the summary computed again over all their runs.

    python research/merge_results.py OUT/results.json A/results.json B/results.json ...

A run of ``--seed S --runs 1`` is run S of ``--seed 0 --runs 10`` (its seed is S + 0), so the
merged file holds the same runs as one multi-run job would. The files must agree on the
scenario's config (apart from the experiment's seed and runs) and on the learner.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from swarm_nf_ros.config import ScenarioConfig, from_mapping
from swarm_nf_ros.results import Results, read_results, write_results
from swarm_nf_ros.train import summarize


def _key(data: Results) -> tuple[Any, ...]:
    config = dict(data["config"])
    config["experiment"] = {k: v for k, v in config["experiment"].items()
                            if k not in ("seed", "runs")}
    return (repr(config), data.get("learner"), repr(data.get("baseline")))


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) < 2:
        print("usage: merge_results.py OUT/results.json IN/results.json ...", file=sys.stderr)
        return 2
    out, inputs = Path(args[0]), [read_results(Path(p)) for p in args[1:]]
    first = inputs[0]
    if any(_key(d) != _key(first) for d in inputs):
        print("ERROR: the files differ in scenario config or learner", file=sys.stderr)
        return 2
    runs = sorted((r for d in inputs for r in d["runs"]), key=lambda r: r["seed"])
    if len({r["seed"] for r in runs}) != len(runs):
        print("ERROR: a seed appears twice", file=sys.stderr)
        return 2
    scenario = from_mapping(ScenarioConfig, first["config"])
    merged: Results = dict(first)  # type: ignore[assignment]
    merged["runs"] = runs
    merged["summary"] = summarize(scenario, runs)
    merged["wall_s"] = round(sum(d["wall_s"] for d in inputs), 3)
    write_results(out, merged)
    print(f"wrote {out}: {len(runs)} runs, seeds {[r['seed'] for r in runs]}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
