"""The one boundary between ROS messages and plain values. Nothing else touches message fields."""

from __future__ import annotations

import math
import struct
from collections.abc import Mapping, Sequence

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Pose, PoseArray, TwistStamped, Vector3Stamped
from rosgraph_msgs.msg import Clock

from swarm_nf_ros.ros.events import Event, EventError, decode_event, encode_event
from swarm_nf_ros.ros.names import Status
from swarm_nf_ros.world import MOVES, Action

__all__ = [
    "FRAME_ID",
    "action_from_msg",
    "action_msg",
    "clock_from_msg",
    "clock_ns_from_cdr",
    "clock_msg",
    "diagnostics_msg",
    "event_from_msg",
    "event_msg",
    "poses_from_msg",
    "poses_msg",
    "reward_from_msg",
    "reward_msg",
    "stamp",
    "stamp_ns",
    "status_from_msg",
]

FRAME_ID = "arena"
_NS = 1_000_000_000
_MOVE_INDEX = {move: j for j, move in enumerate(MOVES)}


def stamp(ns: int) -> Time:
    """Sim time ``ns`` nanoseconds as a message stamp."""
    return Time(sec=ns // _NS, nanosec=ns % _NS)


def stamp_ns(t: Time) -> int:
    """A stamp as integer nanoseconds: the key that pairs one step's messages."""
    return int(t.sec) * _NS + int(t.nanosec)


def clock_msg(ns: int) -> Clock:
    return Clock(clock=stamp(ns))


def clock_ns_from_cdr(cdr: bytes) -> int:
    """The sim time of a serialized rosgraph_msgs/Clock (after the 4-byte encapsulation header:
    int32 sec, uint32 nanosec, in the byte order the header's second byte names), read without
    deserializing the message."""
    sec, nanosec = struct.unpack_from("<iI" if cdr[1] == 1 else ">iI", cdr, 4)
    return int(sec) * _NS + int(nanosec)


def clock_from_msg(msg: Clock) -> int:
    """The sim time a /clock (or /recorder/progress) message carries, in nanoseconds."""
    return stamp_ns(msg.clock)


def poses_msg(ns: int, positions: Sequence[tuple[float, float]]) -> PoseArray:
    msg = PoseArray()
    msg.header.stamp = stamp(ns)
    msg.header.frame_id = FRAME_ID
    poses = []
    for x, y in positions:
        p = Pose()
        p.position.x = float(x)
        p.position.y = float(y)
        poses.append(p)
    msg.poses = poses
    return msg


def poses_from_msg(msg: PoseArray) -> list[tuple[float, float]]:
    return [(p.position.x, p.position.y) for p in msg.poses]


def _aligned(offset: int, size: int) -> int:
    """``offset`` into a CDR buffer moved up to the next multiple of ``size``, counted from the
    end of the 4-byte encapsulation header (XCDR1: primitives align to their own size)."""
    return 4 + -(-(offset - 4) // size) * size


def poses_from_cdr(cdr: bytes) -> tuple[int, list[tuple[float, float]]]:
    """The stamp (ns) and every agent's (x, y) of a serialized geometry_msgs/PoseArray, read
    without deserializing the message.

    rclpy would build a Pose, a Point and a Quaternion object per agent for every agent that
    hears the poses, so N agents cost N x N objects per step; this reads the 2 doubles each
    agent needs out of the bytes: header (int32 sec, uint32 nanosec, string frame_id), then a
    uint32 count and 7 doubles per pose (position x, y, z, orientation x, y, z, w).
    """
    e = "<" if cdr[1] == 1 else ">"
    try:
        sec, nanosec, frame_len = struct.unpack_from(e + "iII", cdr, 4)
        offset = _aligned(16 + frame_len, 4)
        (count,) = struct.unpack_from(e + "I", cdr, offset)
        offset = _aligned(offset + 4, 8)
        if offset + 56 * count > len(cdr):
            raise struct.error(f"{count} poses need {offset + 56 * count} bytes")
        values = struct.unpack_from(f"{e}{7 * count}d", cdr, offset)
    except struct.error as exc:
        raise ValueError(f"not a serialized PoseArray ({len(cdr)} bytes: {exc})") from None
    poses = list(zip(values[0::7], values[1::7]))
    return int(sec) * _NS + int(nanosec), poses


def reward_msg(ns: int, reward: float, status: Status, episode: int) -> Vector3Stamped:
    """x: the reward r_t, y: the :class:`Status`, z: the episode number."""
    msg = Vector3Stamped()
    msg.header.stamp = stamp(ns)
    msg.header.frame_id = FRAME_ID
    msg.vector.x = float(reward)
    msg.vector.y = float(status)
    msg.vector.z = float(episode)
    return msg


def reward_from_msg(msg: Vector3Stamped) -> tuple[int, float, Status, int]:
    """(stamp ns, reward, status, episode)."""
    v = msg.vector
    return stamp_ns(msg.header.stamp), v.x, Status(int(v.y)), int(v.z)


def action_msg(ns: int, action: Action) -> TwistStamped:
    """A move as a direction per step in ``twist.linear`` (x, y): a grid move's unit cell
    offset, or a continuous move's direction as the learner chose it; ``None`` stays."""
    msg = TwistStamped()
    msg.header.stamp = stamp(ns)
    msg.header.frame_id = FRAME_ID
    if action is not None:
        dx, dy = action if isinstance(action, tuple) else MOVES[action]
        msg.twist.linear.x = float(dx)
        msg.twist.linear.y = float(dy)
    return msg


def action_from_msg(msg: TwistStamped, continuous: bool = False) -> tuple[int, Action]:
    """(stamp ns, action): a grid move index, or with ``continuous`` the direction (dx, dy);
    None for stay. Raises ValueError for a move the arena cannot make."""
    lin = msg.twist.linear
    move = (lin.x, lin.y)
    ns = stamp_ns(msg.header.stamp)
    if move == (0.0, 0.0):
        return ns, None
    if continuous:
        if not (math.isfinite(lin.x) and math.isfinite(lin.y)):
            raise ValueError(f"not a direction: linear ({lin.x}, {lin.y})")
        return ns, move
    if move not in _MOVE_INDEX:
        raise ValueError(f"not a grid move: linear ({lin.x}, {lin.y})")
    return ns, _MOVE_INDEX[move]


def _status(name: str, message: str, values: Mapping[str, object], hardware_id: str) -> DiagnosticStatus:
    st = DiagnosticStatus()
    st.level = DiagnosticStatus.OK
    st.name = name
    st.message = message
    st.hardware_id = hardware_id
    st.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
    return st


def diagnostics_msg(
    ns: int, agent: str, td_error: float, value: float, mfs: Sequence[int], rules: int, episode: int
) -> DiagnosticArray:
    """One status ``<agent>/learner`` with keys td_error, value, mfs (comma-separated), rules,
    episode; floats written with repr, so they read back exactly."""
    msg = DiagnosticArray()
    msg.header.stamp = stamp(ns)
    msg.status = [
        _status(
            f"{agent}/learner",
            "",
            {
                "td_error": repr(td_error),
                "value": repr(value),
                "mfs": ",".join(str(m) for m in mfs),
                "rules": rules,
                "episode": episode,
            },
            agent,
        )
    ]
    return msg


def event_msg(ns: int, event: Event) -> DiagnosticArray:
    """An episode event: status name ``episode``, message its kind, the details as key-values
    (:func:`swarm_nf_ros.ros.events.encode_event`)."""
    kind, values = encode_event(event)
    msg = DiagnosticArray()
    msg.header.stamp = stamp(ns)
    msg.status = [_status("episode", kind.value, values, "world")]
    return msg


def event_from_msg(msg: DiagnosticArray) -> tuple[int, Event]:
    """(stamp ns, event) of an episode event; raises
    :class:`~swarm_nf_ros.ros.events.EventError` for a message that is none."""
    ns, kind, values = status_from_msg(msg)
    return ns, decode_event(kind, values)


def status_from_msg(msg: DiagnosticArray) -> tuple[int, str, dict[str, str]]:
    """(stamp ns, message, key-values) of the first status of a DiagnosticArray."""
    if not msg.status:
        raise EventError("a DiagnosticArray without a status")
    st = msg.status[0]
    return stamp_ns(msg.header.stamp), st.message, {kv.key: kv.value for kv in st.values}
