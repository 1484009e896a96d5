"""The one boundary between ROS messages and plain values. Nothing else touches message fields."""

from __future__ import annotations

import math
import struct
from collections.abc import Mapping, Sequence
from functools import cache

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Point, Pose, PoseArray, TwistStamped, Vector3Stamped
from rosgraph_msgs.msg import Clock
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from swarm_nf_ros.errors import SwarmNfError
from swarm_nf_ros.ros.events import Event, EventError, decode_event, encode_event, shown
from swarm_nf_ros.ros.names import CRASH_FLAG, FRAME_ID, Status
from swarm_nf_ros.ros.scene import Shape
from swarm_nf_ros.world import MOVES, Action

__all__ = [
    "FRAME_ID",
    "MessageError",
    "checked_poses",
    "checked_reward",
    "action_from_msg",
    "action_msg",
    "clock_from_msg",
    "clock_ns_from_cdr",
    "clock_msg",
    "diagnostics_msg",
    "event_from_msg",
    "event_msg",
    "markers_cdr",
    "markers_msg",
    "poses_from_msg",
    "poses_msg",
    "reward_from_msg",
    "reward_msg",
    "stamp",
    "stamp_ns",
    "status_from_msg",
]


class MessageError(SwarmNfError, ValueError):
    """A message that cannot be the world's: refused at the boundary, counted, never learned
    from."""

_NS = 1_000_000_000
_MOVE_INDEX = {move: j for j, move in enumerate(MOVES)}
_STATUS_VALUES = frozenset(
    [float(s) for s in Status]
    + [float(s + CRASH_FLAG) for s in (Status.TRAVELLING, Status.TRUNCATED)]
)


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


def checked_poses(
    msg: PoseArray, n_agents: int, width: float, height: float
) -> list[tuple[float, float]]:
    """The poses of a /swarm/poses message, refused (:class:`MessageError`) unless there is one
    per agent, each finite and inside the arena [0, width] x [0, height]."""
    poses = [(p.position.x, p.position.y) for p in msg.poses]
    return checked_pose_list(msg.header.frame_id, poses, n_agents, width, height)


def checked_pose_list(
    frame_id: str, poses: list[tuple[float, float]], n_agents: int, width: float, height: float
) -> list[tuple[float, float]]:
    """:func:`checked_poses` for poses already read (by :func:`poses_from_cdr`)."""
    if frame_id != FRAME_ID:
        raise MessageError(f"poses: frame {shown(frame_id)}, not {FRAME_ID!r}")
    if len(poses) != n_agents:
        raise MessageError(f"poses: {len(poses)} poses for {n_agents} agents")
    for i, (x, y) in enumerate(poses):
        if not (0.0 <= x <= width and 0.0 <= y <= height):  # also false for NaN
            raise MessageError(f"poses: agent {i} at ({x}, {y}), outside the arena "
                               f"[0, {width:g}] x [0, {height:g}]")
    return poses


def checked_reward(msg: Vector3Stamped) -> tuple[int, float, Status, int, bool]:
    """:func:`reward_from_msg`, refused (:class:`MessageError`) unless the reward is finite,
    the status one of :class:`Status` and the episode a whole number >= 1."""
    v = msg.vector
    if msg.header.frame_id != FRAME_ID:
        raise MessageError(f"reward: frame {shown(msg.header.frame_id)}, not {FRAME_ID!r}")
    if not math.isfinite(v.x):
        raise MessageError(f"reward: not finite: {v.x}")
    if v.y not in _STATUS_VALUES:
        raise MessageError(f"reward: not a status: {v.y}")
    if not (math.isfinite(v.z) and v.z >= 1 and float(v.z).is_integer()):
        raise MessageError(f"reward: not an episode number: {v.z}")
    return reward_from_msg(msg)


def _aligned(offset: int, size: int) -> int:
    """``offset`` into a CDR buffer moved up to the next multiple of ``size``, counted from the
    end of the 4-byte encapsulation header (XCDR1: primitives align to their own size)."""
    return 4 + -(-(offset - 4) // size) * size


def frame_id_from_cdr(cdr: bytes) -> str:
    """The header's frame_id of a serialized message whose first field is a std_msgs/Header."""
    e = "<" if cdr[1] == 1 else ">"
    try:
        (frame_len,) = struct.unpack_from(e + "I", cdr, 12)
        if frame_len < 1 or 16 + frame_len > len(cdr):
            raise struct.error(f"frame_id of {frame_len} bytes")
    except struct.error as exc:
        raise ValueError(
            f"not a serialized message with a header ({len(cdr)} bytes: {exc})") from None
    return cdr[16:16 + frame_len - 1].decode("utf-8", errors="replace")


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


def reward_msg(
    ns: int, reward: float, status: Status, episode: int, crashed: bool = False
) -> Vector3Stamped:
    """x: the reward r_t, y: the :class:`Status` (plus :data:`CRASH_FLAG` if the move was a
    crash), z: the episode number."""
    msg = Vector3Stamped()
    msg.header.stamp = stamp(ns)
    msg.header.frame_id = FRAME_ID
    msg.vector.x = float(reward)
    msg.vector.y = float(status + CRASH_FLAG if crashed else status)
    msg.vector.z = float(episode)
    return msg


def reward_from_msg(msg: Vector3Stamped) -> tuple[int, float, Status, int, bool]:
    """(stamp ns, reward, status, episode, crashed)."""
    v = msg.vector
    code = int(v.y)
    return stamp_ns(msg.header.stamp), v.x, Status(code & ~CRASH_FLAG), int(v.z), bool(
        code & CRASH_FLAG)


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
    :class:`~swarm_nf_ros.ros.events.EventError` for a message that is none (not one status
    named ``episode``, an unknown kind, a missing, extra or malformed key)."""
    if len(msg.status) != 1 or msg.status[0].name != "episode":
        raise EventError("not an episode event: want one status named 'episode'")
    ns, kind, values = status_from_msg(msg)
    return ns, decode_event(kind, values)


def status_from_msg(msg: DiagnosticArray) -> tuple[int, str, dict[str, str]]:
    """(stamp ns, message, key-values) of the first status of a DiagnosticArray."""
    if not msg.status:
        raise EventError("a DiagnosticArray without a status")
    st = msg.status[0]
    return stamp_ns(msg.header.stamp), st.message, {kv.key: kv.value for kv in st.values}


def _points(points: Sequence[tuple[float, float, float]]) -> list[Point]:
    return [Point(x=float(x), y=float(y), z=float(z)) for x, y, z in points]


def markers_msg(ns: int, shapes: Sequence[Shape]) -> MarkerArray:
    """The scene's shapes (:mod:`swarm_nf_ros.ros.scene`) as markers stamped ``ns`` in frame
    ``arena``, each added (or replacing the one of its namespace and id), never expiring."""
    header_stamp = stamp(ns)
    markers = []
    for shape in shapes:
        m = Marker()
        m.header.stamp = header_stamp
        m.header.frame_id = FRAME_ID
        m.ns = shape.ns
        m.id = shape.id
        m.type = int(shape.kind)
        m.action = Marker.ADD
        p = m.pose.position
        p.x, p.y, p.z = (float(v) for v in shape.position)
        m.pose.orientation.w = 1.0
        s = m.scale
        s.x, s.y, s.z = (float(v) for v in shape.scale)
        r, g, b, a = (float(v) for v in shape.colour)
        m.color = ColorRGBA(r=r, g=g, b=b, a=a)
        if shape.points:
            m.points = _points(shape.points)
        if shape.text:
            m.text = shape.text
        markers.append(m)
    return MarkerArray(markers=markers)



def _cdr_string(text: str) -> bytes:
    """A CDR string at a 4-aligned offset, padded to the next 4-aligned one."""
    raw = text.encode()
    pad = -(len(raw) + 1) % 4
    return _U32.pack(len(raw) + 1) + raw + b"\x00" + bytes(pad)


_U32 = struct.Struct("<I")
_STAMP = struct.Struct("<iI")
_BODY = struct.Struct("<10d4fiiB")
"""pose (position, orientation), scale, colour, lifetime, frame_locked."""
_ZERO_U32 = _U32.pack(0)
_TAIL_HEAD = (_ZERO_U32  # colors
              + _cdr_string("")  # texture_resource
              + _STAMP.pack(0, 0) + _cdr_string("") + _cdr_string("") + _ZERO_U32  # texture
              + _ZERO_U32)  # uv_coordinates
_TAIL_END = _cdr_string("") + _cdr_string("") + _ZERO_U32 + b"\x00"
"""mesh_resource, mesh_file (filename, data), mesh_use_embedded_materials."""


@cache
def _marker_head(ns: str, marker_id: int, kind: int) -> bytes:
    """A marker's fields after the stamp up to its pose: frame_id, ns, id, type, action."""
    return _cdr_string(FRAME_ID) + _cdr_string(ns) + struct.pack("<iii", marker_id, kind,
                                                                   Marker.ADD)


@cache
def _marker_tail(text: str) -> bytes:
    """A marker's fields from ``colors`` on (they start 4-aligned, after the points)."""
    return _TAIL_HEAD + _cdr_string(text) + _TAIL_END


@cache
def _constant_points(points: tuple[tuple[float, float, float], ...]) -> bytes:
    return _points_cdr(points)


def _points_cdr(points: Sequence[tuple[float, float, float]]) -> bytes:
    flat = [v for p in points for v in p]
    return struct.pack(f"<{len(flat)}d", *flat)


def markers_cdr(ns: int, shapes: Sequence[Shape], constant: frozenset[str] = frozenset()) -> bytes:
    """:func:`markers_msg` serialized as CDR, byte for byte what rclpy's ``serialize_message``
    of it gives, written with ``struct`` from pieces built once: the world publishes it as it
    is, at a small part of the cost of building the message objects and having rclpy convert
    them. The points of shapes of a namespace in ``constant`` are encoded once (the rings)."""
    stamp_bytes = _STAMP.pack(ns // _NS, ns % _NS)
    buf = bytearray(b"\x00\x01\x00\x00")
    buf += _U32.pack(len(shapes))
    for shape in shapes:
        buf += bytes(-(len(buf) - 4) % 4)
        buf += stamp_bytes
        buf += _marker_head(shape.ns, shape.id, int(shape.kind))
        buf += bytes(-(len(buf) - 4) % 8)
        buf += _BODY.pack(*shape.position, 0.0, 0.0, 0.0, 1.0, *shape.scale, *shape.colour,
                          0, 0, 0)
        buf += bytes(-(len(buf) - 4) % 4)
        buf += _U32.pack(len(shape.points))
        if shape.points:
            buf += bytes(-(len(buf) - 4) % 8)
            buf += (_constant_points(shape.points) if shape.ns in constant
                    else _points_cdr(shape.points))
        buf += _marker_tail(shape.text)
    return bytes(buf)
