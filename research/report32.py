"""The Section 3.2 tables of docs/section32.md, from the final runs' results.json files.

    python research/report32.py ROOT [--block 10] [--more ROOT2]
        [--replace PRESET=DIR ...] [--replace-more PRESET=DIR ...]

ROOT holds ``<preset>/results.json`` for the four presets (``make section32`` writes them, 20
runs each: seeds 0-19). Prints, as markdown: the criteria per preset and block of ``--block``
seeds (seeds 0-9 chose the settings, 10-19 are held out),
the paper's claims (swarm against individual, permutation tests over all runs on the values and
on their ranks, effect size as the difference of means and Cliff's delta) and the fuzzy nets'
sizes. ``--more ROOT2`` (the same layout, further seeds) adds their runs to the claims.
``--replace PRESET=DIR`` reads that preset's runs from ``DIR/results.json`` instead of ROOT's (for
instance individual runs with the swarm preset's learner, to compare like with like), and
``--replace-more PRESET=DIR`` instead of ROOT2's.
"""

from __future__ import annotations

import argparse
import statistics
import sys
from collections.abc import Sequence
from pathlib import Path

from criteria import RunFigures, converge_value, greedy_value, load, summary

from swarm_nf_ros.stats import permutation_p

PRESETS = ("paper-I-individual", "paper-I-swarm", "paper-II-individual", "paper-II-swarm")
PAPER_NET = {"paper-I": "105 MFs / 2756 rules", "paper-II": "109 MFs / 2970 rules"}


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
    """A permutation test's p; 0 hits of its 100,000 draws reads "< 1e-05"."""
    return "< 1e-05" if p == 0 else f"{p:.2g}"


def _median(values: Sequence[float | None]) -> str:
    known = [v for v in values if v is not None]
    return "-" if not known else f"{statistics.median(known):g}"


REPLACED: dict[tuple[Path, str], Path] = {}
"""(root, preset) whose runs are read from another folder (``--replace``, ``--replace-more``)."""


def _runs(root: Path, preset: str) -> tuple[int, list[RunFigures]]:
    return load([REPLACED.get((root, preset), root / preset) / "results.json"])


def criteria_table(root: Path, block: int) -> str:
    lines = [
        "| preset | seeds | trapped at the end | greedy <= 1.3 x shortest | greedy in-band (mean) "
        "| greedy last arrival (median) | trials to converge (median) | capped trials |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for preset in PRESETS:
        shortest, every = _runs(root, preset)
        for b in range(0, len(every), block):
            runs = every[b:b + block]
            s = summary(shortest, runs)
            band = "-" if s["in_band_mean"] is None else f"{s['in_band_mean']:.2f}"
            lines.append(
                f"| {preset} | {runs[0].seed}-{runs[-1].seed} | {s['trapped']} of {s['runs']} "
                f"| {s['greedy_ok']} of {s['runs']} | {band} | {_median(s['greedy_last'])} "
                f"| {_median(s['converge'])} | {s['capped']} |"
            )
    return "\n".join(lines)


def claims_table(roots: Sequence[Path]) -> str:
    lines = [
        "| claim | arena | individual (mean) | swarm (mean) | difference | Cliff's delta | p |"
        " p on ranks | runs |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for arena, name in (("paper-I", "open square"), ("paper-II", "maze")):
        ind = [r for root in roots for r in _runs(root, f"{arena}-individual")[1]]
        swa = [r for root in roots for r in _runs(root, f"{arena}-swarm")[1]]
        rows = [
            ("greedy route (last arrival, steps)", greedy_value),
            ("trials to converge", converge_value),
            ("greedy in-band fraction", lambda r: r.greedy_in_band or 0.0),
        ]
        for claim, value in rows:
            a = [value(r) for r in ind]
            b = [value(r) for r in swa]
            ma, mb = statistics.fmean(a), statistics.fmean(b)
            rk = ranks(a + b)
            p_rank = permutation_p(rk[len(a):], rk[:len(a)])
            lines.append(
                f"| {claim} | {name} | {ma:.3g} | {mb:.3g} | {mb - ma:+.3g} "
                f"| {cliffs_delta(b, a):+.2f} | {_p(permutation_p(b, a))} | {_p(p_rank)} "
                f"| {len(a)} + {len(b)} |"
            )
    return "\n".join(lines)


def band_check(root: Path) -> str:
    out = []
    for arena in ("paper-I", "paper-II"):
        _, ind = _runs(root, f"{arena}-individual")
        _, swa = _runs(root, f"{arena}-swarm")
        median = statistics.median(r.greedy_in_band or 0.0 for r in ind)
        above = sum((r.greedy_in_band or 0.0) > median for r in swa)
        out.append(f"- {arena}: {above} of {len(swa)} swarm runs above the individual runs' median"
                   f" in-band fraction ({median:.2f})")
    return "\n".join(out)


def net_table(root: Path) -> str:
    lines = ["| preset | membership functions per agent | rules per agent | paper |",
             "|---|---|---|---|"]
    for preset in PRESETS:
        _, runs = _runs(root, preset)
        mfs = [m for r in runs for m in r.mfs]
        rules = [k for r in runs for k in r.rules]
        lines.append(f"| {preset} | {min(mfs)}-{max(mfs)} (median {statistics.median(mfs):g}) "
                     f"| {min(rules)}-{max(rules)} (median {statistics.median(rules):g}) "
                     f"| {PAPER_NET[preset.rsplit('-', 1)[0]]} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("root", type=Path)
    p.add_argument("--block", type=int, default=10, help="runs per block of seeds")
    p.add_argument("--more", type=Path, help="the same presets on further seeds")
    p.add_argument("--replace", action="append", default=[], metavar="PRESET=DIR",
                   help="read PRESET's runs from DIR/results.json instead of ROOT's")
    p.add_argument("--replace-more", action="append", default=[], metavar="PRESET=DIR",
                   help="the same for --more's runs")
    args = p.parse_args(argv)
    for flag, root, items in (("--replace", args.root, args.replace),
                              ("--replace-more", args.more, args.replace_more)):
        for item in items:
            preset, sep, folder = item.partition("=")
            if preset not in PRESETS or not sep or root is None:
                p.error(f"{flag} {item}: expected PRESET=DIR with PRESET one of {list(PRESETS)}"
                        + (" and --more" if root is None else ""))
            REPLACED[(root, preset)] = Path(folder)
    print(criteria_table(args.root, args.block), end="\n\n")
    print(claims_table([args.root]), end="\n\n")
    if args.more:
        print(criteria_table(args.more, args.block), end="\n\n")
        print(claims_table([args.root, args.more]), end="\n\n")
    print(band_check(args.root), end="\n\n")
    print(net_table(args.root))
    return 0


if __name__ == "__main__":
    sys.exit(main())
