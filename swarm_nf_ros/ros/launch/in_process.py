"""``--in-process``: every node on one executor in this process, given the run's parameter plan
as overrides."""

from __future__ import annotations

import time
from typing import TYPE_CHECKING, Any

from swarm_nf_ros.ros.launch.options import LaunchOptions
from swarm_nf_ros.ros.launch.plan import ParameterPlan, parameter_plan
from swarm_nf_ros.ros.launch.report import EventsRecord, finish

if TYPE_CHECKING:
    from rclpy.parameter import Parameter

    from swarm_nf_ros.ros.runtime import StopFlag
    from swarm_nf_ros.ros.system import InProcessRun

__all__ = ["launch_in_process", "start_in_process"]


def start_in_process(plan: ParameterPlan, domain_id: int) -> InProcessRun:
    """The nodes of ``plan`` built on one executor in a context of their own."""
    from rclpy.parameter import Parameter

    from swarm_nf_ros.ros.system import run_in_process

    def as_params(values: dict[str, Any]) -> list[Parameter]:
        return [Parameter(k, value=v) for k, v in values.items()]

    return run_in_process(
        as_params(plan.shared), domain_id=domain_id,
        agent_params={i: as_params(agent) for i, agent in enumerate(plan.agents)},
        world_params=as_params(plan.world),
        recorder_params=None if plan.recorder is None else as_params(plan.recorder),
    )


def launch_in_process(opts: LaunchOptions, domain_id: int, stop: StopFlag) -> int:
    """Every node on one executor until the run ends. Returns the launch's exit code."""
    from swarm_nf_ros.ros.runtime import spin_until

    (opts.out_dir / "logs").mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    record = EventsRecord(opts)
    run = start_in_process(parameter_plan(opts), domain_id)
    failure: str | None = None

    def recorder_failed() -> bool:
        return run.recorder is not None and run.recorder.error is not None and (
            run.recorder.done.done() and not run.world.done.done())

    try:
        spin_until(run.executor, lambda: record.follow() or stop.requested or run.finished()
                   or recorder_failed())
        if recorder_failed():
            assert run.recorder is not None
            failure = f"recorder: {run.recorder.error}; the run was stopped"
            for agent in run.agents:
                agent.on_shutdown()
        elif stop.requested:
            for agent in run.agents:
                agent.on_shutdown()
    finally:
        run.close()
    log = record.close()
    codes = {"world": 1 if run.world.error else 0,
             **{f"agent_{a.index}": 1 if a.error else 0 for a in run.agents}}
    if run.recorder is not None:
        codes["recorder"] = 1 if run.recorder.error else 0
    return finish(opts, log, codes, domain_id, t0, stop.requested, failure)
