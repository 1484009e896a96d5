"""``swarm-nf bag ...``: what a researcher asks of a recorded run, answered from the bag alone."""

from __future__ import annotations

import csv
import io
import json
import math
import time
import zlib
from collections import Counter, defaultdict
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from swarm_nf_ros.bag.mcap_file import MAGIC
from swarm_nf_ros.bag.reader import (
    DAMAGE,
    NO_CHANNEL,
    BagReader,
    Decoder,
    RawMessage,
    decoded,
    recover,
)
from swarm_nf_ros.ros.events import (
    EpisodeEnded,
    EpisodeRecord,
    EpisodeStarted,
    decode_event,
)
from swarm_nf_ros.ros.names import EPISODE, POSES, agent_topic

__all__ = [
    "NOT_THIS_MESSAGE", "EpisodeSummary", "episode_summaries", "episodes", "episodes_text",
    "export", "info", "recover_command",
]

ExportFormat = Literal["csv", "json"]


def _stamp(msg: Any) -> int:
    return int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)


def _when(ns: int) -> str:
    try:
        day = time.strftime("%b %d %Y %H:%M:%S", time.localtime(ns / 1e9))
    except (OverflowError, OSError, ValueError):  # a log time no calendar holds
        return "?"
    return f"{day}.{ns % 10**9 // 10**6:03d}"


NOT_THIS_MESSAGE: tuple[type[Exception], ...] = (
    AttributeError, TypeError, ValueError, OverflowError, KeyError, IndexError)
"""What reading a decoded message raises when it is not what its topic carries (another type,
a value out of range, an event that is none: :class:`EventError` is a ValueError): such a
message is skipped as one that does not decode."""


def _is_end(content: Any) -> bool:
    """The episode event is an episode's end; :data:`NOT_THIS_MESSAGE` if it is no event."""
    return isinstance(_event(content), EpisodeEnded)


def info(path: Path) -> tuple[str, list[str]]:
    """The fields ``ros2 bag info`` prints, plus scenario, agents and episodes; and what was
    wrong. It decodes the episode events only: the counts come from the index, or from the
    records on disk where the index does not hold."""
    reader = BagReader(path)
    counts: dict[str, int] = defaultdict(int)
    types: dict[str, str] = {}
    first = last = None
    ends = 0
    indexed = _from_summary(reader) if not reader.damage else None
    if indexed is not None:
        counts, types, first, last, ends = indexed
    else:  # no usable index: walk every record that is on disk
        decode = Decoder()
        for msg in reader.messages():
            counts[msg.topic] += 1
            types[msg.topic] = msg.type
            first = msg.log_time if first is None else min(first, msg.log_time)
            last = msg.log_time if last is None else max(last, msg.log_time)
            if msg.topic == EPISODE:
                try:
                    ends += _is_end(decode(msg))
                except NOT_THIS_MESSAGE:  # a ValueError where it does not decode
                    reader.skip(msg)
        if NO_CHANNEL in reader.skipped:  # on disk, though of no channel
            counts[NO_CHANNEL] = reader.skipped[NO_CHANNEL]
    for topic, (type_name, _qos) in reader.topics().items():
        types.setdefault(topic, type_name)
    run = reader.description
    start, end = first or 0, last or 0
    lines = [
        f"Files:             {reader.mcap_path.name}",
        f"Bag size:          {reader.size / 1024:.1f} KiB",
        f"Storage id:        {reader.meta_text('storage_identifier', 'mcap')}",
        f"Compression:       {_compression(reader)}",
        f"ROS Distro:        {reader.meta_text('ros_distro', 'unknown')}",
        f"Duration:          {(end - start) / 1e9:.3f}s",
        f"Start:             {_when(start)} ({start / 1e9:.9f})",
        f"End:               {_when(end)} ({end / 1e9:.9f})",
        f"Messages:          {sum(counts.values())}",
        "Topic information:",
    ]
    for topic in sorted(types):
        lines.append(f"  Topic: {topic} | Type: {types[topic]} | Count: {counts.get(topic, 0)} | "
                     f"Serialization Format: cdr")
    planned = "?" if run.episodes is None else run.episodes
    lines += [
        f"Scenario:          {run.scenario or 'unknown'}",
        f"Agents:            {'unknown' if run.agents is None else run.agents}",
        f"Episodes:          {ends} recorded (of {planned} planned)",
    ]
    lost = run.lost_messages
    if lost:
        per_topic = ", ".join(f"{n} on {t}" for t, n in sorted(lost.items()))
        lines.append(f"Lost messages:     {sum(lost.values())} ({per_topic}): the recorder fell "
                     "behind and DDS no longer held them")
    if run.foreign_lost:
        per_topic = ", ".join(f"{n} on {t}" for t, n in sorted(run.foreign_lost.items()))
        lines.append(f"Foreign lost:      {sum(run.foreign_lost.values())} ({per_topic}): a "
                     "foreign publisher's, not the world's (its record is all in the bag)")
    return "\n".join(lines), reader.problems()


def _compression(reader: BagReader) -> str:
    """The chunks' compression and how much it saves, e.g. ``zstd (chunks: 9.1 MiB of
    messages in 1.2 MiB, 7.6x)``; from the summary's chunk indexes, or, in a file without
    them, from the chunks on disk."""
    summary = _summary(reader) if not reader.damage else None
    if summary is not None:
        chunks = [(c.compression, c.compressed_size, c.uncompressed_size)
                  for c in summary.chunk_indexes]
    else:
        chunks = [(c.compression, c.compressed_size, c.uncompressed_size)
                  for c in reader.chunks()]
    if not chunks:
        return "none (no chunks)"
    names = sorted({c[0] or "none" for c in chunks})
    packed, raw = sum(c[1] for c in chunks), sum(c[2] for c in chunks)
    ratio = f", {raw / packed:.1f}x" if packed else ""
    return f"{'+'.join(names)} (chunks: {_size(raw)} of messages in {_size(packed)}{ratio})"


def _size(n: int) -> str:
    return f"{n / 2**20:.1f} MiB" if n >= 2**20 else f"{n / 1024:.1f} KiB"


_FOOTER = 1 + 8 + 8 + 8 + 4
"""A footer record: opcode, length, summary start, summary offset start, summary CRC."""


def _summary(reader: BagReader) -> Any:
    """The summary section of a closed file whose summary CRC holds (``mcap.summary.Summary``),
    else None."""
    from mcap.reader import SeekingReader

    if not reader.intact:
        return None
    try:
        with open(reader.mcap_path, "rb") as fh:
            fh.seek(reader.size - len(MAGIC) - _FOOTER)
            footer = fh.read(_FOOTER)
            summary_start = int.from_bytes(footer[9:17], "little")
            crc = int.from_bytes(footer[-4:], "little")
            end = reader.size - len(MAGIC) - 4  # the CRC covers the footer up to itself
            if footer[0] != 0x02 or not 0 <= summary_start < end:
                reader.note(f"{reader.mcap_path}: its footer does not read (summary not used)")
                return None
            if summary_start == 0:  # a file written without a summary
                return None
            fh.seek(summary_start)
            if crc and zlib.crc32(fh.read(end - summary_start)) != crc:
                reader.note(f"{reader.mcap_path}: its summary fails its CRC (not used)")
                return None
            fh.seek(0)
            return SeekingReader(fh, record_size_limit=reader.size).get_summary()
    except DAMAGE:
        return None


def _from_summary(
    reader: BagReader,
) -> tuple[dict[str, int], dict[str, str], int, int, int] | None:
    """Counts and times from an intact file's summary; the episode count from its index."""
    from mcap.reader import SeekingReader

    summary = _summary(reader)
    if summary is None or summary.statistics is None:
        return None
    decode = Decoder()
    skipped: list[RawMessage] = []
    ends = 0
    try:
        stats = summary.statistics
        counts = {summary.channels[c].topic: n for c, n in stats.channel_message_counts.items()}
        types = {ch.topic: summary.schemas[ch.schema_id].name
                 for ch in summary.channels.values()}
        with open(reader.mcap_path, "rb") as fh:
            mcap = SeekingReader(fh, record_size_limit=reader.size)
            for k, (schema, channel, message) in enumerate(mcap.iter_messages(topics=[EPISODE])):
                if schema is None:
                    return None
                msg = RawMessage(channel.topic, schema.name, message.log_time, message.data,
                                 schema, k)
                try:
                    ends += _is_end(decode(msg))
                except NOT_THIS_MESSAGE:  # a ValueError where it does not decode
                    skipped.append(msg)
    except DAMAGE:  # the index points at chunks that do not read: walk the file instead
        return None
    for msg in skipped:
        reader.skip(msg)
    return counts, types, stats.message_start_time, stats.message_end_time, ends


@dataclass(frozen=True)
class EpisodeSummary(EpisodeRecord):
    """An episode as the world reported it, with what the bag adds."""

    in_band_fraction: float | None = None
    """Of the steps with two or more agents travelling, the fraction after which every
    travelling agent's nearest travelling neighbour was in the run's band [min_dis, max_dis];
    None with fewer than two agents travelling, or when the bag does not record the band."""
    rewards: tuple[float, ...] = ()
    """Total reward per agent."""
    routes: tuple[tuple[tuple[float, float], ...], ...] = field(
        default=(), repr=False, compare=False)
    """Per agent, its position at every recorded step of the episode."""

    def row(self) -> dict[str, Any]:
        return {"episode": self.episode, "steps": self.steps, "arrivals": list(self.arrivals),
                "in_band_fraction": self.in_band_fraction, "rewards": list(self.rewards)}


def _in_band(points: Sequence[tuple[float, float]], lo: float, hi: float) -> bool:
    if len(points) < 2:
        return False
    for i, (x, y) in enumerate(points):
        d = min(math.hypot(x - a, y - b) for j, (a, b) in enumerate(points) if j != i)
        if not lo <= d <= hi:
            return False
    return True


def _is_reward(topic: str) -> bool:
    leaf = agent_topic(topic)
    return leaf is not None and leaf[1] == "reward"


def episodes(path: Path) -> tuple[list[EpisodeSummary], list[str]]:
    """Per episode: steps, each agent's arrival, in-band fraction, total reward per agent; and
    what was wrong with the bag."""
    reader = BagReader(path)
    return episode_summaries(reader), reader.problems()


def episode_summaries(reader: BagReader) -> list[EpisodeSummary]:
    """:func:`episodes` of an open bag; what does not decode is counted in ``reader``."""
    poses: dict[int, tuple[RawMessage, list[tuple[float, float]]]] = {}
    rewards: dict[tuple[int, int], float] = defaultdict(float)
    ends: list[tuple[int, EpisodeRecord]] = []
    starts: dict[int, int] = {}
    for msg, content in decoded(reader, only=lambda t: t in (POSES, EPISODE) or _is_reward(t)):
        if content is None:
            continue
        try:
            if msg.topic == POSES:
                poses[_stamp(content)] = (
                    msg, [(_finite(p.position.x), _finite(p.position.y)) for p in content.poses])
            elif msg.topic == EPISODE:
                event = _event(content)
                if isinstance(event, EpisodeStarted):
                    starts[event.episode] = _stamp(content)
                elif isinstance(event, EpisodeEnded):
                    ends.append((_stamp(content), event.record))
            else:
                leaf = agent_topic(msg.topic)
                assert leaf is not None
                rewards[(int(content.vector.z), leaf[0])] += float(content.vector.x)
        except NOT_THIS_MESSAGE:  # an EventError too
            reader.skip(msg)
    # The agents are those the poses carry; a pose array of another size is not this run's.
    sizes = Counter(len(p) for _, p in poses.values())
    n = sizes.most_common(1)[0][0] if sizes else max(
        (len(r.arrivals) for _, r in ends), default=0)
    for stamp, (msg, points) in list(poses.items()):
        if len(points) != n:
            reader.skip(msg)
            del poses[stamp]
    band = reader.description.band
    out = []
    for end_ns, record in ends:
        ep = record.episode
        arrivals = record.arrivals[:n] + (None,) * (n - len(record.arrivals))
        begin = starts.get(ep)
        stamps = sorted(s for s in poses if begin is not None and begin <= s <= end_ns)
        fraction = None
        if band is not None:
            together = in_band = 0
            for k, s in enumerate(stamps[1:], start=1):
                travelling = [i for i in range(n) if (a := arrivals[i]) is None or a >= k]
                if len(travelling) > 1:
                    together += 1
                    in_band += _in_band([poses[s][1][i] for i in travelling], *band)
            fraction = round(in_band / together, 4) if together else None
        routes = tuple(tuple(poses[s][1][i] for s in stamps) for i in range(n))
        out.append(EpisodeSummary(
            episode=ep, steps=record.steps, capped=record.capped, arrivals=arrivals,
            timeouts=record.timeouts, in_band_fraction=fraction,
            rewards=tuple(round(rewards[(ep, i)], 6) for i in range(n)), routes=routes,
        ))
    return out


def _finite(value: Any) -> float:
    """A coordinate; ValueError for NaN or an infinity (no arena has them)."""
    x = float(value)
    if not math.isfinite(x):
        raise ValueError(f"not a coordinate: {x}")
    return x


def _event(content: Any) -> Any:
    """The episode event a status array carries, or None for an empty one; raises
    :class:`EventError` for one that is not an event."""
    if not content.status:
        return None
    st = content.status[0]
    return decode_event(st.message, {kv.key: kv.value for kv in st.values})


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
        lines.append(f"{r.episode:>7} {r.steps:>6} {band:>8}  {list(r.arrivals)} / "
                     f"{list(r.rewards)}")
    return "\n".join(lines)


def export(path: Path, topic: str, fmt: ExportFormat = "csv") -> tuple[str, list[str]]:
    """One topic, a row per message: its log time and its flattened fields (``header.stamp.sec``,
    ...). ``csv``: a header line, then one line per message; ``json``: one JSON object per
    message and line (JSON Lines)."""
    reader = BagReader(path)
    buf = io.StringIO()
    w = csv.writer(buf)
    rows = 0
    for msg, content in decoded(reader, only={topic}):
        if msg.topic != topic:
            continue
        try:
            flat = _flatten(content)
        except NOT_THIS_MESSAGE:
            reader.skip(msg)
            continue
        if fmt == "json":
            buf.write(json.dumps({"log_time_ns": msg.log_time, **flat}) + "\n")
        else:
            if not rows:
                w.writerow(["log_time_ns", *flat])
            w.writerow([msg.log_time, *flat.values()])
        rows += 1
    problems = reader.problems()
    if not rows:
        problems.append(f"{path}: no messages on topic {topic}")
    return buf.getvalue().rstrip("\n"), problems


def _flatten(obj: Any, prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    slots = getattr(obj, "__slots__", None) or [k for k in vars(obj) if not k.startswith("_")]
    for name in slots:
        value = getattr(obj, name)
        key = f"{prefix}{name}"
        if isinstance(value, (int, float, str, bool)):
            out[key] = value
        elif isinstance(value, (bytes, bytearray)):  # uint8[] fields
            out[key] = " ".join(str(v) for v in value)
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
    folder, count, problems = recover(broken, out)
    left_out = [p for p in problems if "truncated (no end magic)" not in p]
    line = f"recovered {count} messages into {folder}"
    return f"{line} (left out: {'; '.join(left_out)})" if left_out else line
