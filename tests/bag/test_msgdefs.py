"""Schemas written exactly as rosbag2 writes them, and every recorded topic decoded strictly.

rosbag2's algorithm (rosbag2_cpp ``LocalMessageDefinitionSource::get_full_text``) is written a
second time here, in another shape (an explicit stack instead of recursion), and the project's
schema bytes must equal it for every type the project records. A recorded run is then decoded
topic by topic with the strict parser of ``strict_ros2msg``, with rosbags' AnyReader from the
bag's own definitions, with mcap_ros2, and, where node and npm are installed, with Foxglove's own
``@foxglove/rosmsg`` + ``@foxglove/rosmsg2-serialization``.
"""

from __future__ import annotations

import base64
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader

from swarm_nf_ros.bag.msgdefs import SEPARATOR, build_definition, definition_text, dependencies
from swarm_nf_ros.errors import SwarmNfError
from tests.bag.strict_ros2msg import StrictError, decode, parse_schema, plain

RECORDED_TYPES = [
    "rosgraph_msgs/msg/Clock",
    "geometry_msgs/msg/PoseArray",
    "geometry_msgs/msg/Vector3Stamped",
    "geometry_msgs/msg/TwistStamped",
    "diagnostic_msgs/msg/DiagnosticArray",
    "visualization_msgs/msg/MarkerArray",
]


def _rosbag2_full_text(root: str, share: Path) -> str:
    """rosbag2_cpp's get_full_text for ``.msg`` files, written again for this test."""
    field_type = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+", re.ASCII)
    primitive = set("bool byte char float32 float64 int8 uint8 int16 uint16 int32 uint32 int64 "
                    "uint64 string".split())

    def read(name: str) -> str:
        parts = name.split("/")
        pkg, ns, leaf = (parts[0], "msg", parts[1]) if len(parts) == 2 else parts
        return (share / pkg / ns / f"{leaf}.msg").read_bytes().decode()

    def deps(text: str, package: str) -> list[str]:
        names = {m if "/" in m else f"{package}/{m}" for m in field_type.findall(text)
                 if m not in primitive}
        return sorted(names)

    first = read(root)
    out, seen = [first], set()
    stack = [iter(deps(first, root.split("/")[0]))]
    while stack:
        dep = next(stack[-1], None)
        if dep is None:
            stack.pop()
        elif dep not in seen:
            seen.add(dep)
            text = read(dep)
            out.append("\n" + "=" * 80 + "\nMSG: " + dep + "\n" + text)
            stack.append(iter(deps(text, dep.split("/")[0])))
    return "".join(out)


def _share() -> Path:
    return Path(sys.prefix) / "share"


@pytest.mark.parametrize("type_name", RECORDED_TYPES)
def test_every_recorded_schema_is_byte_for_byte_rosbag2s(type_name):
    ours = definition_text(type_name)
    assert ours == _rosbag2_full_text(type_name, _share())
    root, definitions = parse_schema(type_name, ours)  # and a strict parser resolves it
    assert root in definitions and len(definitions) == ours.count("\nMSG: ") + 1
    msg_lines = [line for line in ours.split("\n") if line.startswith("MSG: ")]
    assert all("/msg/" not in line for line in msg_lines)  # only the root carries /msg/


def test_same_package_and_nested_types_are_named_as_their_fields_wrote_them():
    text = definition_text("geometry_msgs/msg/PoseArray")
    names = [line[5:] for line in text.split("\n") if line.startswith("MSG: ")]
    # Sorted, depth first: Pose, then what Pose pulls in, then Header and its Time.
    assert names == ["geometry_msgs/Pose", "geometry_msgs/Point", "geometry_msgs/Quaternion",
                     "std_msgs/Header", "builtin_interfaces/Time"]
    assert text.startswith((_share() / "geometry_msgs/msg/PoseArray.msg").read_text())
    markers = definition_text("visualization_msgs/msg/MarkerArray")
    assert "\nMSG: visualization_msgs/UVCoordinate\n" in markers  # `UVCoordinate[]` in Marker


def _write_package(share: Path, files: dict[str, str]) -> None:
    for name, text in files.items():
        pkg, leaf = name.split("/")
        (share / pkg / "msg").mkdir(parents=True, exist_ok=True)
        (share / pkg / "msg" / f"{leaf}.msg").write_text(text)


def test_the_definition_text_of_a_made_up_package_is_exactly_rosbag2s(tmp_path):
    # rosbag2's own test case (rosbag2_test_msgdefs/ComplexMsg), then one with every rule.
    _write_package(tmp_path, {
        "rosbag2_test_msgdefs/ComplexMsg": "rosbag2_test_msgdefs/BasicMsg b\n",
        "rosbag2_test_msgdefs/BasicMsg": "float32 c\n",
        "demo_msgs/Root": ("# Leaf leaf: a comment, not a field\n"
                           "other_msgs/Leaf[] leaves\n"
                           "Inner inner\n"
                           "demo_msgs/Inner[<=3] again\n"
                           "string<=8 label\n"
                           "int32 K=3\n"
                           "  float64 x 0.5\n"),
        "demo_msgs/Inner": "other_msgs/Leaf leaf\nint8 n",
        "other_msgs/Leaf": "float32 c\n",
    })

    def read(name: str) -> str:
        pkg, *_, leaf = name.split("/")
        return (tmp_path / pkg / "msg" / f"{leaf}.msg").read_text()

    assert build_definition("rosbag2_test_msgdefs/ComplexMsg", read) == (
        "rosbag2_test_msgdefs/BasicMsg b\n"
        "\n"
        "================================================================================\n"
        "MSG: rosbag2_test_msgdefs/BasicMsg\n"
        "float32 c\n")
    root = read("demo_msgs/Root")
    assert build_definition("demo_msgs/msg/Root", read) == (
        root + "\n" + SEPARATOR + "\nMSG: demo_msgs/Inner\n" + "other_msgs/Leaf leaf\nint8 n"
        + "\n" + SEPARATOR + "\nMSG: other_msgs/Leaf\n" + "float32 c\n")
    assert build_definition("demo_msgs/msg/Root", read) == _rosbag2_full_text(
        "demo_msgs/msg/Root", tmp_path)
    assert dependencies(root, "demo_msgs") == ["demo_msgs/Inner", "other_msgs/Leaf"]
    with pytest.raises(SwarmNfError, match="not a type name"):
        definition_text("no-such/msg/Type!")
    with pytest.raises(SwarmNfError, match="no installed .msg file"):
        definition_text("geometry_msgs/msg/NoSuchType")


def test_the_strict_parser_refuses_what_foxglove_refuses():
    # The names this project wrote before: a dependency `std_msgs/msg/Header` for a field
    # `std_msgs/Header` (Foxglove: "Expected 1 top level type definition ... but found 0").
    bad = definition_text("geometry_msgs/msg/Vector3Stamped").replace(
        "MSG: std_msgs/Header", "MSG: std_msgs/msg/Header")
    with pytest.raises(StrictError, match="for 'std_msgs/Header' but found 0"):
        parse_schema("geometry_msgs/msg/Vector3Stamped", bad)
    root, defs = parse_schema("rosgraph_msgs/msg/Clock", definition_text("rosgraph_msgs/msg/Clock"))
    clock = b"\x00\x01\x00\x00" + (5).to_bytes(4, "little") + (7).to_bytes(4, "little")
    assert decode(root, defs, clock) == {"clock": {"sec": 5, "nanosec": 7}}
    with pytest.raises(StrictError, match="left after decoding"):
        decode(root, defs, clock + bytes(8))
    with pytest.raises(StrictError, match="payload ends"):
        decode(root, defs, clock[:-2])


# --- a recorded run, decoded by four readers --------------------------------------------------


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    from swarm_nf_ros.ros.testing import running_system

    root = tmp_path_factory.mktemp("bags")
    with running_system("paper-b-swarm", episodes=2, seed=3, overrides=["world.max_steps=60"],
                        bag_root=root, bag_name="strict") as system:
        result = system.wait_finished(timeout_s=60)
    assert result.error is None
    return result.bag


def _channels(bag: Path) -> dict[str, tuple[str, str, list[bytes]]]:
    """topic -> (schema name, schema text, payloads), read with the mcap library."""
    out: dict[str, tuple[str, str, list[bytes]]] = {}
    with open(next(bag.glob("*.mcap")), "rb") as fh:
        for schema, channel, message in make_reader(fh).iter_messages(log_time_order=False):
            assert schema is not None and schema.encoding == "ros2msg"
            entry = out.setdefault(channel.topic, (schema.name, schema.data.decode(), []))
            entry[2].append(message.data)
    return out


def test_every_topic_of_a_recorded_run_decodes_strictly_and_alike_in_three_readers(recorded):
    channels = _channels(recorded)
    assert {"/clock", "/swarm/poses", "/swarm/episode", "/swarm/markers", "/agent_0/reward",
            "/agent_1/diagnostics"} <= channels.keys()
    assert len(channels["/swarm/markers"][2]) > 4  # the arena twice, the agents every 10 steps
    strict: dict[str, list[dict]] = {}
    for topic, (name, text, payloads) in channels.items():
        assert text == definition_text(name), topic
        root, defs = parse_schema(name, text)
        strict[topic] = [decode(root, defs, data) for data in payloads]
    factory = DecoderFactory()
    with open(next(recorded.glob("*.mcap")), "rb") as fh:
        by_mcap_ros2: dict[str, list[dict]] = {}
        reader = make_reader(fh, decoder_factories=[factory])
        for _, channel, _, content in reader.iter_decoded_messages(log_time_order=False):
            by_mcap_ros2.setdefault(channel.topic, []).append(plain(content))
    assert by_mcap_ros2 == strict
    # rosbags from the bag's own definitions (no typestore given: it parses the schemas).
    by_rosbags: dict[str, list[dict]] = {}
    with AnyReader([recorded]) as anyreader:
        for conn, _, raw in anyreader.messages():
            by_rosbags.setdefault(conn.topic, []).append(
                plain(anyreader.deserialize(raw, conn.msgtype)))
    assert by_rosbags.keys() == strict.keys()
    for topic, values in strict.items():
        assert by_rosbags[topic] == values, topic


_FOXGLOVE_PACKAGES = ["@foxglove/rosmsg@5.0.5", "@foxglove/rosmsg2-serialization@3"]


@pytest.fixture(scope="module")
def foxglove(tmp_path_factory) -> Path:
    """A folder with Foxglove's parser installed from npm."""
    node, npm = shutil.which("node"), shutil.which("npm")
    if node is None or npm is None:
        pytest.skip("node and npm are not installed: Foxglove's parser cannot run here")
    folder = tmp_path_factory.mktemp("foxglove")
    try:
        proc = subprocess.run(
            [npm, "install", "--no-audit", "--no-fund", "--no-save", "--prefix", str(folder),
             *_FOXGLOVE_PACKAGES], capture_output=True, text=True, timeout=180)
    except subprocess.TimeoutExpired:
        pytest.skip("npm install of Foxglove's parser timed out (offline?)")
    if proc.returncode != 0:
        last = (proc.stderr.strip().splitlines() or ["?"])[-1]
        pytest.skip(f"npm install of Foxglove's parser failed (offline?): {last}")
    shutil.copy(Path(__file__).with_name("foxglove_decode.js"), folder / "decode.js")
    return folder


def test_foxglove_own_parser_decodes_every_topic_of_a_recorded_run(recorded, foxglove, tmp_path):
    channels = _channels(recorded)
    sample = {topic: payloads[:40] + payloads[-40:] for topic, (_, _, payloads) in channels.items()}
    request = {"channels": [
        {"topic": topic, "schemaName": name, "schema": text,
         "messages": [base64.b64encode(p).decode() for p in sample[topic]]}
        for topic, (name, text, _) in channels.items()]}
    (tmp_path / "request.json").write_text(json.dumps(request))
    proc = subprocess.run(["node", str(foxglove / "decode.js"), str(tmp_path / "request.json")],
                          capture_output=True, text=True, timeout=120, cwd=foxglove)
    assert proc.returncode == 0, proc.stderr
    answer = json.loads(proc.stdout)
    assert answer.keys() == channels.keys()
    for topic, (name, text, _) in channels.items():
        got = answer[topic]
        assert "error" not in got, f"{topic}: {got.get('error')}"
        root, defs = parse_schema(name, text)
        assert got["decoded"] == [decode(root, defs, p) for p in sample[topic]], topic
        assert got["overrun"] == 0, topic
