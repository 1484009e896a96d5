"""Every `swarm-nf bag` command on real bags damaged in many ways: no traceback, no hang (a
deadline per call), exit 0 or 2 with at most one ERROR line, and what still reads is reported.

The bags are one short in-process run (all ten topics, zstd chunks) and a copy of it written by
the project's own writer without compression, so that flipped bytes and wrong lengths also land
inside messages. The mutations are a fixed, seeded set: truncations, flipped bytes, wrong record
lengths, junk messages on the run's topics, odd metadata.yaml files. The counts they are checked
against are read from the intact files with the ``mcap`` library, not with the bag tools."""

from __future__ import annotations

import contextlib
import io
import json
import os
import random
import re
import signal
import struct
import subprocess
import sys
import warnings
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import pytest
from mcap.data_stream import ReadDataStream
from mcap.reader import make_reader
from mcap.records import Chunk, Message
from mcap.stream_reader import breakup_chunk
from mcap_ros2.decoder import DecoderFactory
from rclpy.serialization import serialize_message

from swarm_nf_ros.bag.reader import BagReader, decoded
from swarm_nf_ros.bag.writer import BagWriter
from swarm_nf_ros.cli import main
from swarm_nf_ros.ros import convert
from swarm_nf_ros.ros.events import EventKind
from swarm_nf_ros.ros.names import EPISODE, MARKERS, POSES, Status
from swarm_nf_ros.ros.testing import running_system

DEADLINE_S = 60.0
"""Per command; a small bag takes well under a second."""
SEED = 33
ACTION, DIAGNOSTICS, REWARD = "/agent_0/action", "/agent_0/diagnostics", "/agent_0/reward"


@dataclass(frozen=True)
class Chunked:
    start: int
    end: int
    """Offset after the chunk record."""
    counts: Counter[str]
    ended: tuple[int, ...]
    """The episodes whose end event is in this chunk."""


@dataclass(frozen=True)
class Original:
    folder: Path
    data: bytes
    meta: str
    counts: Counter[str]
    chunks: tuple[Chunked, ...]
    records: tuple[tuple[int, int, int], ...]
    """(offset, opcode, length) of every record before the summary."""
    rows: tuple[dict[str, object], ...]
    """``bag episodes --json`` of the intact bag."""


class _Hang(BaseException):
    """A command over its deadline (a BaseException, so no ``except Exception`` swallows it)."""


def _cli(*argv: str | Path) -> tuple[int, str, str]:
    """Run ``swarm-nf`` in this process: (exit code, stdout, the ERROR line or "")."""
    args = [str(a) for a in argv]

    def _alarm(_signum: int, _frame: object) -> None:
        raise _Hang(f"swarm-nf {' '.join(args)}: still running after {DEADLINE_S} s")

    out, err = io.StringIO(), io.StringIO()
    previous = signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, DEADLINE_S)
    try:
        with (warnings.catch_warnings(record=True) as caught,
              contextlib.redirect_stdout(out), contextlib.redirect_stderr(err)):
            warnings.simplefilter("always")
            code = main(args)
    except Exception as exc:
        raise AssertionError(f"swarm-nf {' '.join(args)}: {type(exc).__name__}: {exc}") from exc
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
    lines = err.getvalue().splitlines()
    where = f"swarm-nf {' '.join(args)}"
    assert code in (0, 2), (where, code, lines)
    assert not caught, (where, [str(w.message) for w in caught])
    if code == 0:
        assert lines == [], (where, lines)
        return code, out.getvalue(), ""
    assert len(lines) == 1 and lines[0].startswith("ERROR: "), (where, lines)
    return code, out.getvalue(), lines[0]


def _every_command(bag: Path, work: Path, topic: str, plot: bool = False) -> dict[str, tuple]:
    """Each bag command once on ``bag`` (export as CSV for some topics, JSON for others)."""
    fmt = "--csv" if len(topic) % 2 else "--json"
    out = {
        "info": _cli("bag", "info", bag),
        "episodes": _cli("bag", "episodes", bag, "--json"),
        "export": _cli("bag", "export", bag, "--topic", topic, fmt),
        "recover": _cli("bag", "recover", bag, work / f"{bag.name}-recovered"),
    }
    if plot:
        out["plot"] = _cli("bag", "plot", bag, "--out", work / f"{bag.name}-png",
                           "--episodes", "1")
    return out


def _info_counts(text: str) -> Counter[str]:
    return Counter({m[1]: int(m[2]) for m in re.finditer(
        r"Topic: (\S+) \| Type: \S+ \| Count: (\d+)", text)})


def _rows(text: str) -> list[dict[str, object]]:
    return json.loads(text) if text.strip() else []


def _decoded_counts(bag: Path) -> tuple[Counter[str], Counter[str]]:
    """(messages that decode, messages skipped) per topic, through the reader's API."""
    reader = BagReader(bag)
    counts = Counter(msg.topic for msg, _ in decoded(reader))
    return counts, Counter(reader.skipped)


def _describe(folder: Path) -> Original:
    """What the intact bag holds, read with the ``mcap`` library."""
    mcap_path = next(folder.glob("*.mcap"))
    data = mcap_path.read_bytes()
    factory = DecoderFactory()
    chunks = []
    with open(mcap_path, "rb") as fh:
        summary = make_reader(fh).get_summary()
        assert summary is not None
        decoders = {i: factory.decoder_for("cdr", s) for i, s in summary.schemas.items()}
        for index in summary.chunk_indexes:
            fh.seek(index.chunk_start_offset + 9)
            records = breakup_chunk(Chunk.read(ReadDataStream(fh)))
            counts: Counter[str] = Counter()
            ended = []
            for record in records:
                if not isinstance(record, Message):
                    continue
                channel = summary.channels[record.channel_id]
                counts[channel.topic] += 1
                if channel.topic == EPISODE:
                    status = decoders[channel.schema_id](record.data).status[0]
                    if status.message == EventKind.END:
                        ended.append(int({kv.key: kv.value for kv in status.values}["episode"]))
            chunks.append(Chunked(index.chunk_start_offset,
                                  index.chunk_start_offset + index.chunk_length, counts,
                                  tuple(ended)))
    records = []
    pos = 8
    while True:
        opcode, length = struct.unpack_from("<BQ", data, pos)
        records.append((pos, opcode, length))
        if opcode == 0x0F:  # Data End
            break
        pos += 9 + length
    total: Counter[str] = Counter()
    for c in chunks:
        total.update(c.counts)
    code, text, err = _cli("bag", "episodes", folder, "--json")
    assert code == 0 and not err, err
    return Original(folder, data, (folder / "metadata.yaml").read_text(), total, tuple(chunks),
                    tuple(records), tuple(_rows(text)))


def _copy(source: Path, root: Path, name: str, compression: str,
          junk: dict[int, list[tuple[str, bytes]]] | None = None) -> Path:
    """``source`` written again by the project's writer; ``junk``: after message k, these."""
    reader = BagReader(source)
    with BagWriter(root, name, custom_data=reader.description.custom_data(),
                   compression=compression) as w:
        for topic, (type_name, qos) in reader.topics().items():
            w.add_topic(topic, type_name, qos)
        for k, msg in enumerate(reader.messages()):
            w.write(msg.topic, msg.data, msg.log_time)
            for topic, data in (junk or {}).get(k, []):
                w.write(topic, data, msg.log_time)
    return root / name


@pytest.fixture(scope="module")
def bags(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Original]:
    root = tmp_path_factory.mktemp("fuzz")
    with running_system("paper-b-swarm", episodes=3, overrides=["world.max_steps=40"],
                        bag_root=root, bag_name="run") as system:
        result = system.wait_finished(timeout_s=120)
    assert result.error is None and result.bag is not None
    plain = _copy(result.bag, root, "plain", "none")
    out = {"zstd": _describe(result.bag), "none": _describe(plain)}
    assert len(out["zstd"].chunks) >= 2 and len(out["none"].chunks) >= 4
    assert out["zstd"].counts == out["none"].counts
    assert [r["steps"] for r in out["zstd"].rows] == [e.steps for e in result.episodes]
    assert out["none"].rows == out["zstd"].rows
    return out


_ORIGINAL = object()


def _damaged(original: Original, work: Path, name: str, data: bytes,
             meta: object = _ORIGINAL) -> Path:
    """A bag folder holding ``data`` as its .mcap and ``meta`` (default: the original's) as
    its metadata.yaml (None: none)."""
    folder = work / name
    folder.mkdir()
    (folder / f"{name}_0.mcap").write_bytes(data)
    meta = original.meta if meta is _ORIGINAL else meta
    if isinstance(meta, str):
        (folder / "metadata.yaml").write_text(meta)
    elif isinstance(meta, bytes):
        (folder / "metadata.yaml").write_bytes(meta)
    return folder


def _same_episodes(rows: list[dict[str, object]], original: Original) -> None:
    """Steps, arrivals and rewards as in the intact bag (the in-band fraction needs the band
    from the description, which some damage removes)."""
    def key(r: dict[str, object]) -> tuple[object, ...]:
        return r["episode"], r["steps"], r["arrivals"], r["rewards"]
    assert [key(r) for r in rows] == [key(r) for r in original.rows]


def _topics(original: Original) -> list[str]:
    return sorted(original.counts)


def test_truncated_bags_report_every_whole_chunk_before_the_cut(bags, tmp_path):
    rng = random.Random(SEED)
    plotted = False
    for kind, original in bags.items():
        size = len(original.data)
        cuts = {9, 17, 40, size - 1, size - 40}
        for c in original.chunks:
            cuts |= {c.end - 1, c.end}
        cuts |= {rng.randrange(8, size) for _ in range(3)}
        for n, cut in enumerate(sorted(cuts)):
            bag = _damaged(original, tmp_path, f"cut-{kind}-{n}", original.data[:cut], None)
            plot = not plotted and cut > size // 2
            plotted |= plot
            topic = _topics(original)[n % len(original.counts)]
            results = _every_command(bag, tmp_path, topic, plot)
            case = f"{kind} bag cut at byte {cut} of {size}"
            assert all(r[0] == 2 for name, r in results.items() if name != "recover"), case
            whole = [c for c in original.chunks if c.end <= cut]
            expected: Counter[str] = Counter()
            for c in whole:
                expected.update(c.counts)
            if cut >= 17:
                got = _info_counts(results["info"][1])
                assert all(got[t] >= n for t, n in expected.items()), (case, got, expected)
                rows = {r["episode"]: r for r in _rows(results["episodes"][1])}
                for e in (e for c in whole for e in c.ended):
                    assert rows[e]["steps"] == original.rows[e - 1]["steps"], case
            if whole:
                assert results["recover"][0] == 0, (case, results["recover"])
    assert plotted


def _flips(original: Original, rng: random.Random) -> list[int]:
    size = len(original.data)
    offsets = {rng.randrange(size) for _ in range(5)}
    for c in original.chunks[:3]:
        offsets.add(c.start + rng.randrange(9 + 44))  # its head: lengths, CRC, compression
        offsets.add(rng.randrange(c.start + 53, c.end))  # its data
    return sorted(offsets)


def test_flipped_bytes_cost_at_most_the_chunk_they_are_in(bags, tmp_path):
    rng = random.Random(SEED + 1)
    plots = 0
    for kind, original in bags.items():
        data_end = original.records[-1][0] + 9 + 4
        for n, offset in enumerate(_flips(original, rng)):
            data = bytearray(original.data)
            data[offset] ^= rng.randrange(1, 256)
            bag = _damaged(original, tmp_path, f"flip-{kind}-{n}", bytes(data))
            topic = _topics(original)[n % len(original.counts)]
            plot = plots < 1 and n % 5 == 1
            plots += plot
            results = _every_command(bag, tmp_path, topic, plot)
            case = f"{kind} bag, byte {offset} flipped"
            if offset < data_end:  # the data section: its CRCs see it
                assert results["episodes"][0] == 2, (case, results["episodes"])
            else:  # the summary, the footer, the closing magic
                assert results["info"][0] == 2, (case, results["info"])
            inside = [c for c in original.chunks if c.start <= offset < c.end]
            if inside:
                counts, _ = _decoded_counts(bag)
                for t, total in original.counts.items():
                    assert counts[t] >= total - inside[0].counts[t], (case, t, counts)
    assert plots == 1


def test_wrong_record_lengths_lose_at_most_the_record(bags, tmp_path):
    """A chunk's wrong length is read past by its own fields; a wrong schema, channel or
    metadata length costs that record (its topic's messages are counted as skipped); a wrong
    message length inside a chunk costs the rest of that chunk."""
    rng = random.Random(SEED + 2)
    for kind, original in bags.items():
        size = len(original.data)
        targets: dict[str, tuple[int, int]] = {}
        for offset, opcode, length in original.records:
            name = {3: "schema", 4: "channel", 6: "chunk", 7: "message index", 12: "metadata",
                    15: "data end"}.get(opcode)
            if name and (name not in targets or (name == "chunk" and rng.random() < 0.3)):
                targets[name] = (offset, length)
        if kind == "none":  # the first message inside the first (uncompressed) chunk
            first = original.chunks[0].start
            name_length = struct.unpack_from("<I", original.data, first + 9 + 28)[0]
            records_at = first + 9 + 28 + 4 + name_length + 8
            targets["message in a chunk"] = (records_at, struct.unpack_from(
                "<Q", original.data, records_at + 1)[0])
        for n, (name, (offset, length)) in enumerate(sorted(targets.items())):
            for wrong in (length + 1 if n % 2 else max(0, length - 3), (2**63 + 5, size)[n % 2]):
                data = bytearray(original.data)
                struct.pack_into("<Q", data, offset + 1, wrong)
                bag = _damaged(original, tmp_path, f"len-{kind}-{n}-{wrong}", bytes(data))
                results = _every_command(bag, tmp_path, _topics(original)[n])
                case = f"{kind} bag, {name} at byte {offset}: length {wrong} for {length}"
                assert results["episodes"][0] == 2, (case, results["episodes"])
                counts, skipped = _decoded_counts(bag)
                if name in ("chunk", "message index", "data end"):
                    assert counts == original.counts, (case, counts)
                    _same_episodes(_rows(results["episodes"][1]), original)
                elif name == "message in a chunk":
                    for t, total in original.counts.items():
                        assert counts[t] >= total - original.chunks[0].counts[t], case
                else:
                    assert sum(counts.values()) + sum(skipped.values()) == sum(
                        original.counts.values()), (case, counts, skipped)


def _status_array(name: str, message: str, values: dict[str, str]) -> bytes:
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

    msg = DiagnosticArray()
    msg.status = [DiagnosticStatus(name=name, message=message,
                                   values=[KeyValue(key=k, value=v) for k, v in values.items()])]
    return bytes(serialize_message(msg))


def _wrong_but_well_formed() -> list[tuple[str, bytes]]:
    """Messages that decode, but not as what their topic carries in a run."""
    from geometry_msgs.msg import Vector3Stamped
    from visualization_msgs.msg import Marker, MarkerArray

    reward = Vector3Stamped()
    reward.vector.z = float("nan")  # the episode number
    markers = MarkerArray(markers=[Marker(ns="agents")])
    markers.markers[0].color.a = 5.0
    return [
        (POSES, bytes(serialize_message(convert.poses_msg(5, [(1.0, 1.0)] * 3)))),  # 3 of 2
        (POSES, bytes(serialize_message(convert.poses_msg(6, [(float("nan"), 1.0), (2.0, 2.0)])))),
        (REWARD, bytes(serialize_message(reward))),
        (EPISODE, _status_array("episode", "no-such-event", {})),
        (DIAGNOSTICS, _status_array("agent_0/learner", "", {"rules": "3"})),
        (MARKERS, bytes(serialize_message(markers))),
    ]


def _not_cdr(samples: dict[str, bytes]) -> list[tuple[str, bytes]]:
    """Per topic: nothing, a few bytes, half a real message, a string that is not UTF-8."""
    out: list[tuple[str, bytes]] = []
    for topic, data in sorted(samples.items()):
        out += [(topic, b""), (topic, b"\x00\x01\x00\x00\xff\xff\xff"),
                (topic, data[:len(data) // 2])]
        for name in (b"agent_0", b"world"):
            if name in data:
                out.append((topic, data.replace(name, b"\xff" + name[1:])))
    return out


@pytest.fixture(scope="module")
def junk_bag(bags, tmp_path_factory) -> tuple[Path, Counter[str], Counter[str]]:
    """The run's bag with junk among its messages: (bag, junk per topic that is not CDR of
    the topic's type, junk per topic that is well-formed but wrong)."""
    original = bags["zstd"]
    reader = BagReader(original.folder)
    samples: dict[str, bytes] = {}
    schemas = {}
    for msg in reader.messages():
        samples.setdefault(msg.topic, msg.data)
        schemas[msg.topic] = msg.schema
    factory = DecoderFactory()
    not_cdr = _not_cdr(samples)
    for topic, data in not_cdr:  # the mcap library's decoder agrees that none of it decodes
        with pytest.raises(Exception):
            factory.decoder_for("cdr", schemas[topic])(data)
    wrong = _wrong_but_well_formed()
    rng = random.Random(SEED + 3)
    total = sum(original.counts.values())
    junk: dict[int, list[tuple[str, bytes]]] = {}
    for item in [*not_cdr, *wrong]:
        junk.setdefault(rng.randrange(total), []).append(item)
    bag = _copy(original.folder, tmp_path_factory.mktemp("junk"), "junk", "zstd", junk)
    return bag, Counter(t for t, _ in not_cdr), Counter(t for t, _ in wrong)


def _skip_line(bag: Path, counts: Counter[str]) -> str:
    per_topic = ", ".join(f"{t}: {n}" for t, n in sorted(counts.items()))
    return (f"ERROR: {bag}: skipped {sum(counts.values())} message(s) that do not decode: "
            f"{per_topic}")


def test_junk_messages_are_skipped_counted_per_topic_and_the_rest_reported(
    bags, junk_bag, tmp_path
):
    original = bags["zstd"]
    bag, not_cdr, wrong = junk_bag

    def of(counts: Counter[str], keep: object) -> Counter[str]:
        return Counter({t: n for t, n in counts.items() if keep(t)})

    episode_topics = {POSES, EPISODE, REWARD, "/agent_1/reward"}
    code, text, err = _cli("bag", "episodes", bag, "--json")
    assert code == 2 and _rows(text) == list(original.rows)
    assert err == _skip_line(bag, of(not_cdr + wrong, lambda t: t in episode_topics))
    code, text, err = _cli("bag", "info", bag)
    assert code == 2 and err == _skip_line(bag, of(not_cdr + wrong, lambda t: t == EPISODE))
    assert _info_counts(text) == original.counts + not_cdr + wrong
    for topic in (ACTION, POSES, MARKERS, "/clock"):
        code, text, err = _cli("bag", "export", bag, "--topic", topic, "--json")
        assert code == 2 and err == _skip_line(bag, of(not_cdr, lambda t: t == topic))
        assert len(text.splitlines()) == original.counts[topic] + wrong[topic]
    code, text, err = _cli("bag", "plot", bag, "--out", tmp_path / "png")
    plotted = episode_topics | {MARKERS, DIAGNOSTICS, "/agent_1/diagnostics"}
    assert code == 2 and err == _skip_line(bag, of(not_cdr + wrong, lambda t: t in plotted))
    assert {p.name for p in (tmp_path / "png").iterdir()} >= {
        "learning_curve.png", "routes_ep1.png", "routes_ep3.png", "markers_ep1.png",
        "fuzzy_growth.png", "distance.png"}
    code, text, err = _cli("bag", "recover", bag, tmp_path / "copy")
    assert code == 0 and text.startswith(  # the bag is evidence: the junk is copied too
        f"recovered {sum((original.counts + not_cdr + wrong).values())} messages")


def test_the_console_script_prints_one_line_for_a_bag_with_junk(junk_bag):
    bag, _, _ = junk_bag
    proc = subprocess.run([sys.executable, "-m", "swarm_nf_ros.cli", "bag", "episodes", str(bag)],
                          capture_output=True, text=True, timeout=DEADLINE_S)
    assert proc.returncode == 2 and proc.stdout.startswith("episode")
    (line,) = proc.stderr.splitlines()
    assert line.startswith(f"ERROR: {bag}: skipped ")


def _with_custom(meta: str, **values: object) -> str:
    import yaml

    doc = yaml.safe_load(meta)
    info = doc["rosbag2_bagfile_information"]
    for key, value in values.items():
        if value is None:
            info.pop(key, None)
        else:
            info[key] = value
    return yaml.safe_dump(doc)


def _custom(meta: str, key: str, value: object) -> str:
    import yaml

    doc = yaml.safe_load(meta)
    doc["rosbag2_bagfile_information"]["custom_data"][key] = value
    return yaml.safe_dump(doc)


ODD_METADATA = {
    # name: (how to make metadata.yaml from the original's text, damaged?)
    "custom_data a list": (lambda m: _with_custom(m, custom_data=[1, 2]), True),
    "custom_data a string": (lambda m: _with_custom(m, custom_data="x"), True),
    "custom_data missing": (lambda m: _with_custom(m, custom_data=None), False),
    "info a list": (lambda m: "rosbag2_bagfile_information: [1, 2]\n", True),
    "no rosbag2 key": (lambda m: "version: 9\n", True),
    "a scalar": (lambda m: "42\n", True),
    "empty": (lambda m: "", True),
    "storage id a list": (lambda m: _with_custom(m, storage_identifier=[1]), False),
    "a value a list": (lambda m: _custom(m, "swarm_nf.agents", [2]), True),
    "a number unquoted": (lambda m: _custom(m, "swarm_nf.agents", 2), False),
    "agents negative": (lambda m: _custom(m, "swarm_nf.agents", "-3"), True),
    "min_dis nan": (lambda m: _custom(m, "swarm_nf.min_dis", "nan"), True),
    "world a list": (lambda m: _custom(m, "swarm_nf.world", "[1]"), True),
    "world a wrong width": (lambda m: _custom(m, "swarm_nf.world", '{"width": "x"}'), True),
    "world nested JSON": (lambda m: _custom(m, "swarm_nf.world", "[" * 50_000), True),
    "lost messages not counts": (
        lambda m: _custom(m, "swarm_nf.lost_messages", '{"/clock": "x"}'), True),
    "nested flow": (lambda m: "[" * 100_000 + "]" * 100_000, True),
    "nested blocks": (lambda m: "".join(f"{'  ' * i}a:\n" for i in range(3000)), True),
    "an alias of itself": (lambda m: "rosbag2_bagfile_information: &a\n  custom_data: *a\n",
                           True),
    "binary junk": (lambda m: random.Random(SEED).randbytes(4096), True),
    "control characters": (lambda m: "a: \x01\x02\x03\n", True),
    "too large": (lambda m: "# " + "x" * (5 * 2**20) + "\n" + m, True),
    "missing": (lambda m: None, True),
}


@pytest.mark.parametrize("variant", list(ODD_METADATA))
def test_odd_metadata_is_one_line_and_the_messages_are_still_read(bags, tmp_path, variant):
    original = bags["zstd"]
    make, damaged = ODD_METADATA[variant]
    bag = _damaged(original, tmp_path, "odd", original.data, make(original.meta))
    results = _every_command(bag, tmp_path, POSES, plot=variant == "world a wrong width")
    for name, (code, _, err) in results.items():
        if name != "recover":
            assert code == (2 if damaged else 0), (name, err)
            assert not damaged or "metadata.yaml" in err or "custom data" in err, (name, err)
    assert results["recover"][0] == 0
    _same_episodes(_rows(results["episodes"][1]), original)
    assert _info_counts(results["info"][1]) == original.counts


def test_export_into_a_closed_pipe_ends_quietly(bags):
    """``swarm-nf bag export ... | head``: the reader goes away; not an error (exit 0, nothing
    on stderr), as for Unix tools."""
    bag = bags["zstd"].folder
    proc = subprocess.Popen(
        [sys.executable, "-m", "swarm_nf_ros.cli", "bag", "export", str(bag), "--topic", MARKERS,
         "--json"], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert proc.stdout is not None and proc.stderr is not None
    proc.stdout.close()  # before it writes: its first write meets a closed pipe
    err = proc.stderr.read()
    assert proc.wait(timeout=DEADLINE_S) == 0 and err == b""
    cli = subprocess.Popen(
        [sys.executable, "-m", "swarm_nf_ros.cli", "bag", "export", str(bag), "--topic", MARKERS,
         "--json"], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    head = subprocess.run(["head", "-c", "10"], stdin=cli.stdout, capture_output=True,
                          timeout=DEADLINE_S)
    assert cli.stdout is not None and cli.stderr is not None
    cli.stdout.close()
    err = cli.stderr.read()
    assert cli.wait(timeout=DEADLINE_S) == 0 and err == b"" and len(head.stdout) == 10
