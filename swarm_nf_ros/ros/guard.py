"""A node's watch over who publishes on the topics it reads (the policy of
:mod:`swarm_nf_ros.ros.policy`, asked of the ROS graph).

Three checks, each cheap where nothing is wrong:

- **per message** (:meth:`PublisherGuard.admit`): a subscription that is matched with more than
  its one rightful publisher asks the graph before it lets the message through. A foreign
  publisher is therefore caught on its first message, before that message is used, whenever the
  graph already knows it (DDS matches the writer, and the graph learns of it, before its data
  arrives). While a publisher's node name is not resolved yet, the topic's messages are held
  (in order) for at most :data:`RESOLVE_S`; then the unnamed publisher is foreign. A topic
  whose extra publishers were tolerated (``allow``) is asked again only when their number
  changes;
- **every second** (:meth:`PublisherGuard.poll`) and **at every episode** (:meth:`check_all`):
  every topic the node reads, which also catches a publisher that replaced the rightful one.

A foreign publisher is reported once (``on_foreign``); unless ``allow`` is set, the guard then
stops: it lets nothing more through, and the node stops the run. With ``allow`` it is logged,
counted in :attr:`PublisherGuard.foreign` and what was held goes through.
"""

from __future__ import annotations

import time
import json
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

from rclpy.node import Node

from swarm_nf_ros.ros.policy import Foreign, NodeId, PublisherPolicy

__all__ = ["CHECK_PERIOD_S", "RESOLVE_S", "PublisherGuard", "write_node_report"]

RESOLVE_S = 2.0
"""How long a publisher may stay without a resolved node name before it counts as foreign."""
CHECK_PERIOD_S = 1.0
"""How often every topic a node reads is checked."""


class PublisherGuard:
    """See the module docstring. ``topics``: what the node reads."""

    def __init__(
        self,
        node: Node,
        policy: PublisherPolicy,
        topics: Sequence[str],
        *,
        allow: bool,
        on_foreign: Callable[[Foreign], None],
    ) -> None:
        self._node = node
        self.policy = policy
        self.topics = tuple(topics)
        self.allow = allow
        self._on_foreign = on_foreign
        self.foreign: dict[str, Foreign] = {}
        """Every foreign publisher seen, by its one-line description."""
        self.stopped = False
        """A foreign publisher was found and ``allow`` is not set: nothing goes through."""
        self._held: dict[str, list[Callable[[], None]]] = {}
        self._pending_since: dict[str, float] = {}
        self._checked_at = -CHECK_PERIOD_S
        self._cleared: dict[str, int] = {}
        """Topics cleared with more than one publisher, and with how many."""
        self.retired: set[bytes] = set()
        """Endpoint GIDs of dead processes that the graph may still show for a while (an
        agent's predecessor under respawn): not counted."""

    def publishers(self, topic: str) -> list[NodeId]:
        return [(i.node_namespace, i.node_name)
                for i in self._node.get_publishers_info_by_topic(topic)
                if bytes(i.endpoint_gid) not in self.retired]

    def admit(self, topic: str, publisher_count: int, deliver: Callable[[], None]) -> None:
        """Let one message of ``topic`` through (``deliver()``) unless its publishers are in
        doubt; ``publisher_count``: the subscription's matched publishers."""
        if self.stopped:
            return
        held = self._held.get(topic)
        if held is not None:
            held.append(deliver)
            return
        writers = self.policy.writers(topic)
        if publisher_count <= writers or self._cleared.get(topic) == publisher_count:
            deliver()
            return
        if self._clear(topic, time.monotonic()):
            self._cleared[topic] = publisher_count  # tolerated: not asked again per message
            deliver()
        elif not self.stopped:
            self._held[topic] = [deliver]

    def poll(self) -> None:
        """Called often (a node's timer): resolve held topics; every :data:`CHECK_PERIOD_S`,
        check every topic."""
        if self.stopped:
            return
        now = time.monotonic()
        for topic in list(self._held):
            if self._clear(topic, now):
                self._release(topic)
        if now - self._checked_at >= CHECK_PERIOD_S:
            self.check_all(now)

    def check_all(self, now: float | None = None, *, settle: bool = False) -> bool:
        """Check every topic the node reads now; True if every one is clear (no foreign
        publisher stopped the guard, and no name is pending). ``settle``: a publisher whose
        name is not resolved yet is foreign now (a last check, before a bag is closed)."""
        now = time.monotonic() if now is None else now
        self._checked_at = now
        clear = True
        for topic in self.topics:
            if self.stopped:
                return False
            clear = self._clear(topic, now, settle) and clear
        return clear and not self.stopped

    def report(self, foreign: Foreign) -> bool:
        """Report a foreign publisher (once); False if the guard has stopped for it."""
        line = foreign.describe()
        if line not in self.foreign:
            self.foreign[line] = foreign
            if not self.allow:
                self.stopped = True
                self._held.clear()
            self._on_foreign(foreign)
        return not self.stopped

    def _clear(self, topic: str, now: float, settle: bool = False) -> bool:
        """Whether ``topic``'s messages may go through now (foreign ones reported)."""
        since = self._pending_since.get(topic)
        verdict = self.policy.judge(
            topic, self.publishers(topic),
            settled=settle or (since is not None and now - since >= RESOLVE_S))
        if verdict.pending:
            self._pending_since.setdefault(topic, now)
        else:
            self._pending_since.pop(topic, None)
        for foreign in verdict.foreign:
            if not self.report(foreign):
                return False
        return not verdict.pending

    def _release(self, topic: str) -> None:
        for deliver in self._held.pop(topic, []):
            if self.stopped:
                return
            deliver()


def write_node_report(path: str, foreign: Sequence[str], refused: Mapping[str, int]) -> None:
    """A node's ``report_file``: the foreign publishers it saw and the messages it refused per
    topic (``swarm-nf run`` gathers them into run.json). Nothing is written for an empty path."""
    if path:
        Path(path).write_text(json.dumps(
            {"foreign_publishers": list(foreign), "refused": dict(refused)}, indent=1))
