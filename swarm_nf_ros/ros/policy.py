"""The publisher policy: which node may publish on each topic of a run. No rclpy.

A run's topics each have one rightful publisher (the topic table in README.md):

- ``/clock``, ``/swarm/poses``, ``/swarm/episode``, ``/swarm/markers`` and every
  ``/agent_<i>/reward``: the node ``world`` in namespace ``/`` (on ``/swarm/markers`` with two
  writers: the arena's, transient-local, and the agents');
- ``/agent_<i>/action`` and ``/agent_<i>/diagnostics``: the node ``agent_<i>`` in namespace
  ``/agent_<i>``;
- ``/recorder/progress``: the node ``recorder`` in namespace ``/``.

Each node asks the ROS graph who publishes on the topics it reads
(``get_publishers_info_by_topic``) and hands the answer to :meth:`PublisherPolicy.judge`. Any
other publisher is *foreign*: a node of another name, a second publisher of the rightful node's
name (another run on the same domain, or a node impersonating it), or a DDS participant that never
announced a ROS node name. A name the graph has not resolved yet (the graph learns an endpoint a
moment before the name of its node) is *pending* until ``settled``. What a node does with a
foreign publisher (the world stops the run, unless ``allow_foreign_publishers``) is the node's;
docs/security.md has the threat model.

An agent's new process under ``swarm-nf run --respawn`` is no exception: it is started only once
its predecessor has left the graph, so the policy never allows two writers of one agent. The
world also checks that a new writer is the process the launcher started (:func:`gid_pid`).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from swarm_nf_ros.ros.names import (
    CLOCK,
    EPISODE,
    POSES,
    RECORDER_PROGRESS,
    action_topic,
    agent_name,
    agent_namespace,
    agent_topic,
    diagnostics_topic,
    reward_topic,
)

__all__ = [
    "FOREIGN_PUBLISHERS_KEY",
    "RECORDER",
    "UNKNOWN_NAME",
    "UNKNOWN_NAMESPACE",
    "WORLD",
    "Foreign",
    "NodeId",
    "PublisherPolicy",
    "Verdict",
    "agent_node_id",
    "describe_node",
    "gid_pid",
]

MARKERS = "/swarm/markers"
"""The world's visualization markers (where the world publishes them)."""

NodeId = tuple[str, str]
"""(namespace, name) of a node, as the ROS graph reports it."""

WORLD: NodeId = ("/", "world")
RECORDER: NodeId = ("/", "recorder")
FOREIGN_PUBLISHERS_KEY = "swarm_nf.foreign_publishers"
"""The bag's custom metadata entry naming the foreign publishers the recorder saw (JSON list)."""
UNKNOWN_NAME = "_NODE_NAME_UNKNOWN_"
UNKNOWN_NAMESPACE = "_NODE_NAMESPACE_UNKNOWN_"
"""What the graph reports for an endpoint whose node name it does not (yet) know."""


def gid_pid(gid: bytes) -> int:
    """The low 16 bits of the process id that Fast DDS (2.14) writes into bytes 4-5 of every
    GUID prefix, so of every endpoint GID the graph reports. It is not authentication (a
    participant's prefix can be configured), only a check that a writer is in the process the
    launcher started; a node uses it only after finding its own pid in its own GID."""
    return int.from_bytes(gid[4:6], "little")


def agent_node_id(index: int) -> NodeId:
    return agent_namespace(index), agent_name(index)


def describe_node(node: NodeId) -> str:
    """``/agent_0/agent_0``, ``/world``: a node's fully qualified name."""
    namespace, name = node
    return f"{namespace.rstrip('/')}/{name}"


@dataclass(frozen=True)
class Foreign:
    """A publisher the policy does not allow on ``topic``."""

    topic: str
    namespace: str
    name: str
    allowed: NodeId
    duplicate: bool = False
    """The rightful node's name, on a second publisher."""
    unstarted: bool = False
    """The rightful node's name, on a new writer in a process the launcher did not start."""

    @property
    def unnamed(self) -> bool:
        return self.name == UNKNOWN_NAME

    def describe(self) -> str:
        """One line: the topic and the foreign node's name and namespace."""
        if self.unnamed:
            return (f"{self.topic}: foreign publisher of a DDS participant that announced no "
                    f"ROS node name (only {describe_node(self.allowed)} may publish there)")
        if self.unstarted:
            return (f"{self.topic}: a new publisher from a node named {self.name!r} in "
                    f"namespace {self.namespace!r} in a process the launcher did not start "
                    "(only a dead agent's new process may take its place)")
        if self.duplicate:
            return (f"{self.topic}: a second publisher from a node named {self.name!r} in "
                    f"namespace {self.namespace!r} (another run on this domain, or a node "
                    "impersonating it)")
        return (f"{self.topic}: foreign publisher: node {self.name!r} in namespace "
                f"{self.namespace!r} (only {describe_node(self.allowed)} may publish there)")


@dataclass(frozen=True)
class Verdict:
    """What the graph says of one topic's publishers."""

    foreign: tuple[Foreign, ...] = ()
    pending: bool = False
    """Some publisher's node name is not resolved yet (and the caller did not settle it)."""

    @property
    def ok(self) -> bool:
        return not self.foreign and not self.pending


@dataclass(frozen=True)
class PublisherPolicy:
    """The rightful publisher of every topic of a run with ``n_agents`` agents."""

    n_agents: int

    def allowed(self, topic: str) -> NodeId | None:
        """The one node that may publish on ``topic``; None for a topic outside the run."""
        if topic in (CLOCK, POSES, EPISODE, MARKERS):
            return WORLD
        if topic == RECORDER_PROGRESS:
            return RECORDER
        parsed = agent_topic(topic)
        if parsed is None or not 0 <= parsed[0] < self.n_agents:
            return None
        index, leaf = parsed
        return WORLD if topic == reward_topic(index) else agent_node_id(index)

    def writers(self, topic: str) -> int:
        """How many publishers the rightful node has on ``topic``."""
        return 2 if topic == MARKERS else 1

    def topics(self) -> tuple[str, ...]:
        """Every topic of the run."""
        out = [CLOCK, POSES, EPISODE, MARKERS, RECORDER_PROGRESS]
        for i in range(self.n_agents):
            out += [reward_topic(i), action_topic(i), diagnostics_topic(i)]
        return tuple(out)

    def world_reads(self, recorded: bool) -> tuple[str, ...]:
        """The topics the world reads: every action, and the recorder's progress."""
        return tuple(action_topic(i) for i in range(self.n_agents)) + (
            (RECORDER_PROGRESS,) if recorded else ())

    def agent_reads(self, index: int) -> tuple[str, ...]:
        """The topics agent ``index`` reads."""
        return POSES, reward_topic(index), EPISODE

    def judge(self, topic: str, publishers: Iterable[NodeId], *, settled: bool = False) -> Verdict:
        """The foreign publishers among ``publishers`` (every publisher the graph shows on
        ``topic``, one entry each). With ``settled``, an unnamed one is foreign; otherwise it
        makes the verdict pending."""
        allowed = self.allowed(topic)
        if allowed is None:
            raise ValueError(f"{topic}: not a topic of the run")
        foreign: list[Foreign] = []
        pending = False
        rightful, writers = 0, self.writers(topic)
        for namespace, name in publishers:
            if (namespace, name) == allowed:
                rightful += 1
                if rightful > writers:
                    foreign.append(Foreign(topic, namespace, name, allowed, duplicate=True))
            elif name == UNKNOWN_NAME and not settled:
                pending = True
            else:
                foreign.append(Foreign(topic, namespace, name, allowed))
        return Verdict(tuple(foreign), pending)

    def judge_all(
        self, publishers_of: dict[str, Sequence[NodeId]], *, settled: bool = False
    ) -> Verdict:
        """:meth:`judge` over several topics at once."""
        foreign: list[Foreign] = []
        pending = False
        for topic, publishers in publishers_of.items():
            verdict = self.judge(topic, publishers, settled=settled)
            foreign += verdict.foreign
            pending = pending or verdict.pending
        return Verdict(tuple(foreign), pending)
