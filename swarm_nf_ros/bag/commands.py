"""``swarm-nf bag ...``: what a researcher asks of a recorded run, answered from the bag alone."""

from __future__ import annotations

import csv
import io
import json
import math
import time
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from swarm_nf_ros.bag.reader import BagReader, decoded, recover

__all__ = ["EpisodeSummary", "episodes", "export", "info", "recover_command"]


def _stamp(msg: Any) -> int:
    return int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)


def _when(ns: int) -> str:
    return time.strftime("%b %d %Y %H:%M:%S", time.localtime(ns / 1e9)) + f".{ns % 10**9 // 10**6:03d}"


def info(path: Path) -> tuple[str, list[str]]:
    """The fields ``ros2 bag info`` prints, plus scenario, agents and episodes; and the damage."""
    reader = BagReader(path)
    counts: dict[str, int] = defaultdict(int)
    types: dict[str, str] = {}
    first = last = None
    ends = 0
    indexed = _from_summary(reader) if not reader.damage else None
    if indexed is not None:
        counts, types, first, last, ends = indexed
    else:  # no usable index: walk every record that is on disk
        for msg, content in decoded(reader, only={"/swarm/episode"}):
            counts[msg.topic] += 1
            types[msg.topic] = msg.type
            first = msg.log_time if first is None else min(first, msg.log_time)
            last = msg.log_time if last is None else max(last, msg.log_time)
            if content is not None and content.status and content.status[0].message == "end":
                ends += 1
    for topic, (type_name, _qos) in reader.topics().items():
        types.setdefault(topic, type_name)
    meta = reader.metadata or {}
    custom = {**reader.custom, **(meta.get("custom_data") or {})}
    size = reader.mcap_path.stat().st_size
    start, end = first or 0, last or 0
    lines = [
        f"Files:             {reader.mcap_path.name}",
        f"Bag size:          {size / 1024:.1f} KiB",
        f"Storage id:        {meta.get('storage_identifier', 'mcap')}",
        f"ROS Distro:        {meta.get('ros_distro', 'unknown')}",
        f"Duration:          {(end - start) / 1e9:.3f}s",
        f"Start:             {_when(start)} ({start / 1e9:.9f})",
        f"End:               {_when(end)} ({end / 1e9:.9f})",
        f"Messages:          {sum(counts.values())}",
        "Topic information:",
    ]
    for topic in sorted(types):
        lines.append(f"  Topic: {topic} | Type: {types[topic]} | Count: {counts.get(topic, 0)} | "
                     f"Serialization Format: cdr")
    lines += [
        f"Scenario:          {custom.get('swarm_nf.scenario', 'unknown')}",
        f"Agents:            {custom.get('swarm_nf.agents', 'unknown')}",
        f"Episodes:          {ends} recorded (of {custom.get('swarm_nf.episodes', '?')} planned)",
    ]
    lost = json.loads(custom.get("swarm_nf.lost_messages", "{}"))
    if lost:
        per_topic = ", ".join(f"{n} on {t}" for t, n in sorted(lost.items()))
        lines.append(f"Lost messages:     {sum(lost.values())} ({per_topic}): the recorder fell "
                     "behind and DDS no longer held them")
    return "\n".join(lines), reader.damage


def _from_summary(
    reader: BagReader,
) -> tuple[dict[str, int], dict[str, str], int, int, int] | None:
    """Counts and times from an intact file's summary; the episode count from its index."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    with open(reader.mcap_path, "rb") as fh:
        mcap = make_reader(fh, decoder_factories=[DecoderFactory()])
        summary = mcap.get_summary()
        if summary is None or summary.statistics is None:
            return None
        stats = summary.statistics
        counts = {summary.channels[c].topic: n for c, n in stats.channel_message_counts.items()}
        types = {ch.topic: summary.schemas[ch.schema_id].name for ch in summary.channels.values()}
        ends = sum(
            1 for _, _, _, m in mcap.iter_decoded_messages(topics=["/swarm/episode"])
            if m.status and m.status[0].message == "end"
        )
        return counts, types, stats.message_start_time, stats.message_end_time, ends


@dataclass
class EpisodeSummary:
    episode: int
    steps: int
    arrivals: list[int | None]
    in_band_fraction: float | None
    rewards: list[float]
    routes: list[list[tuple[float, float]]] = field(default_factory=list, repr=False)

    def row(self) -> dict[str, Any]:
        return {"episode": self.episode, "steps": self.steps, "arrivals": self.arrivals,
                "in_band_fraction": self.in_band_fraction, "rewards": self.rewards}


def _in_band(points: list[tuple[float, float]], lo: float, hi: float) -> bool:
    if len(points) < 2:
        return False
    for i, (x, y) in enumerate(points):
        d = min(math.hypot(x - a, y - b) for j, (a, b) in enumerate(points) if j != i)
        if not lo <= d <= hi:
            return False
    return True


def episodes(path: Path) -> tuple[list[EpisodeSummary], list[str]]:
    """Per episode: steps, each agent's arrival, in-band fraction, total reward per agent."""
    reader = BagReader(path)
    poses: dict[int, list[tuple[float, float]]] = {}
    rewards: dict[tuple[int, int], float] = defaultdict(float)
    ends: list[tuple[int, dict[str, str]]] = []
    starts: dict[int, int] = {}
    n_guess = int(reader.custom.get("swarm_nf.agents", "64"))
    wanted = {"/swarm/poses", "/swarm/episode", *(f"/agent_{i}/reward" for i in range(n_guess))}
    for msg, content in decoded(reader, only=wanted):
        if content is None:
            continue
        if msg.topic == "/swarm/poses":
            poses[_stamp(content)] = [(p.position.x, p.position.y) for p in content.poses]
        elif msg.topic.endswith("/reward"):
            agent = int(msg.topic.split("/")[1].split("_")[1])
            rewards[(int(content.vector.z), agent)] += content.vector.x
        elif msg.topic == "/swarm/episode" and content.status:
            st = content.status[0]
            values = {kv.key: kv.value for kv in st.values}
            if st.message == "start":
                starts[int(values["episode"])] = _stamp(content)
            elif st.message == "end":
                ends.append((_stamp(content), values))
    meta_custom = {**reader.custom, **((reader.metadata or {}).get("custom_data") or {})}
    n = int(meta_custom.get("swarm_nf.agents", 0)) or max((len(p) for p in poses.values()), default=0)
    lo = float(meta_custom.get("swarm_nf.min_dis", 1.5))
    hi = float(meta_custom.get("swarm_nf.max_dis", 3.0))
    out = []
    for end_ns, values in ends:
        ep = int(values["episode"])
        steps = int(values["steps"])
        arrivals = [int(a) if a else None for a in values.get("arrivals", "").split(",")][:n]
        arrivals += [None] * (n - len(arrivals))
        begin = starts.get(ep)
        stamps = sorted(s for s in poses if begin is not None and begin <= s <= end_ns)
        together = in_band = 0
        for k, s in enumerate(stamps[1:], start=1):
            travelling = [i for i in range(n) if (a := arrivals[i]) is None or a >= k]
            if len(travelling) > 1:
                together += 1
                in_band += _in_band([poses[s][i] for i in travelling], lo, hi)
        routes = [[poses[s][i] for s in stamps if i < len(poses[s])] for i in range(n)]
        out.append(EpisodeSummary(
            ep, steps, arrivals, round(in_band / together, 4) if together else None,
            [round(rewards[(ep, i)], 6) for i in range(n)], routes,
        ))
    return out, reader.damage


def episodes_text(rows: list[EpisodeSummary], fmt: str) -> str:
    if fmt == "json":
        return json.dumps([r.row() for r in rows], indent=1)
    if fmt == "csv":
        buf = io.StringIO()
        w = csv.writer(buf)
        w.writerow(["episode", "steps", "arrivals", "in_band_fraction", "rewards"])
        for r in rows:
            w.writerow([r.episode, r.steps, " ".join("" if a is None else str(a) for a in r.arrivals),
                        "" if r.in_band_fraction is None else r.in_band_fraction,
                        " ".join(str(x) for x in r.rewards)])
        return buf.getvalue().rstrip("\n")
    lines = [f"{'episode':>7} {'steps':>6} {'in band':>8}  arrivals / rewards"]
    for r in rows:
        band = "-" if r.in_band_fraction is None else f"{r.in_band_fraction:.3f}"
        lines.append(f"{r.episode:>7} {r.steps:>6} {band:>8}  {r.arrivals} / {r.rewards}")
    return "\n".join(lines)


def export(path: Path, topic: str) -> tuple[str, list[str]]:
    """One topic as CSV: log time, stamp, and the message's flattened fields."""
    reader = BagReader(path)
    buf = io.StringIO()
    w = csv.writer(buf)
    header_written = False
    for msg, content in decoded(reader):
        if msg.topic != topic:
            continue
        flat = _flatten(content)
        if not header_written:
            w.writerow(["log_time_ns", *flat])
            header_written = True
        w.writerow([msg.log_time, *flat.values()])
    if not header_written:
        reader.damage.append(f"{path}: no messages on topic {topic}")
    return buf.getvalue().rstrip("\n"), reader.damage


def _flatten(obj: Any, prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    slots = getattr(obj, "__slots__", None) or [k for k in vars(obj) if not k.startswith("_")]
    for name in slots:
        value = getattr(obj, name)
        key = f"{prefix}{name}"
        if isinstance(value, (int, float, str, bool)):
            out[key] = value
        elif isinstance(value, list):
            if value and not isinstance(value[0], (int, float, str, bool)):
                for i, item in enumerate(value):
                    out.update(_flatten(item, f"{key}.{i}."))
            else:
                out[key] = " ".join(str(v) for v in value)
        else:
            out.update(_flatten(value, f"{key}."))
    return out


def recover_command(broken: Path, out: Path) -> str:
    folder, count = recover(broken, out)
    return f"recovered {count} messages into {folder}"
