"""``foxglove_bridge``: the run's topics, live, over the Foxglove WebSocket protocol.

``swarm-nf run --foxglove [PORT]`` starts it as a process of its own. It serves every topic the
recorder records (:func:`swarm_nf_ros.ros.recorder.system_topics`) as ``foxglove_bridge`` does:
one channel per topic, ``cdr`` encoding, the same ``ros2msg`` schema text as the bag
(:mod:`swarm_nf_ros.bag.msgdefs`), the CDR bytes forwarded as DDS delivered them. The protocol
is foxglove-sdk's server (bound to 127.0.0.1 unless ``address`` says otherwise).

It never holds up the lockstep:

- it subscribes to a topic only while a client is subscribed to its channel, so with no client
  it reads nothing but the episode events (``benchmarks/bench_foxglove.py`` measures the rate
  with and without it);
- its readers of the per-step topics are best effort: a bridge that falls behind loses
  messages (DDS reports them; they are counted), and no writer waits for it or resends to it;
  the markers and the episode events are read reliably, transient-local, so a client that
  subscribes late still gets the arena;
- handing a message to the server never blocks: the server queues at most ``backlog`` messages
  per client and drops that client's oldest when a client does not read (foxglove-sdk logs it
  once per client, "outbox for client ... full", and the bridge counts those clients; the SDK
  does not say how many messages it dropped).

It ends with the run (its episode events), logging what it forwarded and what was lost.
"""

from __future__ import annotations

import argparse
import logging
import sys
import threading
import time
from collections.abc import Sequence
from functools import partial
from typing import Any

import foxglove
from foxglove.websocket import ChannelView, Client, ServerListener
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.subscription import Subscription
from rclpy.task import Future

from swarm_nf_ros.bag.msgdefs import definition_text
from swarm_nf_ros.ros import convert
from swarm_nf_ros.ros.events import EventError, RunAborted, RunFinished
from swarm_nf_ros.ros.params import BridgeSettings, read_bridge_settings
from swarm_nf_ros.ros.recorder import system_topics
from swarm_nf_ros.ros.runtime import node_main
from swarm_nf_ros.ros.topics import EPISODE, EVENT_QOS, MARKERS

__all__ = ["FoxgloveBridge", "main"]

_GRACE_S = 0.5
_RECONCILE_S = 0.05
_OVERFLOW_LOGGER = "foxglove.websocket.connected_client.send_lossy"
_LOSSY = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                    reliability=ReliabilityPolicy.BEST_EFFORT,
                    durability=DurabilityPolicy.VOLATILE)
_KEPT = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                   reliability=ReliabilityPolicy.RELIABLE,
                   durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""The markers and the episode events: few, and a late client wants the latest."""


def _type_name(cls: type) -> str:
    return f"{cls.__module__.split('.')[0]}/msg/{cls.__name__}"


class _Overflows(logging.Handler):
    """Counts the clients whose outbox the server reported full (it then drops their oldest)."""

    def __init__(self) -> None:
        super().__init__(logging.INFO)
        self.clients: set[str] = set()

    def emit(self, record: logging.LogRecord) -> None:
        text = record.getMessage()
        if "full" in text:
            self.clients.add(text.removeprefix("outbox for client ").removesuffix(" full"))


class _Listener(ServerListener):
    """foxglove-sdk's server listener: counts the clients subscribed to each channel (called
    from the server's threads; the node reconciles its subscriptions on its own timer)."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.subscribed: dict[str, int] = {}
        self.clients: set[int] = set()

    def on_subscribe(self, client: Client, channel: ChannelView) -> None:
        with self.lock:
            self.subscribed[channel.topic] = self.subscribed.get(channel.topic, 0) + 1
            self.clients.add(client.id)

    def on_unsubscribe(self, client: Client, channel: ChannelView) -> None:
        with self.lock:
            self.subscribed[channel.topic] = max(0, self.subscribed.get(channel.topic, 0) - 1)

    def wanted(self) -> set[str]:
        with self.lock:
            return {t for t, n in self.subscribed.items() if n > 0}


class FoxgloveBridge(Node):
    """Serves the run's topics to Foxglove clients; ``done`` completes after the run's end."""

    def __init__(
        self,
        *,
        context: Any = None,
        parameter_overrides: Sequence[Parameter] | None = None,
    ) -> None:
        super().__init__("foxglove_bridge", context=context,
                         parameter_overrides=list(parameter_overrides or []))
        self.settings: BridgeSettings = read_bridge_settings(self)
        s = self.settings
        self.overflows = _Overflows()
        logging.getLogger(_OVERFLOW_LOGGER).addHandler(self.overflows)
        foxglove.set_log_level("INFO")
        self._topics = {topic: (cls, qos) for topic, cls, qos in
                        system_topics(s.scenario.world.n_agents)}
        self.channels = {
            topic: foxglove.Channel(topic, message_encoding="cdr", schema=foxglove.Schema(
                name=_type_name(cls), encoding="ros2msg",
                data=definition_text(_type_name(cls)).encode()))
            for topic, (cls, _qos) in self._topics.items()
        }
        self.listener = _Listener()
        self.server = foxglove.start_server(
            name="swarm_nf_ros", host=s.address, port=s.port, server_listener=self.listener,
            message_backlog_size=s.backlog)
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
            f"Foxglove WebSocket server on ws://{s.address}:{self.server.port} "
            f"({len(self.channels)} channels)")

    @property
    def error(self) -> str | None:
        return None

    def _reconcile(self) -> None:
        """Subscribe to what clients want, drop what none wants; end after the run."""
        wanted = self.listener.wanted()
        for topic in wanted - self._subs.keys():
            cls, _qos = self._topics[topic]
            keep = topic in (MARKERS, EPISODE)
            self._subs[topic] = self.create_subscription(
                cls, topic, partial(self._forward, self.channels[topic], topic),
                _KEPT if keep else _LOSSY, raw=True,
                event_callbacks=SubscriptionEventCallbacks(
                    message_lost=partial(self._on_lost, topic)),
            )
        for topic in self._subs.keys() - wanted:
            self.destroy_subscription(self._subs.pop(topic))
        if (self._ended_at is not None and not self.done.done()
                and time.monotonic() - max(self._ended_at, self._last_message_at) > _GRACE_S):
            self.on_shutdown()

    def _forward(self, channel: Any, topic: str, data: bytes) -> None:
        channel.log(data, log_time=time.time_ns())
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
        lost = sum(self.lost.values())
        return (f"served {len(self.listener.clients)} client(s); forwarded "
                f"{sum(self.forwarded.values())} message(s) "
                f"({', '.join(f'{t}: {n}' for t, n in sorted(self.forwarded.items())) or '-'}); "
                f"lost to the bridge: {lost}"
                + (f" ({', '.join(f'{t}: {n}' for t, n in sorted(self.lost.items()))})"
                   if lost else "")
                + f"; clients whose outbox overflowed (their oldest dropped): "
                f"{len(self.overflows.clients)}")

    def ready_to_exit(self) -> bool:
        return True

    def on_shutdown(self) -> None:
        if not self.done.done():
            logging.getLogger(_OVERFLOW_LOGGER).removeHandler(self.overflows)
            self.get_logger().info(self.summary())
            # The server's stop waits for every client to close, which a client that does not
            # read never does: it stops in the background, and the process ends without it.
            threading.Thread(target=self.server.stop, daemon=True).start()
            self.done.set_result(None)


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
