"""``swarm-nf bag plot``: the run's pictures, from the bag alone."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from swarm_nf_ros.bag.commands import episodes as bag_episodes
from swarm_nf_ros.bag.reader import BagReader, decoded
from swarm_nf_ros.ros.names import agent_topic
from swarm_nf_ros.plots import _pyplot, plot_fuzzy_growth, plot_learning_curve, plot_routes

__all__ = ["plot_bag"]


def _diagnostics_of(topic: str) -> int | None:
    """The agent whose diagnostics ``topic`` carries, or None."""
    leaf = agent_topic(topic)
    return leaf[0] if leaf is not None and leaf[1] == "diagnostics" else None


def _growth(path: Path) -> list[list[list[int]]]:
    """Per agent, [step, mfs..., rules] from its diagnostics."""
    per_agent: dict[int, list[list[int]]] = {}
    for msg, content in decoded(BagReader(path), only=lambda t: _diagnostics_of(t) is not None):
        agent = _diagnostics_of(msg.topic)
        if agent is not None and content.status:
            values = {kv.key: kv.value for kv in content.status[0].values}
            rows = per_agent.setdefault(agent, [])
            rows.append([len(rows) + 1, *(int(m) for m in values["mfs"].split(",")),
                         int(values["rules"])])
    return [per_agent[i] for i in sorted(per_agent)]


def plot_bag(path: Path, out: Path, chosen: str | None) -> tuple[list[Path], list[str]]:
    rows, damage = bag_episodes(path)
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    if not rows:
        return written, [*damage, f"{path}: no complete episode recorded"]
    run = BagReader(path).description
    name = run.scenario or path.name
    written.append(plot_learning_curve({name: [[r.steps for r in rows]]},
                                       out / "learning_curve.png", f"{name}: steps per trial"))
    picks = [int(e) for e in chosen.split(",")] if chosen else [rows[0].episode, rows[-1].episode]
    world = dict(run.world or {})
    config: dict[str, Any] = {"world": {"width": 36, "height": 36, "goals": [], **world}}
    by_episode = {r.episode: r for r in rows}
    for e in picks:
        if e in by_episode:
            written.append(plot_routes(by_episode[e].routes, config, out / f"routes_ep{e}.png",
                                       f"{name}: trial {e}"))
    growth = _growth(path)
    if growth:
        written.append(plot_fuzzy_growth(growth, out / "fuzzy_growth.png",
                                         f"{name}: fuzzy net growth (per agent update)"))
    if len(rows[0].routes) > 1:
        plt = _pyplot()
        fig, ax = plt.subplots(figsize=(7, 3.5), dpi=120)
        series: list[float] = []
        for r in rows:
            for points in zip(*r.routes):
                series.append(min(math.dist(a, b) for i, a in enumerate(points)
                                  for j, b in enumerate(points) if i < j))
        ax.plot(series, lw=0.6)
        ax.set_xlabel("step (all episodes)")
        ax.set_ylabel("closest pair distance")
        ax.set_title(f"{name}: inter-agent distance")
        fig.tight_layout()
        fig.savefig(out / "distance.png")
        plt.close(fig)
        written.append(out / "distance.png")
    return written, damage
