"""``swarm-nf sweep report DIR``: per SPEC swept into DIR, the criteria of docs/section32.md,
their means with 95% intervals, the tests against each variant's control, the learning curves
and the notes (failed, missing and re-run cells), into ``DIR/report.md`` and ``DIR/figures/``.

Reads files only: it needs no engine, and gives the same report whatever ran the cells.
"""

from __future__ import annotations

import json
import statistics
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from swarm_nf_ros.config import ScenarioConfig, from_mapping
from swarm_nf_ros.stats import holm, permutation_p
from swarm_nf_ros.sweep.criteria import (
    FIGURES,
    SHARES,
    RunFigures,
    cliffs_delta,
    mean_interval,
    ranks,
    run_figures,
    share_interval,
    summary,
)
from swarm_nf_ros.sweep.store import CellStore, SweepDirError, read_manifests

__all__ = ["write_report"]


@dataclass(frozen=True)
class _Cell:
    label: str
    seed: int
    figures: RunFigures
    episode_steps: list[int]
    world: str
    """The arena's settings as JSON: the learning curves are drawn per arena."""
    scenario: str


class _Shortest:
    """Shortest routes per arena, computed once each."""

    def __init__(self) -> None:
        self._known: dict[str, int] = {}

    def __call__(self, config: ScenarioConfig, world: str) -> int:
        if world not in self._known:
            from swarm_nf_ros.world import make_world

            env = make_world(config.world, config.rewards, config.learner.gamma)
            self._known[world] = max(env.shortest_steps())
        return self._known[world]


def _load_cells(manifest: dict[str, Any], store: CellStore,
                shortest: _Shortest) -> tuple[list[_Cell], list[str]]:
    """The done cells of a manifest, and a note for each cell that is not."""
    cells, notes = [], []
    for entry in manifest["cells"]:
        name = f"{entry['label']} seed {entry['seed']}"
        for reason in entry.get("superseded") or []:
            notes.append(f"{name}: run again, {reason}")
        if entry.get("state") == "failed":
            notes.append(f"{name}: failed ({entry.get('error')})")
            continue
        data = store.get(entry["digest"]) if entry.get("state") == "done" else None
        if data is None:
            notes.append(f"{name}: not run yet (run the sweep again)")
            continue
        config = from_mapping(ScenarioConfig, data["key"]["config"])
        world = json.dumps(data["key"]["config"]["world"], sort_keys=True)
        run = data["run"]
        figures = run_figures(run, shortest(config, world), config.world.max_steps)
        cells.append(_Cell(entry["label"], entry["seed"], figures, run["episode_steps"], world,
                           config.name))
    return cells, notes


def _seeds_text(seeds: Sequence[int]) -> str:
    ordered = sorted(seeds)
    if ordered == list(range(ordered[0], ordered[-1] + 1)):
        return f"{ordered[0]}-{ordered[-1]}" if len(ordered) > 1 else str(ordered[0])
    return ", ".join(map(str, ordered))


def _median(values: Sequence[float | None]) -> str:
    known = [v for v in values if v is not None]
    return "-" if not known else f"{statistics.median(known):g}"


def _runs(cells: Sequence[_Cell], label: str, group: Sequence[int]) -> list[_Cell]:
    seeds = set(group)
    return sorted((c for c in cells if c.label == label and c.seed in seeds),
                  key=lambda c: c.seed)


def criteria_table(cells: Sequence[_Cell], rows: Sequence[str],
                   groups: Sequence[Sequence[int]], block: int | None) -> str:
    """research/report32.py's criteria table: per row, seed group and block of seeds, the runs
    trapped, the greedy routes within 1.3 x, the in-band mean, the medians, the capped trials."""
    lines = [
        "| variant | seeds | trapped at the end | greedy <= 1.3 x shortest "
        "| greedy in-band (mean) | greedy last arrival (median) | trials to converge (median) "
        "| capped trials |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for label in rows:
        for group in groups:
            every = _runs(cells, label, group)
            size = block or len(every) or 1
            for b in range(0, len(every), size):
                runs = [c.figures for c in every[b:b + size]]
                s = summary(runs[0].shortest, runs)
                band = "-" if s["in_band_mean"] is None else f"{s['in_band_mean']:.2f}"
                lines.append(
                    f"| {label} | {runs[0].seed}-{runs[-1].seed} | {s['trapped']} of {s['runs']} "
                    f"| {s['greedy_ok']} of {s['runs']} | {band} | {_median(s['greedy_last'])} "
                    f"| {_median(s['converge'])} | {s['capped']} |"
                )
    return "\n".join(lines)


def _applies(name: str, runs: Sequence[RunFigures]) -> bool:
    """False for the in-band fraction of runs that have none (a single agent)."""
    return name != "in_band" or any(r.greedy_in_band is not None for r in runs)


def _with_interval(name: str, values: Sequence[float]) -> str:
    mean = statistics.fmean(values)
    if name in SHARES:
        low, high = share_interval(round(sum(values)), len(values))
    else:
        low, high = mean_interval(values)
    return f"{mean:.3g} [{low:.3g}, {high:.3g}]"


def means_table(cells: Sequence[_Cell], rows: Sequence[str], group: Sequence[int],
                figures: Sequence[str]) -> str:
    """Per row, each criterion's mean over the runs with its 95% interval (Wilson's for the
    shares, a bootstrap of the mean for the rest)."""
    lines = ["| variant | runs | " + " | ".join(FIGURES[f][0] for f in figures) + " |",
             "|---|---|" + "---|" * len(figures)]
    for label in rows:
        runs = [c.figures for c in _runs(cells, label, group)]
        if runs:
            shown = [_with_interval(f, [FIGURES[f][1](r) for r in runs])
                     if _applies(f, runs) else "-" for f in figures]
            lines.append(f"| {label} | {len(runs)} | " + " | ".join(shown) + " |")
    return "\n".join(lines)


def _p(p: float) -> str:
    return f"{p:.2g}"


def comparison_table(cells: Sequence[_Cell], controls: Sequence[Sequence[str]],
                     group: Sequence[int], figures: Sequence[str]) -> str:
    """Per variant against its control and per criterion: both means with their 95%
    intervals, the difference, Cliff's delta, the permutation p on the values and on their
    ranks, and the ranks' p after Holm's correction over every test of the table (as
    research/report32.py)."""
    rows: list[list[str]] = []
    rank_ps: list[float] = []
    for treatment, control in controls:
        a_runs = [c.figures for c in _runs(cells, control, group)]
        b_runs = [c.figures for c in _runs(cells, treatment, group)]
        if not a_runs or not b_runs:
            continue
        for name in (f for f in figures if _applies(f, [*a_runs, *b_runs])):
            label, value = FIGURES[name]
            a = [value(r) for r in a_runs]
            b = [value(r) for r in b_runs]
            rk = ranks(a + b)
            p_rank = permutation_p(rk[len(a):], rk[:len(a)])
            rank_ps.append(p_rank)
            rows.append([
                label, f"{treatment} vs {control}", _with_interval(name, a),
                _with_interval(name, b), f"{statistics.fmean(b) - statistics.fmean(a):+.3g}",
                f"{cliffs_delta(b, a):+.2f}", _p(permutation_p(b, a)), _p(p_rank), "",
                f"{len(a)} + {len(b)}",
            ])
    for row, adjusted in zip(rows, holm(rank_ps), strict=True):
        row[8] = _p(adjusted)
    lines = [
        "| figure | compared | control (mean, 95% CI) | variant (mean, 95% CI) | difference "
        "| Cliff's delta | p | p on ranks | Holm (ranks) | runs |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines) if rows else ""


def net_table(cells: Sequence[_Cell], rows: Sequence[str]) -> str:
    lines = ["| variant | membership functions per agent | rules per agent |", "|---|---|---|"]
    for label in rows:
        runs = [c.figures for c in cells if c.label == label]
        if not runs:
            continue
        mfs = [m for r in runs for m in r.mfs]
        rules = [k for r in runs for k in r.rules]
        lines.append(f"| {label} | {min(mfs)}-{max(mfs)} (median {statistics.median(mfs):g}) "
                     f"| {min(rules)}-{max(rules)} (median {statistics.median(rules):g}) |")
    return "\n".join(lines)


_PER_FIGURE = 6
"""Curves per learning-curve figure (the colours plots.py has)."""


def learning_curves(cells: Sequence[_Cell], rows: Sequence[str], group: Sequence[int],
                    folder: Path, stem: str) -> list[Path]:
    """One figure per arena and seed group: every row's mean and median curve."""
    from swarm_nf_ros.plots import plot_learning_curve

    arenas: dict[str, list[str]] = {}
    for label in rows:
        runs = _runs(cells, label, group)
        if runs:
            arenas.setdefault(runs[0].world, []).append(label)
    written = []
    for i, labels in enumerate(arenas.values()):
        for j in range(0, len(labels), _PER_FIGURE):
            chunk = labels[j:j + _PER_FIGURE]
            curves: dict[str, Sequence[Sequence[int]]] = {
                label: [c.episode_steps for c in _runs(cells, label, group)] for label in chunk}
            names = sorted({c.scenario for label in chunk for c in _runs(cells, label, group)})
            part = "" if len(labels) <= _PER_FIGURE else f"-{j // _PER_FIGURE + 1}"
            path = folder / f"{stem}-seeds-{min(group)}-arena-{i + 1}{part}.png"
            folder.mkdir(parents=True, exist_ok=True)
            plot_learning_curve(curves, path, f"{', '.join(names)}: seeds {_seeds_text(group)}")
            written.append(path)
    return written


def _section(manifest: dict[str, Any], store: CellStore, root: Path,
             shortest: _Shortest) -> tuple[str, list[Path]]:
    name = manifest["name"]
    cells, notes = _load_cells(manifest, store, shortest)
    rows: list[str] = manifest["rows"]
    groups: list[list[int]] = manifest["seed_groups"]
    figures: list[str] = manifest["figures"]
    states = [e.get("state") for e in manifest["cells"]]
    commits = sorted({str((store.get(e["digest"]) or {}).get("commit"))
                      for e in manifest["cells"] if e.get("state") == "done"})
    out = [f"## {name}", "",
           f"SPEC `{manifest['spec_path']}`: {len(states)} cells ({len(rows)} variant rows x "
           f"{sum(len(g) for g in groups)} seeds); {states.count('done')} done, "
           f"{states.count('failed')} failed, {len(states) - states.count('done') - states.count('failed')}"
           f" not run. Commit of the cells: {', '.join(commits) or '-'}.", "",
           "### Criteria", "", criteria_table(cells, rows, groups, manifest.get("block")), ""]
    written: list[Path] = []
    for group in groups:
        seeds = _seeds_text(group)
        out += [f"### Means, seeds {seeds}", "", means_table(cells, rows, group, figures), ""]
        table = comparison_table(cells, manifest["controls"], group, figures)
        if table:
            out += [f"### Against the control, seeds {seeds}", "", table, ""]
        paths = learning_curves(cells, rows, group, root / "figures", name)
        if paths:
            out += [f"### Learning curves, seeds {seeds}", ""]
            out += [f"![{p.stem}]({p.relative_to(root).as_posix()})" for p in paths] + [""]
        written += paths
    if cells:
        out += ["### Fuzzy net sizes", "", net_table(cells, rows), ""]
    if notes:
        out += ["### Notes", ""] + [f"- {n}" for n in notes] + [""]
    return "\n".join(out), written


def write_report(root: Path) -> list[Path]:
    """``root/report.md`` and its figures; the paths written."""
    store = CellStore(root)
    shortest = _Shortest()
    sections, written = [], []
    for manifest in read_manifests(root):
        try:
            text, paths = _section(manifest, store, root, shortest)
        except (KeyError, TypeError) as exc:
            raise SweepDirError(f"{root}: specs/{manifest.get('name')}.json: not a sweep "
                                f"manifest of this version (missing {exc})") from None
        sections.append(text)
        written += paths
    report = root / "report.md"
    report.write_text("# Sweep report\n\n" + "\n".join(sections), encoding="utf-8")
    return [report, *written]
