"""The world node's ``/swarm/markers``: the scene (:mod:`swarm_nf_ros.ros.scene`) as
``visualization_msgs/MarkerArray``, published as CDR bytes (:func:`convert.markers_cdr`).

Two writers share the topic: the arena's, once per episode with :data:`SCENE_QOS` (depth 1,
transient-local: a viewer that joins late still gets it), and the agents', every
``marker_every`` steps and at an episode's end with the step QoS. Both are stamped with the
step's sim time. The agents' frames go out after the step's poses and /clock, so no agent waits
for them; ``marker_every: 0`` sends none.
"""

from __future__ import annotations

from collections.abc import Sequence

from rclpy.node import Node
from rclpy.publisher import Publisher
from visualization_msgs.msg import MarkerArray

from swarm_nf_ros.config import ScenarioConfig
from swarm_nf_ros.ros import convert
from swarm_nf_ros.ros.events import AgentArrived, EpisodeEnded, EpisodeStarted, Event
from swarm_nf_ros.ros.scene import Scene
from swarm_nf_ros.ros.topics import MARKERS, SCENE_QOS, STEP_QOS

__all__ = ["MarkerPublisher"]

_CONSTANT = frozenset({"band"})
"""Namespaces whose points never change (the rings: relative to the agent)."""


class MarkerPublisher:
    """Follows the world's outputs and publishes their markers."""

    def __init__(self, node: Node, scenario: ScenarioConfig, every: int) -> None:
        self.scene = Scene(scenario.world, scenario.rewards)
        self.every = every
        self.arena_pub: Publisher = node.create_publisher(MarkerArray, MARKERS, SCENE_QOS)
        self.frame_pub: Publisher = node.create_publisher(MarkerArray, MARKERS, STEP_QOS)
        self._arena = self.scene.arena()
        self._step = 0
        self._last: tuple[int, Sequence[tuple[float, float]]] | None = None
        """The latest state not drawn yet: (stamp, positions)."""
        self.frames = 0
        """Frames of the agents published so far."""

    @property
    def publishers(self) -> list[Publisher]:
        return [self.arena_pub, self.frame_pub]

    def on_event(self, ns: int, event: Event) -> None:
        if isinstance(event, EpisodeStarted):
            self.scene.start_episode()
            self._step = 0
            self.arena_pub.publish(convert.markers_cdr(ns, self._arena))
        elif isinstance(event, AgentArrived):
            self.scene.arrived(event.agent)
        elif isinstance(event, EpisodeEnded) and self._last is not None and self.every:
            self._publish(*self._last)  # the episode's last step, drawn whatever its number

    def on_state(self, ns: int, positions: Sequence[tuple[float, float]]) -> None:
        self.scene.step(positions)
        if self.every and self._step % self.every == 0:
            self._publish(ns, positions)
        else:
            self._last = (ns, positions)
        self._step += 1

    def _publish(self, ns: int, positions: Sequence[tuple[float, float]]) -> None:
        self.frame_pub.publish(convert.markers_cdr(ns, self.scene.frame(positions), _CONSTANT))
        self._last = None
        self.frames += 1
