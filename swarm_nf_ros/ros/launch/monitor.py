"""The episode events followed live on /swarm/episode (benchmarks/bench_netns.py)."""

from __future__ import annotations

import time
from typing import Any

from swarm_nf_ros.progress import episode_progress
from swarm_nf_ros.ros.events import EventError
from swarm_nf_ros.ros.launch.report import RunLog

__all__ = ["EventMonitor"]


class EventMonitor:
    """Follows /swarm/episode live in a context of its own into a :class:`RunLog` (for a
    benchmark whose monitor runs on another host than the world). An event counts only while
    the graph shows the world as the topic's only publisher: messages carry no publisher
    identity (docs/security.md). ``swarm-nf run`` reads the world's own record instead."""

    def __init__(self, domain_id: int, episodes: int, progress: bool, name: str) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.context import Context
        from rclpy.node import Node

        from swarm_nf_ros.ros.runtime import make_executor
        from swarm_nf_ros.ros.topics import EPISODE, EVENT_QOS

        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = Node("swarm_nf_monitor", context=self.context)
        self.node.create_subscription(DiagnosticArray, EPISODE, self._on_event, EVENT_QOS)
        self.executor = make_executor(self.context)
        self.executor.add_node(self.node)
        self.log = RunLog(episode_progress(episodes, name) if progress else None)
        self.ignored = 0
        """Events that came while another node than the world published on the topic."""

    def _on_event(self, msg: Any) -> None:
        from swarm_nf_ros.ros.convert import event_from_msg
        from swarm_nf_ros.ros.policy import WORLD
        from swarm_nf_ros.ros.topics import EPISODE

        writers = [(i.node_namespace, i.node_name)
                   for i in self.node.get_publishers_info_by_topic(EPISODE)]
        if writers != [WORLD]:
            self.ignored += 1
            return
        try:
            _, event = event_from_msg(msg)
        except EventError as exc:
            self.node.get_logger().warning(f"ignored episode event: {exc}",
                                           throttle_duration_sec=5.0)
            return
        self.log.on_event(event, time.monotonic())

    def spin_once(self, timeout_s: float) -> None:
        self.executor.spin_once(timeout_sec=timeout_s)

    def close(self) -> None:
        import rclpy

        self.log.close()
        self.executor.remove_node(self.node)
        self.node.destroy_node()
        self.executor.shutdown()
        rclpy.try_shutdown(context=self.context)
