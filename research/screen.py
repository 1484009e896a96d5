"""Train variants of the Section 3.2 presets and print the criteria of docs/section32.md.

    python research/screen.py --variant NAME [--set key=value ...] [--presets ...]
        [--seed 0] [--runs 10] [--episodes 2000] [--out out/research]
    python research/screen.py --report out/research/NAME     # the table again, from the files

A variant is a name and a list of overrides applied to every preset; each preset's runs go to
``OUT/NAME/<preset>-s<seed>/results.json``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from criteria import load, summary

from swarm_nf_ros.config import apply_overrides, parse_override
from swarm_nf_ros.scenarios import get_scenario
from swarm_nf_ros.train import train

PRESETS = ("paper-I-individual", "paper-I-swarm", "paper-II-individual", "paper-II-swarm")


def _row(name: str, paths: list[Path]) -> str:
    shortest, runs = load(paths)
    s = summary(shortest, runs)
    band = "-" if s["in_band_mean"] is None else f"{s['in_band_mean']:.2f}"
    greedy = " ".join("-" if g is None else str(g) for g in s["greedy_last"])
    conv = " ".join("-" if c is None else str(c) for c in s["converge"])
    rules = f"{min(s['rules'])}-{max(s['rules'])}"
    return (f"{name:<22} runs {s['runs']:>2}  trapped {s['trapped']:>2}"
            f"  greedy<=1.3x {s['greedy_ok']:>2}"
            f"  in-band {band:>4}  capped {s['capped']:>6}  rules {rules}"
            f"\n{'':<22} greedy [{greedy}]\n{'':<22} converge [{conv}]")


def report(root: Path) -> None:
    for preset in PRESETS:
        paths = sorted(root.glob(f"{preset}-s*/results.json"))
        if paths:
            print(_row(preset, paths))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--variant")
    p.add_argument("--set", action="append", default=[], dest="overrides")
    p.add_argument("--presets", nargs="*", default=list(PRESETS))
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--runs", type=int, default=10)
    p.add_argument("--episodes", type=int, default=2000)
    p.add_argument("--out", default="out/research")
    p.add_argument("--report")
    args = p.parse_args(argv)
    if args.report:
        report(Path(args.report))
        return 0
    if not args.variant:
        p.error("--variant or --report")
    root = Path(args.out) / args.variant
    (root).mkdir(parents=True, exist_ok=True)
    (root / "overrides.txt").write_text("\n".join(args.overrides) + "\n")
    for preset in args.presets:
        overrides = [*args.overrides, f"experiment.runs={args.runs}",
                     f"experiment.episodes={args.episodes}", f"experiment.seed={args.seed}"]
        scenario = apply_overrides(get_scenario(preset), [parse_override(o) for o in overrides])
        out = root / f"{preset}-s{args.seed}"
        t0 = time.perf_counter()
        train(scenario, out)
        print(f"[{preset} seed {args.seed}: {time.perf_counter() - t0:.0f} s]", flush=True)
        print(_row(preset, [out / "results.json"]), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
