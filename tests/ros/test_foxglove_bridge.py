"""``swarm-nf run --foxglove``: a WebSocket client sees the run's topics, as recorded; a client
that never reads does not stall the run, and the bridge counts exactly what it dropped for it."""

import json
import os
import re
import socket
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

from swarm_nf_ros.bag.msgdefs import definition_text
from swarm_nf_ros.bag.reader import BagReader
from swarm_nf_ros.ros.names import FOXGLOVE_BRIDGE_NODE
from swarm_nf_ros.ros.testing import poll_until

SUBPROTOCOL = "foxglove.websocket.v1"  # what ROS's foxglove_bridge serves


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _launch(tmp_path, domain_id, port, episodes, *extra):
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "swarm_nf_ros.cli", "run", "--scenario", "paper-b-swarm",
           "--episodes", str(episodes), "--set", "world.max_steps=150", "--out", str(out),
           "--quiet", "--no-eval", "--foxglove", str(port), *extra]
    proc = subprocess.Popen(cmd, env=dict(os.environ, ROS_DOMAIN_ID=str(domain_id)),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    return proc, out


def _client(port, deadline, rcvbuf=None, max_queue=16):
    """Connect (retrying until the bridge listens); return the connection and its channels."""
    connected: list[socket.socket] = []

    def listening() -> bool:
        sock = socket.socket()
        if rcvbuf is not None:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf)
        try:
            sock.connect(("127.0.0.1", port))
        except ConnectionRefusedError:
            sock.close()
            return False
        connected.append(sock)
        return True

    poll_until(listening, max(0.0, deadline - time.monotonic()), "the bridge listening")
    sock = connected[0]
    ws = connect(f"ws://127.0.0.1:{port}", sock=sock, subprotocols=[SUBPROTOCOL],
                 max_queue=max_queue, legacy=True)
    assert ws.subprotocol == SUBPROTOCOL
    channels = {}
    while len(channels) < 10:  # the 10 topics of a run with two agents
        msg = json.loads(ws.recv(timeout=max(0.1, deadline - time.monotonic())))
        if msg["op"] == "advertise":
            channels.update({c["topic"]: c for c in msg["channels"]})
    return ws, channels


def _subscribe(ws, channels, topics):
    subs = {k + 1: channels[t] for k, t in enumerate(topics)}
    ws.send(json.dumps({"op": "subscribe", "subscriptions": [
        {"id": k, "channelId": c["id"]} for k, c in subs.items()]}))
    return subs


def test_a_websocket_client_sees_the_poses_and_markers_the_bag_records(tmp_path, domain_id):
    port = _free_port()
    proc, out = _launch(tmp_path, domain_id, port, 12, "--bag-root", str(tmp_path / "bags"),
                        "--bag-name", "live")
    deadline = time.monotonic() + 90
    try:
        ws, channels = _client(port, deadline)
        for topic, ch in channels.items():  # the bag's schemas, as foxglove_bridge serves them
            assert ch["encoding"] == "cdr" and ch["schemaEncoding"] == "ros2msg", topic
            assert ch["schema"] == definition_text(ch["schemaName"]), topic
        subs = _subscribe(ws, channels, ["/swarm/poses", "/swarm/markers"])
        got = []
        try:
            while time.monotonic() < deadline:
                data = ws.recv(timeout=max(0.1, deadline - time.monotonic()))
                if isinstance(data, bytes) and data[0] == 0x01:  # MessageData
                    sub_id, _log_time = struct.unpack_from("<IQ", data, 1)
                    got.append((subs[sub_id], data[13:]))
        except (ConnectionClosed, TimeoutError):
            pass  # the bridge ends with the run
        assert proc.wait(timeout=max(1, deadline - time.monotonic())) == 0, proc.stderr.read()
    finally:
        if proc.poll() is None:
            proc.kill()
    factory = DecoderFactory()
    decoders = {c["topic"]: factory.decoder_for("cdr", Schema(
        id=k, name=c["schemaName"], encoding="ros2msg", data=c["schema"].encode()))
        for k, c in enumerate(channels.values(), 1)}
    recorded = {}  # (topic, stamp) -> the CDR bytes in the bag
    for m in BagReader(tmp_path / "bags" / "live").messages():
        if m.topic in ("/swarm/poses", "/swarm/markers"):
            content = decoders[m.topic](m.data)
            head = content.header if m.topic == "/swarm/poses" else content.markers[0].header
            recorded[(m.topic, head.stamp.sec, head.stamp.nanosec, len(m.data))] = m.data
    poses = [(c, p) for c, p in got if c["topic"] == "/swarm/poses"]
    markers = [(c, p) for c, p in got if c["topic"] == "/swarm/markers"]
    assert len(poses) > 100 and len(markers) > 10, (len(poses), len(markers))
    by_stamp = {}
    for c, payload in poses:
        msg = decoders["/swarm/poses"](payload)
        key = ("/swarm/poses", msg.header.stamp.sec, msg.header.stamp.nanosec, len(payload))
        assert recorded[key] == payload  # the bytes the recorder wrote, forwarded as they are
        by_stamp[(msg.header.stamp.sec, msg.header.stamp.nanosec)] = [
            (p.position.x, p.position.y) for p in msg.poses]
    checked = 0
    for c, payload in markers:
        msg = decoders["/swarm/markers"](payload)
        stamp = msg.markers[0].header.stamp
        assert recorded[("/swarm/markers", stamp.sec, stamp.nanosec, len(payload))] == payload
        spheres = sorted((m.id, (m.pose.position.x, m.pose.position.y))
                         for m in msg.markers if m.ns == "agents")
        if spheres and (stamp.sec, stamp.nanosec) in by_stamp:
            assert [xy for _, xy in spheres] == by_stamp[(stamp.sec, stamp.nanosec)]
            checked += 1
    assert checked > 10
    log = (out / "logs" / "foxglove_bridge.log").read_text()
    assert f"Foxglove WebSocket server on ws://127.0.0.1:{port}" in log
    assert "served 1 client(s)" in log


def test_a_client_that_never_reads_does_not_stall_the_run(tmp_path, domain_id):
    port = _free_port()
    proc, out = _launch(tmp_path, domain_id, port, 20, "--no-record", "--foxglove-backlog", "16")
    deadline = time.monotonic() + 90
    try:
        ws, channels = _client(port, deadline, rcvbuf=4096, max_queue=1)
        _subscribe(ws, channels, sorted(channels))  # everything, and then never read
        code = proc.wait(timeout=max(1, deadline - time.monotonic()))
        stderr = proc.stderr.read()
    finally:
        if proc.poll() is None:
            proc.kill()
    assert code == 0, stderr
    report = json.loads((out / "run.json").read_text())
    assert report["end"] == "finished" and len(report["episodes"]) == 20
    assert report["exit"]["foxglove_bridge"] == 0
    log = (out / "logs" / "foxglove_bridge.log").read_text()
    summary = next(line for line in log.splitlines() if "served 1 client(s)" in line)
    dropped = re.search(r"; dropped for slow clients: (\d+) \(client 1 at 127\.0\.0\.1:\d+: "
                        r"(\d+); by topic: ", summary)
    assert dropped is not None, summary
    assert int(dropped[1]) == int(dropped[2]) > 0, summary
    ws.close()


def test_bad_foxglove_options_are_refused_in_one_line(tmp_path, capsys):
    from swarm_nf_ros.cli import main

    for argv, message in (
        (["--foxglove", "70000"], "port 70000 is not in 0-65535"),
        (["--foxglove", "x"], "not a port number: 'x'"),
        (["--foxglove", "--foxglove-backlog", "0"], "must be >= 1, got 0"),
        (["--foxglove", "--in-process"], "--foxglove starts the bridge as a process of its own"),
    ):
        assert main(["run", "--out", str(tmp_path / "out"), *argv]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert message in err[-1], err
    assert not (tmp_path / "out").exists()


def test_the_bridge_node_refuses_bad_parameters_and_subscribes_only_for_clients(domain_id):
    import pytest
    import rclpy
    from rclpy.context import Context
    from rclpy.parameter import Parameter

    from swarm_nf_ros.errors import ConfigError
    from swarm_nf_ros.ros.foxglove_bridge import FoxgloveBridge
    from swarm_nf_ros.ros.runtime import make_executor, spin_until

    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    try:
        for name, value, message in (("port", 70000, "parameter port: must be 0-65535"),
                                     ("backlog", 0, "parameter backlog: must be >= 1"),
                                     ("address", "", "parameter address: must not be empty")):
            with pytest.raises(ConfigError, match=message):
                FoxgloveBridge(context=context, parameter_overrides=[Parameter(name, value=value)])
        bridge = FoxgloveBridge(context=context, parameter_overrides=[Parameter("port", value=0)])
        executor = make_executor(context)
        executor.add_node(bridge)
        topics = lambda: {t for t, _ in bridge.get_subscriber_names_and_types_by_node(  # noqa: E731
            FOXGLOVE_BRIDGE_NODE, "/")}
        assert topics() == {"/swarm/episode"}  # no client: nothing but the events
        ws, channels = _client(bridge.port, time.monotonic() + 20)
        _subscribe(ws, channels, ["/swarm/poses"])
        assert spin_until(executor, lambda: "/swarm/poses" in topics(), 10)
        ws.close()
        assert spin_until(executor, lambda: topics() == {"/swarm/episode"}, 10)
        bridge.on_shutdown()
        assert bridge.done.done()
        assert "served 1 client(s)" in bridge.summary()
        assert "; dropped for slow clients: 0;" not in bridge.summary()  # nothing forwarded
        assert bridge.summary().endswith("lost to the bridge: 0; dropped for slow clients: 0")
        executor.remove_node(bridge)
        bridge.destroy_node()
        executor.shutdown()
    finally:
        rclpy.try_shutdown(context=context)


class _Reader:
    """Reads a connection's MessageData in a thread of its own until the connection closes."""

    def __init__(self, ws):
        self.ws = ws
        self.indices: list[int] = []
        self.error: BaseException | None = None
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self):
        try:
            while True:
                data = self.ws.recv()
                if isinstance(data, bytes) and data[0] == 0x01:
                    self.indices.append(struct.unpack_from("<I", data, 13)[0])
        except ConnectionClosed:
            pass
        except BaseException as exc:  # noqa: BLE001 - reported by the test
            self.error = exc


def test_the_bridge_counts_exactly_what_it_drops_for_a_client_that_does_not_read(domain_id):
    """Client A subscribes and does not read while the bridge forwards N messages (until A's
    socket buffers are full and its outbox has overflowed); client B reads all along. Then A
    reads until the bridge closes: A got N minus what the bridge says it dropped for A, the
    first ones and the newest, and B got all N."""
    import rclpy
    from rclpy.context import Context
    from rclpy.parameter import Parameter

    from swarm_nf_ros.ros.foxglove_bridge import FoxgloveBridge

    backlog, size, most = 8, 16384, 3000  # the kernel may buffer MiBs for A before it stalls
    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    bridge = None
    try:
        bridge = FoxgloveBridge(context=context, parameter_overrides=[
            Parameter("port", value=0), Parameter("backlog", value=backlog)])
        deadline = time.monotonic() + 120
        stalled, channels = _client(bridge.port, deadline, rcvbuf=4096, max_queue=1)
        _subscribe(stalled, channels, ["/swarm/poses"])
        reading, _ = _client(bridge.port, deadline)
        _subscribe(reading, channels, ["/swarm/poses"])
        poll_until(lambda: bridge.subscribers("/swarm/poses") == 2, 30, "both clients subscribed")
        b_reader = _Reader(reading)
        n = 0
        while bridge.client_counts()[0].total_dropped < backlog:
            assert n < most, bridge.client_counts()
            # In batches B's outbox holds, each sent before the next: B never overflows.
            for i in range(n, n + backlog // 2):
                bridge.forward("/swarm/poses", struct.pack("<I", i) + bytes(size - 4))
            n += backlog // 2
            assert bridge.wait_queued(30)
            poll_until(lambda: bridge.outbox_idle(2), 30, "client B's outbox empty", 0.002)
        a, b = bridge.client_counts()
        assert bridge.forwarded == {"/swarm/poses": n}
        assert a.total_dropped > 0 and b.total_dropped == 0, (a, b)
        a_reader = _Reader(stalled)  # A reads at last
        poll_until(bridge.outbox_idle, 60, "every outbox empty")
        bridge.on_shutdown()  # closes both connections after what was sent
        for reader in (a_reader, b_reader):
            reader.thread.join(timeout=30)
            assert not reader.thread.is_alive() and reader.error is None, reader.error
        a, b = bridge.client_counts()
        assert a.dropped == {"/swarm/poses": a.total_dropped} and a.unsent == 0, a
        assert len(a_reader.indices) + a.total_dropped == n, (len(a_reader.indices), a)
        assert a.sent == len(a_reader.indices)
        # The oldest went: A got its first messages before it stalled, then the newest (its
        # full outbox when the forwarding stopped).
        assert a_reader.indices == sorted(set(a_reader.indices)) and a_reader.indices[0] == 0
        assert a_reader.indices[-backlog:] == list(range(n - backlog, n)), a_reader.indices
        assert b_reader.indices == list(range(n)) and b.sent == n and b.unsent == 0, b
        summary = bridge.summary()
        assert (f"dropped for slow clients: {a.total_dropped} (client 1 at {a.address}: "
                f"{a.total_dropped}; client 2 at {b.address}: 0; by topic: /swarm/poses: "
                f"{a.total_dropped})") in summary, summary
    finally:
        if bridge is not None:
            bridge.destroy_node()
        rclpy.try_shutdown(context=context)


def test_the_bridge_names_its_ros_distro_under_a_node_name_of_its_own_on_wall_clock_time(
        domain_id, monkeypatch):
    """The server info carries ROS_DISTRO (the app's ROS 2 profile) and no ``time`` capability:
    the app places messages by their arrival, wall-clock like the bags' log times, and the
    bridge stamps what it sends with the wall-clock time too."""
    import rclpy
    from rclpy.context import Context
    from rclpy.parameter import Parameter

    from swarm_nf_ros.ros.foxglove_bridge import ROS_DISTRO, FoxgloveBridge
    from swarm_nf_ros.ros.runtime import make_executor, spin_until

    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    bridges = []
    try:
        infos = []
        for distro in (None, "rolling"):
            if distro is None:
                monkeypatch.delenv("ROS_DISTRO", raising=False)
            else:
                monkeypatch.setenv("ROS_DISTRO", distro)
            bridge = FoxgloveBridge(context=context,
                                    parameter_overrides=[Parameter("port", value=0)])
            bridges.append(bridge)
            with connect(f"ws://127.0.0.1:{bridge.port}", subprotocols=[SUBPROTOCOL]) as ws:
                infos.append(json.loads(ws.recv(timeout=10)))
        assert [i["op"] for i in infos] == ["serverInfo", "serverInfo"]
        assert [i["metadata"] for i in infos] == [{"ROS_DISTRO": ROS_DISTRO},
                                                  {"ROS_DISTRO": "rolling"}]
        assert ROS_DISTRO == "jazzy" and all("time" not in i["capabilities"] for i in infos)
        assert infos[0]["sessionId"] != infos[1]["sessionId"]
        bridge = bridges[0]
        executor = make_executor(context)
        executor.add_node(bridge)
        names = lambda: set(bridge.get_node_names())  # noqa: E731
        assert spin_until(executor, lambda: FOXGLOVE_BRIDGE_NODE in names(), 10)
        assert FOXGLOVE_BRIDGE_NODE == "swarm_foxglove_bridge" and "foxglove_bridge" not in names()
        ws, channels = _client(bridge.port, time.monotonic() + 20)
        _subscribe(ws, channels, ["/swarm/poses"])
        poll_until(lambda: bridge.subscribers("/swarm/poses") == 1, 10, "the client subscribed")
        before = time.time_ns()
        bridge.forward("/swarm/poses", b"\x00\x01\x00\x00")
        frame = ws.recv(timeout=10)
        after = time.time_ns()
        assert isinstance(frame, bytes) and frame[0] == 0x01
        _sub, sent_at = struct.unpack_from("<IQ", frame, 1)
        assert before <= sent_at <= after  # wall clock, as a bag's log time
        ws.close()
        executor.remove_node(bridge)
        executor.shutdown()
    finally:
        for bridge in bridges:
            bridge.on_shutdown()
            bridge.destroy_node()
        rclpy.try_shutdown(context=context)
