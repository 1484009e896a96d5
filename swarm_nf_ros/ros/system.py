"""The whole system in one process: the world, every agent and optionally the recorder, on one
executor in a context of their own (``swarm-nf run --in-process`` and the tests use it)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import rclpy
from rclpy.context import Context
from rclpy.executors import Executor
from rclpy.parameter import Parameter

from swarm_nf_ros.ros.agent_node import AgentNode
from swarm_nf_ros.ros.recorder import RecorderNode
from swarm_nf_ros.ros.runtime import make_executor, spin_until
from swarm_nf_ros.ros.world_node import WorldNode

__all__ = ["InProcessRun", "run_in_process"]


@dataclass
class InProcessRun:
    """The nodes of one run on one executor, in their own context."""

    context: Context
    executor: Executor
    world: WorldNode
    agents: list[AgentNode] = field(default_factory=list)
    recorder: RecorderNode | None = None

    def nodes(self) -> list[AgentNode | WorldNode | RecorderNode]:
        """The agents, the world and the recorder, as :meth:`close` destroys them."""
        return [*self.agents, self.world, *([self.recorder] if self.recorder else [])]

    def finished(self) -> bool:
        """Every node is done: the world has ended the run and the recorder closed its bag."""
        return all(node.done.done() for node in self.nodes())

    def spin(self, timeout_s: float | None = None) -> bool:
        """Spin until :meth:`finished` or ``timeout_s`` passes; returns :meth:`finished`."""
        return spin_until(self.executor, self.finished, timeout_s)

    def close(self) -> None:
        """Finalise the bag, destroy every node, shut the context down."""
        if self.recorder is not None:
            self.recorder.on_shutdown()
        for node in self.nodes():
            self.executor.remove_node(node)
            node.destroy_node()
        self.executor.shutdown()
        rclpy.try_shutdown(context=self.context)


def run_in_process(
    params: Sequence[Parameter],
    *,
    domain_id: int,
    agent_params: Mapping[int, Sequence[Parameter]] | None = None,
    world_params: Sequence[Parameter] = (),
    recorder_params: Sequence[Parameter] | None = None,
    executor_kind: str | None = None,
) -> InProcessRun:
    """Build the world and every agent (and, with ``recorder_params``, the recorder) in a fresh
    context on ``domain_id``; spin with :meth:`InProcessRun.spin`. ``params`` go to every node
    (the shared ``/**`` keys)."""
    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    recorder = None
    try:
        if recorder_params is not None:
            recorder = RecorderNode(
                context=context, parameter_overrides=[*params, *recorder_params]
            )
        world = WorldNode(context=context, parameter_overrides=[*params, *world_params])
        agents = [
            AgentNode(
                i, context=context,
                parameter_overrides=[*params, *(agent_params or {}).get(i, ())],
            )
            for i in range(world.n_agents)
        ]
    except BaseException:
        rclpy.try_shutdown(context=context)
        raise
    executor = make_executor(context, executor_kind)
    run = InProcessRun(context, executor, world, agents, recorder)
    for node in run.nodes():
        executor.add_node(node)
    return run
