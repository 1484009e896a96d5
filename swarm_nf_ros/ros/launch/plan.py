"""One run's node parameters and command lines, for both modes: as processes they are written to
one ``--params-file``; in one process they are the nodes' parameter overrides."""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from swarm_nf_ros.ros.launch.options import (
    LaunchOptions,
    events_file,
    learner_file,
    report_file,
    respawn_file,
)
from swarm_nf_ros.ros.names import FOXGLOVE_BRIDGE_NODE

__all__ = [
    "LaunchNode", "ParameterPlan", "launch_nodes", "node_commands", "parameter_plan",
    "recorder_params", "remove_old_files", "write_params_file",
]


@dataclass(frozen=True)
class ParameterPlan:
    """Every node's ROS parameters for one run (docs/ros.md's parameter table)."""

    shared: dict[str, Any]
    """Every node's (the ``/**`` keys)."""
    world: dict[str, Any]
    agents: tuple[dict[str, Any], ...]
    """Agent i's at index i."""
    recorder: dict[str, Any] | None
    """None: the run is not recorded."""
    foxglove: dict[str, Any] | None
    """None: no bridge."""

    def params_file(self) -> dict[str, Any]:
        """The ``--params-file`` document: a node whose parameters are all defaults is left out."""
        doc: dict[str, Any] = {"/**": {"ros__parameters": self.shared}}
        if self.recorder is not None:
            doc["/recorder"] = {"ros__parameters": self.recorder}
        if self.foxglove is not None:
            doc[f"/{FOXGLOVE_BRIDGE_NODE}"] = {"ros__parameters": self.foxglove}
        doc["/world"] = {"ros__parameters": self.world}
        for i, agent in enumerate(self.agents):
            doc[f"/agent_{i}/agent_{i}"] = {"ros__parameters": agent}
        return {k: v for k, v in doc.items() if v["ros__parameters"]}


@dataclass(frozen=True)
class LaunchNode:
    """One node as ``launch/swarm.launch.py`` starts it (launch_ros's ``Node`` arguments)."""

    executable: str
    """A console script of setup.py, installed under lib/swarm_nf_ros."""
    name: str
    namespace: str
    parameters: dict[str, Any]
    """The node's parameters: the shared ``/**`` ones and its own, as in the params file."""
    arguments: tuple[str, ...] = ()


def launch_nodes(plan: ParameterPlan) -> list[LaunchNode]:
    """The run's nodes for ``ros2 launch``, from the same plan as ``swarm-nf run``'s params
    file: the same names and namespaces, each with the parameters that file gives it."""
    nodes: list[LaunchNode] = []
    if plan.recorder is not None:
        nodes.append(LaunchNode("recorder", "recorder", "/", {**plan.shared, **plan.recorder}))
    if plan.foxglove is not None:
        nodes.append(LaunchNode("foxglove_bridge", FOXGLOVE_BRIDGE_NODE, "/",
                                {**plan.shared, **plan.foxglove}))
    nodes.append(LaunchNode("world_node", "world", "/", {**plan.shared, **plan.world}))
    for i, agent in enumerate(plan.agents):
        nodes.append(LaunchNode("agent_node", f"agent_{i}", f"/agent_{i}",
                                {**plan.shared, **agent}, ("--index", str(i))))
    return nodes


def recorder_params(opts: LaunchOptions) -> dict[str, Any]:
    """The recorder's parameters in either mode: its bag, the world's record, and the periods of
    the agents' diagnostics and the world's markers (its progress counts them)."""
    assert opts.bag_root is not None
    every = {k: v for k, v in opts.agent_params.items() if k == "diagnostics_every"}
    every.update((k, v) for k, v in opts.world_params.items() if k == "marker_every")
    return {"bag_root": str(opts.bag_root.resolve()), "bag_name": opts.bag_name,
            "world_events_file": str(events_file(opts)), **every, **opts.recorder_params}


def parameter_plan(opts: LaunchOptions) -> ParameterPlan:
    """What every node of the run is given. Only the recorder's mode differs: in a process of
    its own it records in the background; sharing the executor, it writes from a child."""
    exp = opts.scenario.experiment
    shared: dict[str, Any] = {"episodes": exp.episodes, "seed": exp.seed}
    if opts.config:
        shared["config"] = str(Path(opts.config).resolve())
    else:
        shared["scenario"] = opts.scenario_name or opts.scenario.name
    if opts.overrides:
        shared["overrides"] = list(opts.overrides)
    if opts.allow_foreign_publishers:
        shared["allow_foreign_publishers"] = True
    recorder = None
    if opts.bag_root is not None:
        shared["recorder"] = True  # the world and the agents wait for it
        mode = {"writer_process": True} if opts.in_process else {
            "background": opts.background_recorder}
        recorder = {**recorder_params(opts), **mode}
    world: dict[str, Any] = {"report_file": str(report_file(opts, "world")),
                             "events_file": str(events_file(opts))}
    if opts.respawn:
        world["respawn_file"] = str(respawn_file(opts))
    world.update(opts.world_params)
    if opts.respawn:
        world["respawn"] = True  # hold the lockstep for a dead agent's new process
    agents = tuple(
        {"checkpoint": str(learner_file(opts, i)),
         "report_file": str(report_file(opts, f"agent_{i}")), **opts.agent_params}
        for i in range(opts.scenario.world.n_agents))
    foxglove = None if opts.foxglove is None else dict(opts.foxglove)
    return ParameterPlan(shared, world, agents, recorder, foxglove)


def remove_old_files(opts: LaunchOptions) -> None:
    """The files the world writes, none left from an earlier launch into the same folder."""
    respawned = [respawn_file(opts)] if opts.respawn else []
    for path in (report_file(opts, "world"), events_file(opts), *respawned):
        path.unlink(missing_ok=True)


def write_params_file(plan: ParameterPlan, path: Path) -> None:
    path.write_text(yaml.safe_dump(plan.params_file(), sort_keys=False))


def node_commands(
    params_file: Path,
    n_agents: int,
    *,
    recorder: bool = True,
    foxglove: bool = False,
    launcher_pid: int | None = None,
) -> dict[str, list[str]]:
    """The command lines of a run's nodes (recorder, Foxglove bridge, world, agents), each
    reading ``params_file``. With ``launcher_pid`` each node ends when that process does
    (swarm_nf_ros.ros.runtime.die_with_launcher); without, as a user starts them by hand."""
    from swarm_nf_ros.ros.runtime import LAUNCHER_PID_FLAG

    ros = ["--ros-args", "--params-file", str(params_file)]
    # -P: the nodes import the installed package, never a checkout in the current folder.
    own = [] if launcher_pid is None else [LAUNCHER_PID_FLAG, str(launcher_pid)]

    def command(module: str, *args: str) -> list[str]:
        return [sys.executable, "-P", "-m", f"swarm_nf_ros.ros.{module}", *own, *args, *ros]

    commands: dict[str, list[str]] = {}
    if recorder:
        commands["recorder"] = command("recorder")
    if foxglove:
        commands["foxglove_bridge"] = command("foxglove_bridge")
    commands["world"] = command("world_node")
    for i in range(n_agents):
        commands[f"agent_{i}"] = command("agent_node", "--index", str(i))
    return commands
