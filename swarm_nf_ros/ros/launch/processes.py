"""The nodes as processes: started from one params file, supervised (an agent's process started
again under ``--respawn``, the run stopped when the recorder dies), and stopped."""

from __future__ import annotations

import os
import signal
import subprocess
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from swarm_nf_ros.ros.launch.options import LaunchOptions, respawn_file
from swarm_nf_ros.ros.launch.plan import node_commands, parameter_plan, write_params_file
from swarm_nf_ros.ros.launch.report import EventsRecord, finish, recorder_failure

if TYPE_CHECKING:
    from swarm_nf_ros.ros.respawn import Respawner
    from swarm_nf_ros.ros.runtime import StopFlag

__all__ = ["launch_processes"]

_STOP_GRACE_S = 10.0
_LINGERING: list[Any] = []
"""Nodes whose DDS teardown is left to the end of the process (see ``_Graph.close``)."""


class _Graph:
    """The launcher's view of the ROS graph under ``--respawn``: whether a dead agent process
    has left it. Discovery runs in rmw's own threads, so nothing is spun."""

    def __init__(self, domain_id: int) -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.node import Node

        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = Node("swarm_nf_launcher", context=self.context)

    def gone(self, agent: str) -> bool:
        """No writer under node ``agent``'s name is left on its topics."""
        from swarm_nf_ros.ros.names import action_topic, diagnostics_topic
        from swarm_nf_ros.ros.policy import agent_node_id

        index = int(agent.removeprefix("agent_"))
        node = agent_node_id(index)
        return not any((i.node_namespace, i.node_name) == node
                       for topic in (action_topic(index), diagnostics_topic(index))
                       for i in self.node.get_publishers_info_by_topic(topic))

    def close(self) -> None:
        """The node's DDS participant is left to the end of the process: the children have just
        exited, and Fast DDS 2.14 can spin forever in ``destroy_node`` when a peer exits at the
        same moment."""
        _LINGERING.append(self)


def _stop(procs: dict[str, subprocess.Popen[bytes]]) -> None:
    for p in procs.values():
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
    deadline = time.monotonic() + _STOP_GRACE_S
    for p in procs.values():
        try:
            p.wait(timeout=max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


def launch_processes(
    opts: LaunchOptions, env: dict[str, str], domain_id: int, stop: StopFlag
) -> int:
    """Every node as a process of its own; each ends when the launcher does (its
    ``--launcher-pid``). Returns the launch's exit code."""
    from swarm_nf_ros.ros.runtime import remove_stale_shm

    logs = opts.out_dir / "logs"
    logs.mkdir(parents=True, exist_ok=True)
    failure: str | None = None
    params_file = opts.out_dir / "params.yaml"
    write_params_file(parameter_plan(opts), params_file)
    commands = node_commands(
        params_file, opts.scenario.world.n_agents, recorder=opts.bag_root is not None,
        foxglove=opts.foxglove is not None, launcher_pid=os.getpid())
    t0 = time.monotonic()
    record = EventsRecord(opts)
    log = record.log
    graph = _Graph(domain_id) if opts.respawn else None
    procs: dict[str, subprocess.Popen[bytes]] = {}
    try:
        for name, cmd in commands.items():
            if stop.requested:
                break
            with open(logs / f"{name}.log", "wb") as out:
                procs[name] = subprocess.Popen(cmd, env=env, stdout=out, stderr=subprocess.STDOUT)
        recorder = procs.get("recorder")
        respawner = _respawner(opts, commands, env, logs, t0)
        while not stop.requested and procs["world"].poll() is None:
            time.sleep(0.1)
            record.follow()
            if recorder is not None and recorder.poll() is not None and log.final is None:
                # The recorder died mid-run (a full disk, say): the run is not recorded any
                # more, so it stops now rather than go on unrecorded.
                failure = recorder_failure(logs / "recorder.log", recorder.returncode)
                break
            if respawner and graph and log.first_step_at is not None and log.final is None:
                respawner.check(procs, time.monotonic(), graph.gone)
        deadline = time.monotonic() + (0 if failure else _STOP_GRACE_S)
        while (not stop.requested and any(p.poll() is None for p in procs.values())
               and time.monotonic() < deadline):
            time.sleep(0.1)
    finally:
        _stop(procs)
        if graph is not None:
            graph.close()
    log = record.close()
    codes = {name: p.returncode for name, p in procs.items()}
    remove_stale_shm()  # what the children's hard exit left in /dev/shm
    restarts: tuple[dict[str, Any], ...] = ()
    if respawner is not None:
        respawner.on_back(log.backs)
        restarts = tuple(r.as_json() for r in respawner.restarts)
    return finish(opts, log, codes, domain_id, t0, stop.requested, failure, restarts)


def _respawner(
    opts: LaunchOptions, commands: dict[str, list[str]], env: dict[str, str], logs: Path,
    t0: float,
) -> Respawner | None:
    """With ``respawn``: what starts an agent's process again (its log goes on in the same file)."""
    from swarm_nf_ros.ros.respawn import Respawner

    def start(name: str, extra: Sequence[str]) -> subprocess.Popen[bytes]:
        with open(logs / f"{name}.log", "ab") as log:
            log.write(f"--- {name}: a new process ({' '.join(extra)}) ---\n".encode())
            log.flush()
            return subprocess.Popen(
                [*commands[name], *extra], env=env, stdout=log, stderr=subprocess.STDOUT)

    if not opts.respawn:
        return None
    return Respawner(opts.respawn, opts.out_dir / "learners", start, t0, respawn_file(opts))
