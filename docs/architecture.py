"""Draw docs/architecture.png: the ROS 2 system and the headless runner on the same core and world.

    .venv/bin/python docs/architecture.py            # writes docs/architecture.png
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import FancyArrowPatch, FancyBboxPatch  # noqa: E402

OUT = Path(__file__).with_name("architecture.png")

NODE = "#dbe9f6"
CORE = "#fde9c8"
RECORDER = "#e4f2dc"
PANEL = "#f6f6f6"


def box(ax, x, y, w, h, title, body="", color=NODE, size=10):
    ax.add_patch(FancyBboxPatch((x, y), w, h, boxstyle="round,pad=0.4,rounding_size=1.2",
                                fc=color, ec="#444444", lw=1.2))
    if body:
        ax.text(x + w / 2, y + h - 1.6, title, ha="center", va="top", fontsize=size,
                fontweight="bold")
        ax.text(x + w / 2, y + h - 4.6, body, ha="center", va="top", fontsize=size - 2,
                linespacing=1.35)
    else:
        ax.text(x + w / 2, y + h / 2, title, ha="center", va="center", fontsize=size,
                fontweight="bold")


def arrow(ax, start, end, label="", color="#333333", style="-|>", rad=0.0, at=0.5, dy=0.9,
          ha="center", size=8, dashed=False):
    ax.add_patch(FancyArrowPatch(start, end, arrowstyle=style, mutation_scale=13, color=color,
                                 lw=1.3, connectionstyle=f"arc3,rad={rad}",
                                 linestyle="--" if dashed else "-"))
    if label:
        x = start[0] + (end[0] - start[0]) * at
        y = start[1] + (end[1] - start[1]) * at + dy
        ax.text(x, y, label, ha=ha, va="bottom", fontsize=size, color=color, family="monospace")


def main() -> int:
    fig, ax = plt.subplots(figsize=(13, 9.6))
    ax.set_xlim(0, 100)
    ax.set_ylim(0, 75)
    ax.axis("off")

    # --- the ROS 2 system ----------------------------------------------------------------------
    ax.add_patch(FancyBboxPatch((1, 21), 98, 53, boxstyle="round,pad=0,rounding_size=1.5",
                                fc=PANEL, ec="#999999", lw=1))
    ax.text(2.5, 72.5, "swarm-nf run  (ROS 2 Jazzy; one process per node, or every node on one "
            "executor with --in-process)", fontsize=10.5, va="top", fontweight="bold")

    box(ax, 4, 38, 27, 28, "world_node",
        "node 'world'\n\n"
        "SwarmWorld:\nGridWorld / ContinuousWorld\n"
        "the rules and Eq. 13-15:\nworld/_physics.pyx\n\n"
        "owns the arena, the rewards\nand sim time; lockstep:\n"
        "step t waits for every\ntravelling agent's action t")

    ys = (58, 48, 38)
    names = ("agent_node --index 0", "agent_node --index 1", "agent_node --index N-1")
    for y, name in zip(ys, names):
        box(ax, 68, y, 28, 8, name, "FuzzyActorCritic, Eq. 1-12:\ncore/_learner.pyx", size=9.5)

    for k, y in enumerate(ys):
        mid = y + 4
        first = k == 0
        arrow(ax, (31.6, mid + 1.4), (67.6, mid + 1.4),
              "/swarm/poses  /swarm/episode  /agent_<i>/reward" if first else "", dy=0.3)
        arrow(ax, (67.6, mid - 1.4), (31.6, mid - 1.4),
              "/agent_<i>/action" if first else "", color="#b03a2e", dy=-2.6)

    box(ax, 38, 25, 24, 9, "recorder",
        "every topic, CDR bytes as delivered\n-> msg_bags/<name>/  (MCAP)",
        color=RECORDER, size=9.5)
    arrow(ax, (14, 37.4), (37.6, 28.0), "/clock, /swarm/*, every reward", color="#2e7d32", at=0.42,
          dy=-4.2, ha="right")
    arrow(ax, (82, 37.4), (62.4, 28.0), "action, /agent_<i>/diagnostics", color="#2e7d32",
          at=0.4, dy=-4.2, ha="left")
    arrow(ax, (50, 34.4), (31.6, 40.0), "/recorder/progress", color="#6a1b9a", at=0.25,
          dy=0.8, ha="left", rad=-0.2)

    box(ax, 36.5, 44.7, 27, 4.6, "", color=RECORDER)
    ax.text(50, 48.6, "foxglove_bridge  (with --foxglove)", ha="center", va="top", fontsize=8.5,
            fontweight="bold")
    ax.text(50, 46.6, "the topics a client wants; an outbox per client -> ws://127.0.0.1:8765",
            ha="center", va="top", fontsize=6.5)

    ax.text(50, 22.2, "swarm-nf run (ros/launch.py) starts every node with one --params-file, "
            "follows /swarm/episode, writes out/run-*/run.json", fontsize=8.5, ha="center",
            style="italic", color="#555555")

    # --- the headless runner -------------------------------------------------------------------
    ax.add_patch(FancyBboxPatch((1, 1), 98, 18, boxstyle="round,pad=0,rounding_size=1.5",
                                fc=PANEL, ec="#999999", lw=1))
    ax.text(2.5, 17.5, "swarm-nf train  (train.py: R runs in parallel over the cores; no rclpy)",
            fontsize=10.5, va="top", fontweight="bold")
    box(ax, 6, 4.5, 25, 8.5, "the same SwarmWorld",
        "GridWorld / ContinuousWorld\n(ParallelEnv shape)", color=CORE, size=9.5)
    box(ax, 68, 4.5, 28, 8.5, "the same FuzzyActorCritic x N",
        "reset(x0); act(); update(r, x, done)", color=CORE, size=9.5)
    arrow(ax, (31.6, 10.0), (67.6, 10.0), "observations, rewards", dy=0.3)
    arrow(ax, (67.6, 7.0), (31.6, 7.0), "actions", color="#b03a2e", dy=-2.6)
    ax.text(50, 1.8, "the same seed gives the same run as through ROS (step counts and "
            "bit-identical learners; the tests check it)", fontsize=8.5, ha="center",
            style="italic", color="#555555")

    fig.savefig(OUT, dpi=90, bbox_inches="tight")
    print(OUT)
    return 0


if __name__ == "__main__":
    sys.exit(main())
