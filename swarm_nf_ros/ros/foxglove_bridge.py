"""``foxglove_bridge``: the run's topics, live, over the Foxglove WebSocket protocol.

``swarm-nf run --foxglove [PORT]`` starts it as a process of its own. It serves every topic the
recorder records (:func:`swarm_nf_ros.ros.recorder.system_topics`) as ROS's ``foxglove_bridge``
does: subprotocol ``foxglove.websocket.v1``, one channel per topic, ``cdr`` encoding, the same
``ros2msg`` schema text as the bag (:mod:`swarm_nf_ros.bag.msgdefs`), the CDR bytes forwarded as
DDS delivered them. The protocol is the reference Python server, foxglove-websocket's
``FoxgloveServer`` (bound to 127.0.0.1 unless ``address`` says otherwise), on an asyncio loop
in a thread of its own. Its server info names the ROS distribution (``ROS_DISTRO``), so the app
takes its ROS 2 profile, as with the official bridge; its node name is
:data:`~swarm_nf_ros.ros.names.FOXGLOVE_BRIDGE_NODE`, not the official bridge's.

Time is wall-clock, as in the bags: each message goes out stamped with the time the bridge
received it, and the server offers no ``time`` capability and no /clock time, so the app places
messages by their arrival. The layout's plots read that receive time (``swarm-nf layout``);
the messages' header stamps stay sim time.

It never holds up the lockstep:

- it subscribes to a topic only while a client is subscribed to its channel, so with no client
  it reads nothing but the episode events (``benchmarks/bench_foxglove.py`` measures the rate
  with and without it);
- its readers of the per-step topics are best effort: a bridge that falls behind loses
  messages (DDS reports them; they are counted), and no writer waits for it or resends to it;
  the markers and the episode events are read reliably, transient-local, so a client that
  subscribes late still gets the arena;
- an rclpy callback only hands the message to the server's loop
  (``loop.call_soon_threadsafe``). There each subscribed client has an outbox of its own,
  bounded at ``backlog`` messages: when it is full, the oldest message goes, counted for that
  client and its topic. A sender task per client drains the outbox with the WebSocket send,
  which waits only for that client's socket; a client that never reads stalls its own task and
  nothing else (not the loop, not the rclpy callbacks, not the world).

The outboxes live in :class:`_Server`, a subclass of ``FoxgloveServer`` that overrides
``send_message`` and the connection handler and reads the server's client list
(``_clients``, ``ClientState.subscriptions_by_channel``). Those are internals of
foxglove-websocket 0.1.4, which setup.py pins for that reason: foxglove-sdk, the other Python
server, has no per-client send and does not say how many messages it dropped.

It ends with the run (its episode events). Stopping gives the clients a moment to empty their
outboxes, then closes every connection, aborting those that still do not read, so it never
waits on a stalled client. Its last log line gives the clients served, the messages forwarded
per topic, those lost to the bridge (DDS) and those dropped for slow clients, in total, per
client and per topic.
"""

from __future__ import annotations

import argparse
import asyncio
import concurrent.futures
import logging
import os
import sys
import threading
import time
import warnings
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import partial
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.subscription import Subscription
from rclpy.task import Future
from websockets.exceptions import ConnectionClosed

from swarm_nf_ros.bag.msgdefs import definition_text
from swarm_nf_ros.errors import SwarmNfError, describe_os_error
from swarm_nf_ros.ros import convert
from swarm_nf_ros.ros.events import EventError, RunAborted, RunFinished
from swarm_nf_ros.ros.names import FOXGLOVE_BRIDGE_NODE
from swarm_nf_ros.ros.params import BridgeSettings, read_bridge_settings
from swarm_nf_ros.ros.recorder import system_topics
from swarm_nf_ros.ros.runtime import node_main
from swarm_nf_ros.ros.topics import EPISODE, EVENT_QOS, MARKERS

# foxglove-websocket 0.1.4 is written against websockets' legacy server, which websockets
# deprecates (and warns about on import) since 14.0; it still works in 17.
with warnings.catch_warnings():
    warnings.simplefilter("ignore", DeprecationWarning)
    from websockets.legacy.server import WebSocketServerProtocol
    from foxglove_websocket.server import (
        FoxgloveServer,
        FoxgloveServerListener,
        MessageDataHeader,
    )
    from foxglove_websocket.server.client_state import ClientState
    from foxglove_websocket.types import BinaryOpcode, ChannelId, SubscriptionId

__all__ = ["ClientCounts", "FoxgloveBridge", "main"]

ROS_DISTRO = "jazzy"
"""The ROS 2 distribution of the rclpy wheels; ``$ROS_DISTRO``, where a ROS install set it,
wins."""
_GRACE_S = 0.5
_RECONCILE_S = 0.05
_START_S = 30.0
"""How long the constructor waits for the server to listen."""
DRAIN_S = 2.0
"""At the end, how long the clients get to empty their outboxes before the connections close."""
_IDLE_S = 0.5
"""... and how long without any client taking a message ends that wait early."""
_CLOSE_TIMEOUT_S = 1.0
"""websockets' closing handshake timeout, per connection."""
_STOP_S = DRAIN_S + 4 * _CLOSE_TIMEOUT_S + 1.0
"""The most the node waits for the server's loop to stop."""
_LOSSY = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                    reliability=ReliabilityPolicy.BEST_EFFORT,
                    durability=DurabilityPolicy.VOLATILE)
_KEPT = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                   reliability=ReliabilityPolicy.RELIABLE,
                   durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""The markers and the episode events: few, and a late client wants the latest."""


def _type_name(cls: type) -> str:
    return f"{cls.__module__.split('.')[0]}/msg/{cls.__name__}"


_SHOWN = 64
"""The longest text of a client's that the server's log shows as it is."""
_LINE = 300
"""The longest line the server's log writes."""


def _shown(value: object) -> object:
    """A client's message (or any long text) in the log: its type and size, never itself."""
    if isinstance(value, str) and len(value) > _SHOWN:
        return f"<a text message of {len(value)} characters>"
    if isinstance(value, bytes | bytearray | memoryview) and len(value) > _SHOWN:
        return f"<a binary message of {len(value)} bytes>"
    return value


class _OneLine(logging.Filter):
    """The server logs a client message it cannot handle whole, with a traceback, and a client
    can send megabytes: each line shows long texts by type and size, an error as its type and
    the start of its text, and is cut at :data:`_LINE` characters."""

    def filter(self, record: logging.LogRecord) -> bool:
        if isinstance(record.args, tuple):
            record.args = tuple(_shown(a) for a in record.args)
        line = record.getMessage()
        if record.exc_info and record.exc_info[1] is not None:
            exc = record.exc_info[1]
            line += f": {type(exc).__name__}: {exc}"
        record.msg = line if len(line) <= _LINE else f"{line[:_LINE]}... (cut)"
        record.args, record.exc_info, record.exc_text = None, None, None
        return True


def _server_logger() -> logging.Logger:
    logger = logging.getLogger("swarm_nf_ros.foxglove_bridge.server")
    if not logger.filters:
        logger.addFilter(_OneLine())
    if not logger.handlers:
        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(logging.Formatter("[foxglove_bridge.server] %(message)s"))
        logger.addHandler(handler)
        logger.setLevel(logging.INFO)
        logger.propagate = False
    return logger


@dataclass
class ClientCounts:
    """What the bridge did for one client (kept after the client leaves, for the summary)."""

    number: int
    """1 for the first client to connect, 2 for the second, ..."""
    address: str
    sent: int = 0
    """Messages handed to the client's connection."""
    dropped: dict[str, int] = field(default_factory=dict)
    """Per topic: messages dropped, oldest first, because the client's outbox was full."""
    unsent: int = 0
    """Messages still in the outbox when the connection ended."""

    @property
    def total_dropped(self) -> int:
        return sum(self.dropped.values())


class _Outbox:
    """One client's bounded queue and its sender task (the loop's thread only)."""

    def __init__(self, connection: WebSocketServerProtocol, counts: ClientCounts,
                 capacity: int) -> None:
        self.connection = connection
        self.counts = counts
        self.capacity = capacity
        self.queue: deque[tuple[str, SubscriptionId, bytes]] = deque()
        """(topic, the client's subscription id, the MessageData frame)"""
        self.state: ClientState | None = None
        """The server's record of the client (its subscriptions), once a message came."""
        self.ready = asyncio.Event()
        self.in_flight = False
        self.task: asyncio.Task[None] | None = None

    def put(self, topic: str, subscription: SubscriptionId, frame: bytes) -> None:
        if len(self.queue) >= self.capacity:
            oldest, _, _ = self.queue.popleft()
            self.counts.dropped[oldest] = self.counts.dropped.get(oldest, 0) + 1
        self.queue.append((topic, subscription, frame))
        self.ready.set()

    def idle(self) -> bool:
        return not self.queue and not self.in_flight


class _Server(FoxgloveServer):
    """``FoxgloveServer`` with a bounded outbox and a sender task per client (see the module's
    docstring; relies on foxglove-websocket 0.1.4's internals)."""

    def __init__(self, host: str, port: int, backlog: int, topics: dict[ChannelId, str],
                 listener: _Listener) -> None:
        super().__init__(host, port, "swarm_nf_ros", logger=_server_logger(),
                         metadata={"ROS_DISTRO": os.environ.get("ROS_DISTRO") or ROS_DISTRO},
                         session_id=str(time.time_ns()),
                         server_kwargs={"compression": None,
                                        "close_timeout": _CLOSE_TIMEOUT_S})
        self.backlog = backlog
        self.topics = topics
        self.set_listener(listener)
        self.outboxes: dict[WebSocketServerProtocol, _Outbox] = {}
        self.clients: list[ClientCounts] = []
        """Every client that connected, in order."""
        self.closing = False
        self._progress = asyncio.Event()

    async def send_message(self, chan_id: ChannelId, timestamp: int, payload: bytes) -> None:
        """Queue the message for every client subscribed to the channel; never waits."""
        self.offer(chan_id, timestamp, payload)

    def offer(self, chan_id: ChannelId, timestamp: int, payload: bytes) -> None:
        if self.closing:
            return
        topic = self.topics[chan_id]
        for client in self._clients:
            sub_id = client.subscriptions_by_channel.get(chan_id)
            box = self.outboxes.get(client.connection)
            if sub_id is not None and box is not None:
                box.state = client
                frame = MessageDataHeader.pack(BinaryOpcode.MESSAGE_DATA, sub_id, timestamp)
                box.put(topic, sub_id, frame + payload)

    async def _handle_connection(self, connection: WebSocketServerProtocol,
                                 path: str = "") -> None:
        # One argument as websockets calls it (the two-argument form is deprecated).
        counts = ClientCounts(len(self.clients) + 1, _address(connection))
        self.clients.append(counts)
        box = _Outbox(connection, counts, self.backlog)
        box.task = asyncio.create_task(self._send_all(box))
        self.outboxes[connection] = box
        try:
            await super()._handle_connection(connection, path or connection.path)
        finally:
            box.task.cancel()
            counts.unsent += len(box.queue)
            box.queue.clear()
            del self.outboxes[connection]
            self._progress.set()

    async def _send_all(self, box: _Outbox) -> None:
        """The client's sender: one message at a time, each waiting for its socket only."""
        while True:
            while not box.queue:
                box.ready.clear()
                await box.ready.wait()
            _topic, sub_id, frame = box.queue.popleft()
            if box.state is not None and sub_id not in box.state.subscriptions:
                continue  # unsubscribed since: a client must not get it
            box.in_flight = True
            try:
                await box.connection.send(frame)
            except ConnectionClosed:
                box.counts.unsent += 1
                return
            finally:
                box.in_flight = False
            box.counts.sent += 1
            self._progress.set()

    async def finish(self) -> None:
        """Stop queueing; let the clients empty their outboxes (for at most :data:`DRAIN_S`,
        less when none takes anything for :data:`_IDLE_S`); abort the connections of those
        that did not; close the others and the server."""
        self.closing = True
        loop = asyncio.get_running_loop()
        end = loop.time() + DRAIN_S
        while loop.time() < end:
            self._progress.clear()  # before the test, so that no progress goes unseen
            if all(b.idle() for b in self.outboxes.values()):
                break
            try:
                await asyncio.wait_for(self._progress.wait(), min(_IDLE_S, end - loop.time()))
            except TimeoutError:
                break
        for box in list(self.outboxes.values()):
            if not box.idle():
                box.counts.unsent += len(box.queue)
                box.queue.clear()
                if box.task is not None:
                    box.task.cancel()
                box.connection.transport.abort()
        self.close()
        await self.wait_closed()


def _address(connection: WebSocketServerProtocol) -> str:
    remote = connection.remote_address
    return f"{remote[0]}:{remote[1]}" if isinstance(remote, tuple) else str(remote)


class _Listener(FoxgloveServerListener):
    """The topics some client is subscribed to (called on the server's loop; the node reconciles
    its subscriptions on its own timer)."""

    def __init__(self, topics: dict[ChannelId, str]) -> None:
        self.topics = topics
        self.lock = threading.Lock()
        self._wanted: set[str] = set()

    def on_subscribe(self, server: FoxgloveServer, channel_id: ChannelId) -> None:
        with self.lock:
            self._wanted.add(self.topics[channel_id])

    def on_unsubscribe(self, server: FoxgloveServer, channel_id: ChannelId) -> None:
        with self.lock:
            self._wanted.discard(self.topics[channel_id])

    def wanted(self) -> set[str]:
        with self.lock:
            return set(self._wanted)


class _ServerThread:
    """The server's asyncio loop, in a daemon thread (the process never waits for it)."""

    def __init__(self, settings: BridgeSettings, channels: dict[str, tuple[str, str]]) -> None:
        self.loop = asyncio.new_event_loop()
        self.topics = {ChannelId(k): topic for k, topic in enumerate(channels)}
        self.listener = _Listener(self.topics)
        self._stopped = False
        started: concurrent.futures.Future[_Server] = concurrent.futures.Future()
        self._thread = threading.Thread(
            target=self._run, args=(settings, channels, started), name="foxglove_server",
            daemon=True)
        self._thread.start()
        try:
            self.server = started.result(timeout=_START_S)
        except concurrent.futures.TimeoutError:
            raise SwarmNfError(f"foxglove_bridge: the server did not start within "
                               f"{_START_S:g} s") from None
        self.port = int(self._opened.sockets[0].getsockname()[1])

    def _run(self, settings: BridgeSettings, channels: dict[str, tuple[str, str]],
             started: concurrent.futures.Future[_Server]) -> None:
        asyncio.set_event_loop(self.loop)
        try:
            self.loop.run_until_complete(self._start(settings, channels, started))
        except BaseException as exc:  # noqa: BLE001 - handed to the constructor
            started.set_exception(exc)
            self.loop.close()
            return
        self.loop.run_forever()
        self.loop.close()

    async def _start(self, settings: BridgeSettings, channels: dict[str, tuple[str, str]],
                     started: concurrent.futures.Future[_Server]) -> None:
        server = _Server(settings.address, settings.port, settings.backlog, self.topics,
                         self.listener)
        for topic, (schema_name, schema) in channels.items():
            await server.add_channel({"topic": topic, "encoding": "cdr",
                                      "schemaName": schema_name, "schema": schema,
                                      "schemaEncoding": "ros2msg"})
        server.start()
        # The library's task ends, without opening, if it cannot listen.
        opened = asyncio.ensure_future(server.wait_opened())
        await asyncio.wait({opened, server._task}, return_when=asyncio.FIRST_COMPLETED)
        if not opened.done():
            opened.cancel()
            exc = server._task.exception()
            raise SwarmNfError(
                f"foxglove_bridge: cannot listen on {settings.address}:{settings.port}: "
                f"{describe_os_error(exc) if exc else 'the server ended'}")
        self._opened = opened.result()
        started.set_result(server)

    def offer(self, chan_id: ChannelId, payload: bytes) -> None:
        """From any thread: queue the message for the subscribed clients (nothing once
        stopped)."""
        if self._stopped:
            return
        self.loop.call_soon_threadsafe(self.server.offer, chan_id, time.time_ns(), payload)

    def wait_queued(self, timeout_s: float) -> bool:
        """Wait until the loop has run every :meth:`offer` made so far (it runs them in order);
        False after ``timeout_s``."""
        async def nothing() -> None:
            return None

        try:
            asyncio.run_coroutine_threadsafe(nothing(), self.loop).result(timeout=timeout_s)
        except concurrent.futures.TimeoutError:
            return False
        return True

    def stop(self) -> bool:
        """Finish and stop the loop (once); False if that took longer than :data:`_STOP_S`."""
        if self._stopped:
            return True
        self._stopped = True
        done = asyncio.run_coroutine_threadsafe(self.server.finish(), self.loop)
        try:
            done.result(timeout=_STOP_S)
        except concurrent.futures.TimeoutError:
            return False
        finally:
            self.loop.call_soon_threadsafe(self.loop.stop)
        self._thread.join(timeout=_STOP_S)
        return True


class FoxgloveBridge(Node):
    """Serves the run's topics to Foxglove clients; ``done`` completes after the run's end."""

    def __init__(
        self,
        *,
        context: Any = None,
        parameter_overrides: Sequence[Parameter] | None = None,
    ) -> None:
        super().__init__(FOXGLOVE_BRIDGE_NODE, context=context,
                         parameter_overrides=list(parameter_overrides or []))
        self.settings: BridgeSettings = read_bridge_settings(self)
        s = self.settings
        self._topics = {topic: (cls, qos) for topic, cls, qos in
                        system_topics(s.scenario.world.n_agents)}
        self._serving = _ServerThread(s, {
            topic: (_type_name(cls), definition_text(_type_name(cls)))
            for topic, (cls, _qos) in self._topics.items()})
        self.port = self._serving.port
        self._channel = {topic: k for k, topic in self._serving.topics.items()}
        self.forwarded: dict[str, int] = {}
        self.lost: dict[str, int] = {}
        """Messages DDS reported lost to the bridge's best-effort readers, per topic."""
        self._subs: dict[str, Subscription] = {}
        self.done: Future = Future()
        self._ended_at: float | None = None
        self._last_message_at = time.monotonic()
        self.create_subscription(DiagnosticArray, EPISODE, self._on_event, EVENT_QOS)
        self.create_timer(_RECONCILE_S, self._reconcile)
        self.get_logger().info(
            f"Foxglove WebSocket server on ws://{s.address}:{self.port} "
            f"({len(self._channel)} channels)")

    @property
    def error(self) -> str | None:
        return None

    def client_counts(self) -> list[ClientCounts]:
        """Every client that connected so far (the server's loop updates them)."""
        return list(self._serving.server.clients)

    def wanted(self) -> set[str]:
        """The topics some client is subscribed to now."""
        return self._serving.listener.wanted()

    def wait_queued(self, timeout_s: float) -> bool:
        """Wait until the server has queued for its clients (or dropped) every message
        :meth:`forward` handed it so far; False after ``timeout_s``."""
        return self._serving.wait_queued(timeout_s)

    def subscribers(self, topic: str) -> int:
        """How many connected clients are subscribed to ``topic`` now."""
        chan_id = self._channel[topic]
        return sum(chan_id in c.subscriptions_by_channel for c in self._serving.server._clients)

    def outbox_idle(self, client: int | None = None) -> bool:
        """True when every connected client's outbox (or that of the ``client``-th to connect)
        is empty and nothing is being sent to it."""
        return all(b.idle() for b in list(self._serving.server.outboxes.values())
                   if client is None or b.counts.number == client)

    def _reconcile(self) -> None:
        """Subscribe to what clients want, drop what none wants; end after the run."""
        wanted = self.wanted()
        for topic in wanted - self._subs.keys():
            cls, _qos = self._topics[topic]
            keep = topic in (MARKERS, EPISODE)
            self._subs[topic] = self.create_subscription(
                cls, topic, partial(self.forward, topic), _KEPT if keep else _LOSSY,
                raw=True, event_callbacks=SubscriptionEventCallbacks(
                    message_lost=partial(self._on_lost, topic)),
            )
        for topic in self._subs.keys() - wanted:
            self.destroy_subscription(self._subs.pop(topic))
        if (self._ended_at is not None and not self.done.done()
                and time.monotonic() - max(self._ended_at, self._last_message_at) > _GRACE_S):
            self.on_shutdown()

    def forward(self, topic: str, data: bytes) -> None:
        """Hand a message of ``topic`` (its CDR bytes) to the server; never waits."""
        self._serving.offer(self._channel[topic], data)
        self.forwarded[topic] = self.forwarded.get(topic, 0) + 1
        self._last_message_at = time.monotonic()

    def _on_lost(self, topic: str, status: Any) -> None:
        self.lost[topic] = status.total_count

    def _on_event(self, msg: DiagnosticArray) -> None:
        try:
            _, event = convert.event_from_msg(msg)
        except EventError:
            return
        if isinstance(event, (RunFinished, RunAborted)) and self._ended_at is None:
            self._ended_at = time.monotonic()

    def summary(self) -> str:
        """The closing log line: clients served, messages forwarded, lost, dropped."""
        clients = self.client_counts()

        def listed(counts: dict[str, int]) -> str:
            return ", ".join(f"{t}: {n}" for t, n in sorted(counts.items()))

        lost = sum(self.lost.values())
        dropped = sum(c.total_dropped for c in clients)
        by_topic: dict[str, int] = {}
        for c in clients:
            for t, n in dict(c.dropped).items():  # a copy: the loop may still be running
                by_topic[t] = by_topic.get(t, 0) + n
        per_client = "; ".join(f"client {c.number} at {c.address}: {c.total_dropped}"
                               for c in clients)
        unsent = sum(c.unsent for c in clients)
        return (f"served {len(clients)} client(s); "
                f"forwarded {sum(self.forwarded.values())} message(s) "
                f"({listed(self.forwarded) or '-'}); "
                f"lost to the bridge: {lost}" + (f" ({listed(self.lost)})" if lost else "")
                + f"; dropped for slow clients: {dropped}"
                + (f" ({per_client}; by topic: {listed(by_topic)})" if dropped else "")
                + (f"; unsent when a connection ended: {unsent}" if unsent else ""))

    def ready_to_exit(self) -> bool:
        return True

    def on_shutdown(self) -> None:
        if not self.done.done():
            if not self._serving.stop():
                self.get_logger().warning(
                    f"the server did not close within {_STOP_S:g} s; the process ends without it")
            self.get_logger().info(self.summary())
            self.done.set_result(None)

    def destroy_node(self) -> None:
        self._serving.stop()
        super().destroy_node()


def main(argv: Sequence[str] | None = None, *, hard_exit: bool = False) -> int:
    parser = argparse.ArgumentParser(
        prog="foxglove_bridge",
        description="Serve the run's topics over the Foxglove WebSocket protocol. ROS "
        "parameters after --ros-args: scenario/config/overrides (for the agent count), port, "
        "address, backlog.",
    )
    return node_main(parser, argv, lambda _args: (FoxgloveBridge, "foxglove_bridge"),
                     hard_exit=hard_exit)


def script() -> None:
    sys.exit(main(hard_exit=True))


if __name__ == "__main__":
    script()
