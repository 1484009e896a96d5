"""Every variant screened for Section 3.2, as a markdown table (docs/section32.md).

    python research/variants.py out/research [--seeds 0]

One row per variant and preset: the overrides (against the presets of research/screen.py's run),
the screen's size, runs trapped at the end, greedy last arrivals within 1.3 x the shortest route,
the mean greedy in-band fraction (two agents) and the capped trials.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from criteria import load, summary


CHOSEN = ("learner.v_init=100", "learner.coefficients=net", "learner.crash_critic=skip",
          "learner.repeat_heat=1.0")
"""The chosen learner (the Section 3.2 presets' TABLE_II); a row with all four shows "C"."""


def _shown(overrides: list[str]) -> str:
    """The overrides, with "C" for the chosen learner's four settings; a row that sets all four
    keys shows "C" and the ones it sets otherwise."""
    keys = {c.split("=")[0] for c in CHOSEN}
    if keys <= {o.split("=")[0] for o in overrides}:
        rest = [o for o in overrides if o not in CHOSEN]
        return " ".join(["C"] + [f"`{o}`" for o in rest])
    return " ".join(f"`{o}`" for o in overrides)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("root")
    p.add_argument("--seed", type=int, default=0, help="the screens' first seed")
    args = p.parse_args(argv)
    root = Path(args.root)
    print("| variant | overrides | preset | runs x trials | trapped | greedy <= 1.3 x shortest "
          "| in-band | capped |")
    print("|---|---|---|---|---|---|---|---|")
    rows = sorted(root.iterdir(), key=lambda d: d.stat().st_mtime)
    for variant in rows:
        files = sorted(
            variant.glob(f"*-s{args.seed}/results.json"), key=lambda f: f.stat().st_mtime
        )
        if not files:
            continue
        listed = variant / "overrides.txt"
        overrides = listed.read_text().split() if listed.exists() else []
        shown = _shown(overrides) or "(the presets as they were)"
        name = variant.name
        for f in files:
            shortest, runs = load([f])
            s = summary(shortest, runs)
            import json

            episodes = len(json.loads(f.read_text())["runs"][0]["episode_steps"])
            band = "-" if s["in_band_mean"] is None else f"{s['in_band_mean']:.2f}"
            preset = f.parent.name.rsplit("-s", 1)[0]
            print(f"| {name} | {shown} | {preset} | {s['runs']} x {episodes} | "
                  f"{s['trapped']} | {s['greedy_ok']} | {band} | {s['capped']} |")
            shown = "(as above)"
            name = ""
    return 0


if __name__ == "__main__":
    sys.exit(main())
