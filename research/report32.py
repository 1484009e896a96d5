"""The Section 3.2 tables of docs/section32.md, from ``make section32``'s results.json files.

    python research/report32.py ROOT [--block 10]
    python research/report32.py --pair CONTROL_DIR TREATMENT_DIR [--block 10]

ROOT holds one folder per block of seeds, ``seeds-<first>/`` (``make section32`` writes
``seeds-0`` for seeds 0-19 and ``seeds-4000`` for the fresh block 4000-4019), and in each one
``<name>/results.json`` per preset or control (:data:`PRESETS`, :data:`STEP_CONTROLS`). Prints,
as markdown:

- the criteria per preset and per ``--block`` seeds;
- the paper's claims on every block: swarm against individual learning, and in the maze swarm
  against the same learner without swarm rewards; two-sided permutation tests on the values and
  on their ranks, Cliff's delta, and Holm's correction over the table's tests on ranks;
- the critic step controls (departure 23's rule groups against the product alone, each with its
  own critic step and with the other's), with the same tests;
- the swarm runs above the individual median, and the fuzzy nets' sizes.

A preset or control missing from a block is left out of that block's tables. ``--pair``
prints the criteria and the comparison table for two ``swarm-nf train`` output folders (a
variant against its control).
"""

from __future__ import annotations

import argparse
import statistics
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from criteria import RunFigures, converge_value, greedy_value, load, summary

from swarm_nf_ros.stats import holm, permutation_p

PRESETS = (
    "paper-I-individual", "paper-I-swarm", "paper-II-individual", "paper-II-swarm",
    "paper-II-individual-same-learner",
)
STEP_CONTROLS = {
    "paper-II-swarm": "rule groups, beta_v 0.3 (paper-II-swarm)",
    "step-grouped-matched": "rule groups, critic step matched to the product's",
    "step-product": "product alone, beta_v 0.3",
    "step-product-matched": "product alone, critic step matched to the groups'",
}
"""The four cells of the critic step question (folder: what it is); see docs/section32.md."""
PAPER_NET = {"paper-I": "105 MFs / 2756 rules", "paper-II": "109 MFs / 2970 rules"}

Value = Callable[[RunFigures], float]
FIGURES: tuple[tuple[str, Value], ...] = (
    ("greedy route (last arrival, steps)", greedy_value),
    ("trials to converge", converge_value),
    ("greedy in-band fraction", lambda r: r.greedy_in_band or 0.0),
)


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


def _p(p: float) -> str:
    return f"{p:.2g}"


def _median(values: Sequence[float | None]) -> str:
    known = [v for v in values if v is not None]
    return "-" if not known else f"{statistics.median(known):g}"


def blocks(root: Path) -> list[Path]:
    """ROOT's ``seeds-<first>`` folders, by their first seed."""
    found = [d for d in root.glob("seeds-*") if d.is_dir() and d.name[6:].isdigit()]
    return sorted(found, key=lambda d: int(d.name[6:]))


def runs_of(block: Path, name: str) -> tuple[int, list[RunFigures]] | None:
    """The runs of ``block/name``; None if that folder has no results.json."""
    path = block / name / "results.json"
    return load([path]) if path.exists() else None


def criteria_table(roots: Sequence[Path], names: Sequence[str], size: int) -> str:
    lines = [
        "| preset | seeds | trapped at the end | greedy <= 1.3 x shortest | greedy in-band (mean) "
        "| greedy last arrival (median) | trials to converge (median) | capped trials |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name in names:
        for block in roots:
            found = runs_of(block, name)
            if found is None:
                continue
            shortest, every = found
            for b in range(0, len(every), size):
                runs = every[b:b + size]
                s = summary(shortest, runs)
                band = "-" if s["in_band_mean"] is None else f"{s['in_band_mean']:.2f}"
                lines.append(
                    f"| {name} | {runs[0].seed}-{runs[-1].seed} | {s['trapped']} of {s['runs']} "
                    f"| {s['greedy_ok']} of {s['runs']} | {band} | {_median(s['greedy_last'])} "
                    f"| {_median(s['converge'])} | {s['capped']} |"
                )
    return "\n".join(lines)


Comparison = tuple[str, str, str]
"""(what is compared, the control's folder, the treatment's folder)."""


def comparison_table(block: Path, comparisons: Sequence[Comparison]) -> str:
    """Per comparison and figure: both means, the difference, Cliff's delta, p on the values,
    p on the ranks and the ranks' p after Holm's correction over every row of the table."""
    rows: list[list[str]] = []
    rank_ps: list[float] = []
    for what, control, treatment in comparisons:
        a_found, b_found = runs_of(block, control), runs_of(block, treatment)
        if a_found is None or b_found is None:
            continue
        for figure, value in FIGURES:
            a = [value(r) for r in a_found[1]]
            b = [value(r) for r in b_found[1]]
            ma, mb = statistics.fmean(a), statistics.fmean(b)
            rk = ranks(a + b)
            p_rank = permutation_p(rk[len(a):], rk[:len(a)])
            rank_ps.append(p_rank)
            rows.append([
                figure, what, f"{ma:.3g}", f"{mb:.3g}", f"{mb - ma:+.3g}",
                f"{cliffs_delta(b, a):+.2f}", _p(permutation_p(b, a)), _p(p_rank), "",
                f"{len(a)} + {len(b)}",
            ])
    for row, adjusted in zip(rows, holm(rank_ps), strict=True):
        row[8] = _p(adjusted)
    lines = [
        "| figure | compared | control (mean) | treatment (mean) | difference | Cliff's delta "
        "| p | p on ranks | Holm (ranks) | runs |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)


CLAIMS: tuple[Comparison, ...] = (
    ("open square: swarm vs individual", "paper-I-individual", "paper-I-swarm"),
    ("maze: swarm vs individual", "paper-II-individual", "paper-II-swarm"),
    ("maze: swarm vs the same learner without swarm rewards",
     "paper-II-individual-same-learner", "paper-II-swarm"),
    ("maze: the same learner without swarm rewards vs individual",
     "paper-II-individual", "paper-II-individual-same-learner"),
)
STEP: tuple[Comparison, ...] = (
    ("groups vs product (each its own step)", "step-product", "paper-II-swarm"),
    ("product with the groups' step vs product", "step-product", "step-product-matched"),
    ("groups vs product with the groups' step", "step-product-matched", "paper-II-swarm"),
    ("groups with the product's step vs groups", "paper-II-swarm", "step-grouped-matched"),
    ("groups with the product's step vs product", "step-product", "step-grouped-matched"),
)


def band_check(block: Path) -> str:
    out = []
    for arena, controls in (("paper-I", ("paper-I-individual",)),
                            ("paper-II", ("paper-II-individual",
                                          "paper-II-individual-same-learner"))):
        swarm = runs_of(block, f"{arena}-swarm")
        for control in controls:
            ind = runs_of(block, control)
            if swarm is None or ind is None:
                continue
            median = statistics.median(r.greedy_in_band or 0.0 for r in ind[1])
            above = sum((r.greedy_in_band or 0.0) > median for r in swarm[1])
            out.append(f"- {arena}-swarm: {above} of {len(swarm[1])} runs above {control}'s "
                       f"median in-band fraction ({median:.2f})")
    return "\n".join(out)


def net_table(block: Path, names: Sequence[str]) -> str:
    lines = ["| preset | membership functions per agent | rules per agent | paper |",
             "|---|---|---|---|"]
    for name in names:
        found = runs_of(block, name)
        if found is None:
            continue
        mfs = [m for r in found[1] for m in r.mfs]
        rules = [k for r in found[1] for k in r.rules]
        paper = PAPER_NET.get(name[:8].rstrip("-"), "")
        lines.append(f"| {name} | {min(mfs)}-{max(mfs)} (median {statistics.median(mfs):g}) "
                     f"| {min(rules)}-{max(rules)} (median {statistics.median(rules):g}) "
                     f"| {paper} |")
    return "\n".join(lines)


def _seeds(block: Path) -> str:
    found = runs_of(block, "paper-II-swarm") or runs_of(block, PRESETS[0])
    if found is None:
        return block.name
    return f"seeds {found[1][0].seed}-{found[1][-1].seed}"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("root", type=Path, nargs="?")
    p.add_argument("--block", type=int, default=10, help="runs per block of seeds")
    p.add_argument("--pair", nargs=2, type=Path, metavar=("CONTROL", "TREATMENT"))
    args = p.parse_args(argv)
    if args.pair is not None:
        names = [str(d) for d in args.pair]
        print(criteria_table([Path()], names, args.block), end="\n\n")
        print(comparison_table(Path(), [("variant vs control", *names)]))
        return 0
    if args.root is None:
        p.error("give ROOT or --pair")
    roots = blocks(args.root)
    if not roots:
        print(f"report32: {args.root}: no seeds-<first> folders", file=sys.stderr)
        return 2
    print("## Criteria\n")
    print(criteria_table(roots, PRESETS, args.block), end="\n\n")
    print("## Critic step controls\n")
    controls = [name for name in STEP_CONTROLS if name not in PRESETS]
    print(criteria_table(roots, controls, args.block), end="\n\n")
    for block in roots:
        print(f"## Claims, {_seeds(block)}\n")
        print(comparison_table(block, CLAIMS), end="\n\n")
        print(band_check(block), end="\n\n")
        print(f"## Critic step, {_seeds(block)}\n")
        print(comparison_table(block, STEP), end="\n\n")
    print(f"## Net sizes, {_seeds(roots[0])}\n")
    print(net_table(roots[0], [*PRESETS, *controls]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
