"""Pictures of a training run, drawn like the paper's figures (PNG, no display needed).

* ``learning_curve.png``: steps per episode, mean over runs with the min-max spread (Fig. 6, 7).
* ``routes_ep<N>.png``: every agent's route in episode N of run 0, the swarm centre marked "+"
  (Fig. 8-10); ``routes_greedy.png``: the greedy routes after training (Fig. 9).
* ``fuzzy_growth.png``: membership functions and rules against steps, run 0 (Fig. 11).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from swarm_nf_ros.results import Results

__all__ = ["plot_fuzzy_growth", "plot_learning_curve", "plot_routes", "write_figures"]

_COLOURS = ("tab:blue", "tab:red", "tab:green", "tab:purple", "tab:orange", "tab:brown")


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_learning_curve(
    curves: dict[str, Sequence[Sequence[int]]], path: Path, title: str, reference: float = 100.0
) -> Path:
    """Mean steps per episode over runs (median dashed), shaded min-max, one line per label."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 4.2), dpi=120)
    for (label, runs), colour in zip(curves.items(), _COLOURS):
        data = np.asarray(runs, dtype=float)
        episodes = np.arange(1, data.shape[1] + 1)
        mean = data.mean(axis=0)
        ax.fill_between(episodes, data.min(axis=0), data.max(axis=0), color=colour, alpha=0.15)
        ax.plot(episodes, mean, color=colour, lw=1.2, label=f"{label} (mean of {len(data)} runs)")
        if len(data) > 2:
            ax.plot(episodes, np.median(data, axis=0), color=colour, lw=0.9, ls="--",
                    label=f"{label} (median)")
        below = np.flatnonzero(mean < reference)
        if below.size:
            ax.axvline(below[0] + 1, color=colour, ls=":", lw=1)
    ax.axhline(reference, color="grey", ls="--", lw=0.8, label=f"{reference:g} steps")
    ax.set_yscale("log")
    ax.set_xlabel("trial (episode)")
    ax.set_ylabel("steps to the goal")
    ax.set_title(title)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, which="both")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def _draw_routes(ax: Any, routes: Sequence[Sequence[Sequence[float]]], world: dict[str, Any]) -> None:
    draw_arena(ax, world)
    for i, route in enumerate(routes):
        pts = np.asarray(route, dtype=float)
        colour = _COLOURS[i % len(_COLOURS)]
        ax.plot(pts[:, 0], pts[:, 1], color=colour, lw=1, alpha=0.8,
                label=f"agent {i}: {len(pts) - 1} steps")
        ax.plot(*pts[0], "o", color=colour, ms=5)
        ax.plot(*pts[-1], "s", color=colour, ms=5)
    if len(routes) > 1:
        together = min(len(r) for r in routes)
        centre = np.mean([np.asarray(r[:together], dtype=float) for r in routes], axis=0)
        ax.plot(centre[:, 0], centre[:, 1], "+", color="black", ms=4, alpha=0.6,
                label="swarm centre")
    if routes:
        ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=3,
                  frameon=False)
    ax.grid(alpha=0.2)


def plot_routes(
    routes: Sequence[Sequence[Sequence[float]]],
    config: dict[str, Any],
    path: Path,
    title: str,
) -> Path:
    """Each agent's route on the arena, its start and end, the goal areas and, with two or
    more agents, the swarm centre "+" at every step on which they all travelled."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(5.2, 5.8), dpi=120)
    _draw_routes(ax, routes, config["world"])
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def plot_routes_panels(
    panels: Sequence[tuple[Sequence[Sequence[Sequence[float]]], dict[str, Any], str]],
    path: Path,
    title: str,
) -> Path:
    """Several route pictures side by side (the paper's Fig. 13 and 14: (a) individual, (b)
    swarm learning); each panel is (routes, config, its title)."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, len(panels), figsize=(5.0 * len(panels), 5.8), dpi=120,
                             squeeze=False)
    for ax, (routes, config, sub) in zip(axes[0], panels):
        _draw_routes(ax, routes, config["world"])
        ax.set_title(sub, fontsize=10)
    fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def draw_arena(ax: Any, world: dict[str, Any]) -> None:
    """The arena of a world config (as plain data): bounds, goal areas, obstacles, walls.

    Grid cells are drawn as unit squares around their centres; the continuous arena is the
    square [0, width] x [0, height] with its rectangles and segments as they are."""
    from matplotlib.patches import Rectangle

    width, height = world["width"], world["height"]
    continuous = world.get("space", "grid") == "continuous"
    pad = 0.0 if continuous else 0.5
    for goal in world["goals"]:
        (x0, x1), (y0, y1) = goal["x"], goal["y"]
        ax.add_patch(Rectangle((x0 - pad, y0 - pad), x1 - x0 + 2 * pad, y1 - y0 + 2 * pad,
                               color="gold", alpha=0.35))
    for ob in world.get("obstacles", []):
        (x0, x1), (y0, y1) = ob["x"], ob["y"]
        ax.add_patch(Rectangle((x0, y0), max(x1 - x0, 0.15), max(y1 - y0, 0.15),
                               color="dimgrey", alpha=0.9))
    for (ax_, ay), (bx, by) in world.get("walls", []):
        ax.plot([ax_, bx], [ay, by], color="dimgrey", lw=2.5)
    if continuous:
        ax.add_patch(Rectangle((0, 0), width, height, fill=False, color="black", lw=1.5))
        ax.set_xlim(-0.5, width + 0.5)
        ax.set_ylim(-0.5, height + 0.5)
    else:
        ax.set_xlim(0.5, width + 0.5)
        ax.set_ylim(0.5, height + 0.5)
    ax.set_aspect("equal")
    ax.set_xlabel("x")
    ax.set_ylabel("y")


def plot_arena(config: dict[str, Any], path: Path, title: str) -> Path:
    """The arena alone, with each agent's start marked."""
    plt = _pyplot()
    world = config["world"]
    fig, ax = plt.subplots(figsize=(5.2, 5.4), dpi=120)
    draw_arena(ax, world)
    for i, (x, y) in enumerate(world["starts"]):
        colour = _COLOURS[i % len(_COLOURS)]
        ax.plot(x, y, "o", color=colour, ms=5, label=f"agent {i} start ({x:g}, {y:g})")
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=2, frameon=False)
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.2)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def plot_fuzzy_growth(growth: Sequence[Sequence[Sequence[int]]], path: Path, title: str) -> Path:
    """Per agent, membership functions per dimension and rules against cumulative steps."""
    plt = _pyplot()
    fig, (ax_mf, ax_rules) = plt.subplots(1, 2, figsize=(9, 3.6), dpi=120)
    for i, rows in enumerate(growth):
        data = np.asarray(rows, dtype=float)
        colour = _COLOURS[i % len(_COLOURS)]
        steps = data[:, 0]
        for d in range(1, data.shape[1] - 1):
            ax_mf.plot(steps, data[:, d], color=colour, ls="-" if d == 1 else "--",
                       label=f"agent {i}, {'xyz'[d - 1] if d <= 3 else d}")
        ax_rules.plot(steps, data[:, -1], color=colour, label=f"agent {i}")
    for ax, ylabel in ((ax_mf, "membership functions"), (ax_rules, "rules")):
        ax.set_xscale("log")
        ax.set_xlabel("steps (cumulative)")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def write_figures(results: Results, out_dir: Path) -> list[Path]:
    """Every picture of ``results`` (results.json's contents) into ``out_dir``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    name = results["scenario"]
    runs = results["runs"]
    paths = [
        plot_learning_curve(
            {name: [r["episode_steps"] for r in runs]},
            out_dir / "learning_curve.png",
            f"{name}: steps per trial",
        )
    ]
    first = runs[0]
    for episode, route in sorted(first["routes"].items(), key=lambda kv: int(kv[0])):
        paths.append(
            plot_routes(
                route, results["config"], out_dir / f"routes_ep{episode}.png",
                f"{name}, run 0 (seed {first['seed']}): trial {episode}",
            )
        )
    if first["greedy_route"] is not None:
        paths.append(
            plot_routes(
                first["greedy_route"], results["config"], out_dir / "routes_greedy.png",
                f"{name}, run 0 (seed {first['seed']}): greedy route after training",
            )
        )
    if any(first["growth"]):  # the tabular baselines have no fuzzy net
        paths.append(
            plot_fuzzy_growth(
                first["growth"], out_dir / "fuzzy_growth.png",
                f"{name}, run 0: fuzzy net growth",
            )
        )
    return paths
