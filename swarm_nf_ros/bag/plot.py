"""``swarm-nf bag plot``: the run's pictures, from the bag alone.

``markers_ep<N>.png`` draws what Foxglove's 3D panel shows of episode N: the recorded
``/swarm/markers`` (arena, agents, bands, centre, trails), seen from above, at the episode's
first, middle and last frame. It draws each marker by its type from the bag, not from the
scenario, so it shows what was recorded."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from swarm_nf_ros.bag.commands import NOT_THIS_MESSAGE, EpisodeSummary, episode_summaries
from swarm_nf_ros.bag.reader import BagReader, decoded
from swarm_nf_ros.bag.writer import BagError
from swarm_nf_ros.errors import describe_os_error
from swarm_nf_ros.ros.events import EpisodeEnded, EpisodeStarted, decode_event
from swarm_nf_ros.ros.names import EPISODE, MARKERS, POSES, agent_topic
from swarm_nf_ros.plots import _pyplot, plot_fuzzy_growth, plot_learning_curve, plot_routes

__all__ = ["plot_bag", "plot_markers"]

_CUBE, _SPHERE, _CYLINDER, _LINE_STRIP, _LINE_LIST, _TEXT = 1, 2, 3, 4, 5, 9


def _diagnostics_of(topic: str) -> int | None:
    """The agent whose diagnostics ``topic`` carries, or None."""
    leaf = agent_topic(topic)
    return leaf[0] if leaf is not None and leaf[1] == "diagnostics" else None


def _growth(reader: BagReader) -> list[list[list[int]]]:
    """Per agent, [step, mfs..., rules] from its diagnostics."""
    per_agent: dict[int, list[list[int]]] = {}
    for msg, content in decoded(reader, only=lambda t: _diagnostics_of(t) is not None):
        agent = _diagnostics_of(msg.topic)
        if agent is None:
            continue
        try:
            if not content.status:
                continue
            values = {kv.key: kv.value for kv in content.status[0].values}
            row = [*(int(m) for m in values["mfs"].split(",")), int(values["rules"])]
        except NOT_THIS_MESSAGE:
            reader.skip(msg)
            continue
        rows = per_agent.setdefault(agent, [])
        if rows and len(row) != len(rows[0]) - 1:  # another number of inputs: not this agent's
            reader.skip(msg)
            continue
        rows.append([len(rows) + 1, *row])
    return [per_agent[i] for i in sorted(per_agent)]


def _stamp(msg: Any) -> int:
    return int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)


def _episode_markers(
    bag: BagReader | Path, wanted: set[int],
) -> dict[int, tuple[list[Any], list[tuple[int, list[Any]]]]]:
    """Per wanted episode: its arena's markers and its frames as (step, markers)."""
    reader = bag if isinstance(bag, BagReader) else BagReader(bag)
    spans: dict[int, list[int]] = {}
    poses: list[int] = []
    arrays: list[tuple[int, list[Any]]] = []
    for msg, content in decoded(reader, only={EPISODE, MARKERS, POSES}):
        if content is None:
            continue
        try:
            if msg.topic == POSES:
                poses.append(_stamp(content))
            elif msg.topic == MARKERS:
                markers = list(content.markers)
                if markers and all(_drawable(m) for m in markers):
                    arrays.append((_stamp(markers[0]), markers))
                elif markers:
                    reader.skip(msg)
            elif content.status:
                st = content.status[0]
                event = decode_event(st.message, {kv.key: kv.value for kv in st.values})
                if isinstance(event, EpisodeStarted) and event.episode in wanted:
                    spans[event.episode] = [_stamp(content), _stamp(content)]
                elif isinstance(event, EpisodeEnded) and event.record.episode in spans:
                    spans[event.record.episode][1] = _stamp(content)
        except NOT_THIS_MESSAGE:  # an EventError too
            reader.skip(msg)
    poses.sort()
    out: dict[int, tuple[list[Any], list[tuple[int, list[Any]]]]] = {}
    for episode, (start, end) in spans.items():
        arena: list[Any] = []
        frames: list[tuple[int, list[Any]]] = []
        steps = [t for t in poses if start <= t <= end]
        for t, markers in arrays:
            if not start <= t <= end:
                continue
            if all(m.ns == "arena" for m in markers):
                arena = markers
            else:
                frames.append((steps.index(t) if t in steps else -1, markers))
        if frames:
            out[episode] = (arena, frames)
    return out


_FAR = 1e12
"""A marker coordinate or size beyond this is no arena's: its array is not drawn."""


def _drawable(m: Any) -> bool:
    """The marker's fields are what :func:`_draw_marker` can draw: colours in [0, 1], finite
    places and sizes, a short text."""
    colour = (m.color.r, m.color.g, m.color.b, m.color.a)
    places = [m.pose.position.x, m.pose.position.y, m.scale.x, m.scale.y,
              *(v for p in m.points for v in (p.x, p.y))]
    return (all(0.0 <= c <= 1.0 for c in colour) and all(abs(v) <= _FAR for v in places)
            and isinstance(m.ns, str) and isinstance(m.text, str) and len(m.text) <= 100)


def _draw_marker(ax: Any, m: Any) -> None:
    """One marker seen from above (x right, y up), by its type."""
    from matplotlib.patches import Circle, Rectangle

    colour = (m.color.r, m.color.g, m.color.b)
    alpha = m.color.a
    if alpha <= 0:
        return
    x, y = m.pose.position.x, m.pose.position.y
    if m.type == _CUBE:
        ax.add_patch(Rectangle((x - m.scale.x / 2, y - m.scale.y / 2), m.scale.x, m.scale.y,
                               color=colour, alpha=alpha, lw=0))
    elif m.type in (_SPHERE, _CYLINDER):
        ax.add_patch(Circle((x, y), m.scale.x / 2, color=colour, alpha=alpha,
                            zorder=4 if m.type == _SPHERE else 5))
    elif m.type in (_LINE_STRIP, _LINE_LIST) and m.points:
        xs = [x + p.x for p in m.points]
        ys = [y + p.y for p in m.points]
        width = max(0.6, 12 * m.scale.x)
        if m.type == _LINE_STRIP:
            ax.plot(xs, ys, color=colour, alpha=alpha, lw=width, zorder=3)
        else:
            for k in range(0, len(xs) - 1, 2):
                ax.plot(xs[k:k + 2], ys[k:k + 2], color=colour, alpha=alpha, lw=width, zorder=3)
    elif m.type == _TEXT and m.text:
        ax.text(x, y, m.text, color="black", alpha=max(alpha, 0.3), ha="center", va="center",
                fontsize=7, zorder=6, parse_math=False)


def plot_markers(reader: BagReader, out: Path, episodes: list[int], name: str) -> list[Path]:
    """``markers_ep<N>.png`` for each of ``episodes`` with recorded markers."""
    found = _episode_markers(reader, set(episodes))
    written: list[Path] = []
    plt = _pyplot()
    for episode in episodes:
        if episode not in found:
            continue
        arena, frames = found[episode]
        picks = sorted({0, len(frames) // 2, len(frames) - 1})
        fig, axes = plt.subplots(1, len(picks), figsize=(4.6 * len(picks), 4.9), dpi=110,
                                 squeeze=False)
        for ax, k in zip(axes[0], picks):
            step, markers = frames[k]
            for m in [*arena, *markers]:
                _draw_marker(ax, m)
            ax.autoscale_view()
            ax.set_aspect("equal")
            ax.set_xlabel("x")
            ax.set_ylabel("y")
            ax.set_title(f"step {step}" if step >= 0 else "a frame", fontsize=10)
        fig.suptitle(f"{name}: trial {episode}, /swarm/markers as recorded (seen from above)",
                     fontsize=11)
        fig.tight_layout()
        target = out / f"markers_ep{episode}.png"
        fig.savefig(target)
        plt.close(fig)
        written.append(target)
    return written


def _episode_list(text: str) -> list[int]:
    try:
        return [int(e) for e in text.split(",")]
    except ValueError:
        raise BagError(f"--episodes {text!r}: not a list of episode numbers such as 1,300"
                       ) from None


def plot_bag(path: Path, out: Path, chosen: str | None) -> tuple[list[Path], list[str]]:
    """The PNGs of the module docstring into ``out``; and what was wrong with the bag. A
    folder that cannot be written is :class:`BagError`."""
    picked = _episode_list(chosen) if chosen else None
    reader = BagReader(path)
    rows = episode_summaries(reader)
    try:
        written = _plot(reader, rows, out, picked)
    except OSError as exc:
        raise BagError(f"{out}: cannot write the plots ({describe_os_error(exc)})") from None
    problems = reader.problems()
    if not rows:
        problems.append(f"{path}: no complete episode recorded")
    return written, problems


def _plot(reader: BagReader, rows: list[EpisodeSummary], out: Path,
          picked: list[int] | None) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    if not rows:
        return written
    run = reader.description
    name = run.scenario or reader.path.name
    written.append(plot_learning_curve({name: [[r.steps for r in rows]]},
                                       out / "learning_curve.png", f"{name}: steps per trial"))
    picks = picked or [rows[0].episode, rows[-1].episode]
    world = dict(run.world or {})
    config: dict[str, Any] = {"world": {"width": 36, "height": 36, "goals": [], **world}}
    by_episode = {r.episode: r for r in rows}
    for e in picks:
        if e in by_episode and all(by_episode[e].routes):  # a lost start event: no route
            written.append(plot_routes(by_episode[e].routes, config, out / f"routes_ep{e}.png",
                                       f"{name}: trial {e}"))
    written += plot_markers(reader, out, [e for e in picks if e in by_episode], name)
    growth = _growth(reader)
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
    return written
