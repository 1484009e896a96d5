"""``swarm-nf run``: the world and N agent nodes, as separate processes or on one executor.

There is no ``ros2 launch`` in the PyPI wheels, so this is the launcher: it writes one
``--params-file`` with the shared ``/**`` keys, starts ``world_node``, every ``agent_node`` and
the recorder, follows the world's own record of its episode events (its ``events_file``: the
progress, and the run's record; any node may publish on /swarm/episode), stops every child
cleanly on Ctrl-C and reports each node's exit status in ``run.json`` (:class:`RunReport`).
"""

from __future__ import annotations

import dataclasses
import json
import os
import random
import signal
import subprocess
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import yaml

from swarm_nf_ros.config import ScenarioConfig
from swarm_nf_ros.errors import SwarmNfError, describe_os_error
from swarm_nf_ros.ros.events import (
    AgentBack,
    EpisodeEnded,
    EpisodeRecord,
    EpisodeStarted,
    Event,
    EventError,
    EventFileReader,
    RunAborted,
    RunFinished,
)
from swarm_nf_ros.progress import Progress, episode_progress
from swarm_nf_ros.ros.names import FOXGLOVE_BRIDGE_NODE

if TYPE_CHECKING:
    from swarm_nf_ros.ros.respawn import Respawner

__all__ = [
    "LaunchOptions", "RunLog", "RunReport", "check_bag_name", "launch", "pick_free_domain",
    "write_run_report",
]

_STOP_GRACE_S = 10.0
MAX_DOMAIN_ID = 232
"""The highest domain id whose DDS ports fit below 65536 (Fast DDS refuses higher ones)."""
_LINGERING: list[Any] = []
"""Nodes whose DDS teardown is left to the end of the process (see ``_Graph.close``)."""


@dataclass(frozen=True)
class LaunchOptions:
    scenario: ScenarioConfig
    scenario_name: str | None
    """The preset name, or None when ``config`` is given."""
    config: str | None
    overrides: tuple[str, ...]
    out_dir: Path
    in_process: bool = False
    progress: bool = True
    world_params: dict[str, Any] = field(default_factory=dict)
    agent_params: dict[str, Any] = field(default_factory=dict)
    bag_root: Path | None = Path("msg_bags")
    """Record the run into ``bag_root/bag_name``; None records nothing."""
    bag_name: str = ""
    background_recorder: bool = True
    """As processes: the recorder runs in SCHED_IDLE once matched while it keeps up (its
    ``background``; swarm_nf_ros.ros.recorder_priority)."""
    allow_foreign_publishers: bool = False
    """A foreign publisher on a topic of the run is logged and counted instead of stopping it."""
    recorder_params: dict[str, Any] = field(default_factory=dict)
    """Further ROS parameters of the recorder (``bag_compression``)."""
    foxglove: dict[str, Any] | None = None
    """Serve the topics live over the Foxglove WebSocket protocol: the bridge's parameters
    (``port``, ``address``, ``backlog``); None starts no bridge. As processes only."""

    respawn: int = 0
    """As processes: start a dead agent's process again, at most this many times per agent
    (swarm_nf_ros.ros.respawn); the world then holds the lockstep for it (its ``respawn``)."""

MAX_AGENTS = 64
"""The most agents one ``swarm-nf run`` starts: a node process each (see :data:`NODE_MIB`)."""
NODE_MIB = 85
"""Memory one node process takes (measured: 80-83 MiB resident for a world, an agent or the
recorder at the start of a paper-b-swarm run, plus a few shared-memory segments); a learner's
rules add to it as it learns."""
IN_PROCESS_NODE_MIB = 10
"""What one more node on the shared executor of ``--in-process`` adds (an estimate)."""


def memory_available_mib() -> float | None:
    """Memory this process may still use, in MiB: the smaller of the machine's available memory
    and the room left under the cgroup's limit (v2 or v1); None where neither can be read."""
    values: list[float] = []
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    values.append(int(line.split()[1]) / 1024)
    except (OSError, ValueError, IndexError):
        pass
    try:
        with open("/proc/self/cgroup") as fh:
            lines = fh.read().splitlines()
    except OSError:
        lines = []
    for line in lines:
        _, controllers, path = line.split(":", 2)
        if controllers == "":  # v2
            limit, usage = f"/sys/fs/cgroup{path}/memory.max", f"/sys/fs/cgroup{path}/memory.current"
        elif "memory" in controllers.split(","):  # v1
            base = f"/sys/fs/cgroup/memory{path}"
            limit, usage = f"{base}/memory.limit_in_bytes", f"{base}/memory.usage_in_bytes"
        else:
            continue
        try:
            with open(limit) as fl, open(usage) as fu:
                text = fl.read().strip()
                if text != "max" and int(text) < 1 << 60:
                    values.append((int(text) - int(fu.read().strip())) / 2**20)
        except (OSError, ValueError):
            continue
    return min(values) if values else None


def check_capacity(n_agents: int, in_process: bool, available_mib: float | None) -> None:
    """Refuse (one line) a run of more than :data:`MAX_AGENTS` agents, or one whose nodes would
    not fit into ``available_mib``, before anything starts."""
    if n_agents > MAX_AGENTS:
        raise SwarmNfError(
            f"world.starts: {n_agents} agents; swarm-nf run starts at most {MAX_AGENTS} (a node "
            f"process each, about {NODE_MIB} MiB); train headless for more")
    nodes = n_agents + 2  # the world and the recorder
    need = NODE_MIB + nodes * IN_PROCESS_NODE_MIB if in_process else nodes * NODE_MIB
    if available_mib is not None and need > available_mib:
        raise SwarmNfError(
            f"{n_agents} agents need about {need} MiB ({nodes} nodes"
            + (" in one process" if in_process else f" x {NODE_MIB} MiB")
            + f"), only {available_mib:.0f} MiB are available")


def check_bag_name(name: str) -> str:
    """``--bag-name``: one path component that stays inside ``--bag-root`` (one line if not)."""
    if (not name or name in (".", "..") or "/" in name or "\\" in name or "\0" in name
            or name != name.strip()):
        raise SwarmNfError(f"--bag-name: must be one folder name inside --bag-root (no '/', "
                           f"not '.' or '..'), got {name!r}")
    return name


def cpu_ticks() -> list[int] | None:
    """The machine's CPU time so far in jiffies, from the first line of Linux's /proc/stat:
    user, nice, system, idle, iowait, irq, softirq, steal; None where there is none."""
    try:
        with open("/proc/stat") as fh:
            ticks = [int(x) for x in fh.readline().split()[1:9]]
    except (OSError, ValueError):
        return None
    return ticks if len(ticks) == 8 else None


def _probe_domain(domain_id: int, wait_s: float) -> bool:
    """True if nothing else is talking on ``domain_id`` (seen from this machine)."""
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node

    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    try:
        node = Node("swarm_nf_domain_probe", context=context)
        deadline = time.monotonic() + wait_s
        others: list[tuple[str, str]] = []
        while time.monotonic() < deadline and not others:
            time.sleep(0.05)  # discovery runs in rmw's own threads; nothing to spin here
            others = [
                n for n in node.get_node_names_and_namespaces() if n[0] != "swarm_nf_domain_probe"
            ]
        node.destroy_node()
        return not others
    finally:
        rclpy.try_shutdown(context=context)


def other_world(domain_id: int, wait_s: float = 0.6) -> str | None:
    """A node named ``world`` already on ``domain_id`` (seen from this machine), by its fully
    qualified name; None if none shows within ``wait_s``."""
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node

    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    try:
        node = Node("swarm_nf_domain_probe", context=context)
        deadline = time.monotonic() + wait_s
        while time.monotonic() < deadline:
            time.sleep(0.05)  # discovery runs in rmw's own threads; nothing to spin here
            for name, namespace in node.get_node_names_and_namespaces():
                if name == "world":
                    node.destroy_node()
                    return f"{namespace.rstrip('/')}/{name}"
        node.destroy_node()
        return None
    finally:
        rclpy.try_shutdown(context=context)


def pick_free_domain(rng: random.Random | None = None, wait_s: float = 0.3) -> int:
    """A domain id in 1..100 on which no node is seen."""
    rng = rng or random.Random()
    for domain_id in rng.sample(range(1, 101), 8):
        if _probe_domain(domain_id, wait_s):
            return domain_id
    raise SwarmNfError("no free ROS domain id found in 8 tries; set ROS_DOMAIN_ID")


def _shared_params(opts: LaunchOptions) -> dict[str, Any]:
    exp = opts.scenario.experiment
    params: dict[str, Any] = {"episodes": exp.episodes, "seed": exp.seed}
    if opts.config:
        params["config"] = str(Path(opts.config).resolve())
    else:
        params["scenario"] = opts.scenario_name or opts.scenario.name
    if opts.overrides:
        params["overrides"] = list(opts.overrides)
    if opts.allow_foreign_publishers:
        params["allow_foreign_publishers"] = True
    return params


def _report_file(opts: LaunchOptions, node: str) -> str:
    """Where node ``node`` reports what its publisher guard saw (gathered into run.json)."""
    return str((opts.out_dir / "logs" / f"{node}.guard.json").resolve())


def _events_file(opts: LaunchOptions) -> Path:
    """The world's record of the events it sent: the run's record (run.json is built from it)."""
    return (opts.out_dir / "logs" / "world.events.jsonl").resolve()


def _respawn_file(opts: LaunchOptions) -> Path:
    """Where the launcher lists the agent processes it started again (the world reads it)."""
    return (opts.out_dir / "logs" / "respawned.jsonl").resolve()


def _world_files(opts: LaunchOptions) -> dict[str, str]:
    """The world's files, none left from an earlier launch into the same folder."""
    files = {"report_file": _report_file(opts, "world"), "events_file": str(_events_file(opts))}
    if opts.respawn:
        files["respawn_file"] = str(_respawn_file(opts))
    for path in files.values():
        Path(path).unlink(missing_ok=True)
    return files


def _recorder_params(opts: LaunchOptions) -> dict[str, Any]:
    assert opts.bag_root is not None
    # The recorder's progress counts the agents' diagnostics and the world's markers with
    # their periods.
    every = {k: v for k, v in opts.agent_params.items() if k == "diagnostics_every"}
    every.update((k, v) for k, v in opts.world_params.items() if k == "marker_every")
    return {"bag_root": str(opts.bag_root.resolve()), "bag_name": opts.bag_name,
            "world_events_file": str(_events_file(opts)), **every, **opts.recorder_params}


def _write_params_file(opts: LaunchOptions, path: Path) -> None:
    world = dict(opts.world_params)
    if opts.respawn:
        world["respawn"] = True  # hold the lockstep for a dead agent's new process
    shared = _shared_params(opts)
    doc: dict[str, Any] = {"/**": {"ros__parameters": shared}}
    if opts.bag_root is not None:
        shared["recorder"] = True  # the world and the agents wait for it
        doc["/recorder"] = {"ros__parameters": {
            **_recorder_params(opts), "background": opts.background_recorder}}
    world = {**_world_files(opts), **world}
    if opts.foxglove is not None:
        doc[f"/{FOXGLOVE_BRIDGE_NODE}"] = {"ros__parameters": dict(opts.foxglove)}
    doc["/world"] = {"ros__parameters": world}
    for i in range(opts.scenario.world.n_agents):
        agent = {"checkpoint": str((opts.out_dir / "learners" / f"agent_{i}.npz").resolve()),
                 "report_file": _report_file(opts, f"agent_{i}")}
        agent.update(opts.agent_params)
        doc[f"/agent_{i}/agent_{i}"] = {"ros__parameters": agent}
    doc = {k: v for k, v in doc.items() if v["ros__parameters"]}
    path.write_text(yaml.safe_dump(doc, sort_keys=False))


class RunLog:
    """What the launcher learns of a run from its episode events: every episode's record, how
    the run ended, and when it started and ended (for the lockstep rate)."""

    def __init__(self, progress: Progress | None = None) -> None:
        self.records: list[EpisodeRecord] = []
        self.final: RunFinished | RunAborted | None = None
        self.first_step_at: float | None = None
        self.final_at: float | None = None
        self.progress = progress
        self.backs: list[AgentBack] = []
        """The world's ``back`` events: new agent processes it went on with (``respawn``)."""

    def on_event(self, event: Event, now: float) -> None:
        if isinstance(event, EpisodeStarted):
            if self.first_step_at is None:
                self.first_step_at = now
        elif isinstance(event, EpisodeEnded):
            self.records.append(event.record)
            if self.progress is not None:
                self.progress.episode_done(event.record.steps)
        elif isinstance(event, (RunFinished, RunAborted)):
            self.final = event
            self.final_at = now
        elif isinstance(event, AgentBack):
            self.backs.append(event)

    def steps_per_s(self) -> float | None:
        """Lockstep steps per wall second, from the first episode start to the end event."""
        if self.first_step_at is None or self.final_at is None:
            return None
        elapsed = self.final_at - self.first_step_at
        return round(sum(r.steps for r in self.records) / elapsed, 1) if elapsed > 0 else None

    def close(self) -> None:
        if self.progress is not None:
            self.progress.close()


class _Monitor:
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


class _Record:
    """Follows the world's ``events_file`` into a :class:`RunLog` (the run's record)."""

    def __init__(self, opts: LaunchOptions) -> None:
        exp = opts.scenario.experiment
        self.reader = EventFileReader(_events_file(opts))
        self.log = RunLog(episode_progress(exp.episodes, opts.scenario.name)
                          if opts.progress else None)

    def follow(self) -> bool:
        """Take what the world has written since; False (a predicate that spins on)."""
        for t, _ns, event in self.reader.read():
            self.log.on_event(event, t)
        return False

    def close(self) -> RunLog:
        self.follow()
        self.log.close()
        if self.reader.bad:
            print(f"{self.reader.path}: {self.reader.bad} line(s) that are not episode events "
                  "skipped", file=sys.stderr)
        return self.log


def _describe_exit(code: int | None) -> str:
    if code is None:
        return "still running"
    if code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit {code}"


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


def _launch_processes(
    opts: LaunchOptions, env: dict[str, str], domain_id: int, stop: _StopRequest
) -> int:
    from swarm_nf_ros.ros.runtime import remove_stale_shm

    logs = opts.out_dir / "logs"
    logs.mkdir(parents=True, exist_ok=True)
    failure: str | None = None
    params_file = opts.out_dir / "params.yaml"
    _write_params_file(opts, params_file)
    ros_args = ["--ros-args", "--params-file", str(params_file)]
    # -P: the children import the installed package, never a checkout in the current folder.
    py = [sys.executable, "-P", "-m"]
    commands: dict[str, list[str]] = {}
    if opts.bag_root is not None:
        commands["recorder"] = [*py, "swarm_nf_ros.ros.recorder", *ros_args]
    if opts.foxglove is not None:
        commands["foxglove_bridge"] = [*py, "swarm_nf_ros.ros.foxglove_bridge", *ros_args]
    commands["world"] = [*py, "swarm_nf_ros.ros.world_node", *ros_args]
    for i in range(opts.scenario.world.n_agents):
        commands[f"agent_{i}"] = [*py, "swarm_nf_ros.ros.agent_node", "--index", str(i),
                                  *ros_args]
    t0 = time.monotonic()
    record = _Record(opts)
    log = record.log
    graph = _Graph(domain_id) if opts.respawn else None
    procs: dict[str, subprocess.Popen[bytes]] = {}
    try:
        for name, cmd in commands.items():
            if stop.requested:
                break
            with open(logs / f"{name}.log", "wb") as out:
                procs[name] = subprocess.Popen(
                    cmd, env=env, stdout=out, stderr=subprocess.STDOUT,
                    preexec_fn=_die_with_parent,
                )
        recorder = procs.get("recorder")
        respawner = _respawner(opts, commands, env, logs, t0)
        while not stop.requested and procs["world"].poll() is None:
            time.sleep(0.1)
            record.follow()
            if recorder is not None and recorder.poll() is not None and log.final is None:
                # The recorder died mid-run (a full disk, say): the run is not recorded any
                # more, so it stops now rather than go on unrecorded.
                failure = _recorder_failure(logs / "recorder.log", recorder.returncode)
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
    return _report(opts, log, codes, domain_id, t0, stop.requested, failure, restarts)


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
                [*commands[name], *extra], env=env, stdout=log, stderr=subprocess.STDOUT,
                preexec_fn=_die_with_parent,
            )

    if not opts.respawn:
        return None
    return Respawner(opts.respawn, opts.out_dir / "learners", start, t0, _respawn_file(opts))


def _launch_in_process(opts: LaunchOptions, domain_id: int, stop: _StopRequest) -> int:
    from rclpy.parameter import Parameter

    from swarm_nf_ros.ros.runtime import spin_until
    from swarm_nf_ros.ros.system import run_in_process

    def as_params(values: dict[str, Any]) -> list[Parameter]:
        return [Parameter(k, value=v) for k, v in values.items()]

    agent_params = {
        i: as_params({"checkpoint": str(opts.out_dir / "learners" / f"agent_{i}.npz"),
                      "report_file": _report_file(opts, f"agent_{i}"), **opts.agent_params})
        for i in range(opts.scenario.world.n_agents)
    }
    (opts.out_dir / "logs").mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    shared = _shared_params(opts)
    if opts.bag_root is not None:
        shared["recorder"] = True  # the world and the agents wait for it
    record = _Record(opts)
    run = run_in_process(
        as_params(shared), domain_id=domain_id,
        agent_params=agent_params,
        world_params=as_params({**_world_files(opts), **opts.world_params}),
        recorder_params=None if opts.bag_root is None else as_params(
            {**_recorder_params(opts), "writer_process": True}),
    )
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
    return _report(opts, log, codes, domain_id, t0, stop.requested, failure)


@dataclass(frozen=True)
class RunReport:
    """``run.json``: how a launched run went."""

    scenario: str
    mode: Literal["processes", "in-process"]
    domain_id: int
    episodes: tuple[EpisodeRecord, ...]
    end: str
    """``finished``, ``aborted``, or ``none`` when the world announced neither."""
    error: str | None
    """Why the world aborted the run (or why the launcher stopped it: its recorder died)."""
    startup_s: float | None
    """From the launch to the first episode's start."""
    wall_s: float
    steps_per_s: float | None
    """Lockstep steps per wall second, from the first start to the end."""
    exit: Mapping[str, int | None]
    """Each node's exit status (negative: killed by that signal; None: never ended)."""
    bag: str | None
    foreign_publishers: tuple[str, ...] = ()
    """Every foreign publisher a node saw (with ``--allow-foreign-publishers`` the run went on)."""
    refused: Mapping[str, Mapping[str, int]] = field(default_factory=dict)
    """Per node, the messages it refused per topic (content checks at the boundary)."""
    restarts: tuple[Mapping[str, Any], ...] = ()
    """With ``--respawn``: each new agent process (swarm_nf_ros.ros.respawn.Restart)."""

    def as_json(self) -> dict[str, Any]:
        episodes = [{"episode": r.episode, "steps": r.steps, "capped": r.capped,
                     "timeouts": r.timeouts} for r in self.episodes]
        return {**{f.name: getattr(self, f.name) for f in dataclasses.fields(self)},
                "episodes": episodes, "exit": dict(self.exit),
                "foreign_publishers": list(self.foreign_publishers),
                "refused": {k: dict(v) for k, v in self.refused.items()}}


def write_run_report(path: Path, report: RunReport) -> None:
    """Write ``run.json``."""
    path.write_text(json.dumps(report.as_json(), indent=1))


def _guard_reports(
    opts: LaunchOptions, nodes: Mapping[str, int | None]
) -> tuple[tuple[str, ...], dict[str, dict[str, int]]]:
    """What every node's publisher guard reported (``logs/<node>.guard.json``): the foreign
    publishers, each once, and the refused messages per node and topic."""
    foreign: dict[str, None] = {}
    refused: dict[str, dict[str, int]] = {}
    for node in nodes:
        try:
            data = json.loads(Path(_report_file(opts, node)).read_text())
        except (OSError, ValueError):
            continue
        for line in data.get("foreign_publishers", []):
            foreign[str(line)] = None
        counts = {str(k): int(v) for k, v in data.get("refused", {}).items() if v}
        if counts:
            refused[node] = counts
    return tuple(foreign), refused


def _recorder_said(log: Path, code: int | None) -> str:
    """Why the recorder failed: the one line it printed (messages lost, a full disk), else
    its exit status."""
    try:
        lines = log.read_text(errors="replace").splitlines()
    except OSError:
        lines = []
    said = [line.removeprefix("ERROR: ") for line in lines if line.startswith("ERROR: recorder: ")]
    return said[-1] if said else f"recorder failed ({_describe_exit(code)}); log: {log}"


def _recorder_failure(log: Path, code: int | None) -> str:
    """Why the recorder ended mid-run."""
    return f"{_recorder_said(log, code)}; the run was stopped"


def _report(
    opts: LaunchOptions,
    log: RunLog,
    codes: Mapping[str, int | None],
    domain_id: int,
    t0: float,
    interrupted: bool,
    failure: str | None = None,
    restarts: tuple[Mapping[str, Any], ...] = (),
) -> int:
    """Write run.json and print the outcome; ``failure``: why the launcher stopped the run."""
    wall_s = round(time.monotonic() - t0, 3)
    foreign, refused = _guard_reports(opts, codes)
    final = log.final
    report = RunReport(
        scenario=opts.scenario.name,
        mode="in-process" if opts.in_process else "processes",
        domain_id=domain_id,
        episodes=tuple(log.records),
        end="none" if final is None else final.kind.value,
        error=final.error if isinstance(final, RunAborted) else failure,
        startup_s=None if log.first_step_at is None else round(log.first_step_at - t0, 3),
        wall_s=wall_s,
        steps_per_s=log.steps_per_s(),
        exit=dict(codes),
        bag=None if opts.bag_root is None else str(opts.bag_root / opts.bag_name),
        foreign_publishers=foreign,
        refused=refused,
        restarts=restarts,
    )
    try:
        write_run_report(opts.out_dir / "run.json", report)
    except OSError as exc:
        print(f"ERROR: cannot write {opts.out_dir / 'run.json'}: {describe_os_error(exc)}",
              file=sys.stderr)
        return 1
    failed = {n: c for n, c in codes.items() if c != 0}
    steps = [r.steps for r in report.episodes]
    print(f"{len(steps)} episode(s) in {wall_s:.1f} s; last steps: {steps[-5:]}")
    print(f"wrote {opts.out_dir / 'run.json'}" + (f"; bag {report.bag}" if report.bag else ""))
    if foreign and opts.allow_foreign_publishers:
        print(f"tolerated {len(foreign)} foreign publisher(s) (--allow-foreign-publishers): "
              f"{foreign[0]}" + (" ..." if len(foreign) > 1 else ""))
    if interrupted:
        print("ERROR: interrupted; every node was stopped", file=sys.stderr)
        return 130
    if failure is not None:  # the nodes stopped for it are in run.json's exit
        print(f"ERROR: {failure}", file=sys.stderr)
        return 1
    if report.error:
        print(f"ERROR: world: {report.error}", file=sys.stderr)
    for name, code in failed.items():
        node_log = opts.out_dir / "logs" / (name + ".log")
        print("ERROR: " + (_recorder_said(node_log, code) if name == "recorder" else
                           f"{name} failed ({_describe_exit(code)}); log: {node_log}"),
              file=sys.stderr)
    return 1 if failed or report.error else 0


def launch(opts: LaunchOptions) -> int:
    """Run the nodes; 0 when every node finished cleanly."""
    from swarm_nf_ros.ros.runtime import remove_stale_shm, use_fast_discovery

    check_capacity(opts.scenario.world.n_agents, opts.in_process, memory_available_mib())
    remove_stale_shm()  # what earlier runs' processes left in /dev/shm (their port files too)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    use_fast_discovery()
    env = dict(os.environ)
    if env.get("ROS_DOMAIN_ID"):
        try:
            domain_id = int(env["ROS_DOMAIN_ID"])
        except ValueError:
            raise SwarmNfError(f"ROS_DOMAIN_ID: not an integer: {env['ROS_DOMAIN_ID']!r}") from None
        if not 0 <= domain_id <= MAX_DOMAIN_ID:
            raise SwarmNfError(
                f"ROS_DOMAIN_ID: {domain_id} is out of range (0-{MAX_DOMAIN_ID}: DDS derives its "
                "ports from it)"
            )
        world = other_world(domain_id)
        if world is not None:
            raise SwarmNfError(
                f"ROS_DOMAIN_ID={domain_id}: another run's world ({world}) is already on this "
                "domain; give this run another ROS_DOMAIN_ID")
    else:
        domain_id = pick_free_domain()
    env["ROS_DOMAIN_ID"] = str(domain_id)
    opts.out_dir.mkdir(parents=True, exist_ok=True)
    if opts.bag_root is not None:
        from swarm_nf_ros.ros.recorder import default_bag_name

        name = check_bag_name(opts.bag_name or default_bag_name(opts.scenario.name))
        if (opts.bag_root / name).exists():
            raise SwarmNfError(f"{opts.bag_root / name} exists already, not overwriting")
        opts = dataclasses.replace(opts, bag_name=name)
    exp = opts.scenario.experiment
    print(
        f"{opts.scenario.name}: world + {opts.scenario.world.n_agents} agent node(s) "
        f"{'in one process' if opts.in_process else 'as processes'}, {exp.episodes} episodes, "
        f"seed {exp.seed}, ROS_DOMAIN_ID={domain_id}"
    )
    if opts.foxglove is not None and opts.in_process:
        raise SwarmNfError("--foxglove starts the bridge as a process of its own: it runs "
                           "without --in-process")
    stop = _StopRequest()
    # Ctrl-C must work even where SIGINT was inherited as ignored (a shell's background job, a
    # CI runner): a handled signal is also reset to the default in the children at exec.
    previous = {sig: signal.signal(sig, stop.handle) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        if opts.in_process:
            return _launch_in_process(opts, domain_id, stop)
        return _launch_processes(opts, env, domain_id, stop)
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


class _StopRequest:
    """SIGINT or SIGTERM stops a run: every child is stopped and the report written.

    The handler only sets a flag that the launcher's loops test between short spins. Raising
    KeyboardInterrupt from it instead would land wherever the main thread happens to be, rclpy
    callbacks and executor internals included, where it can be swallowed or turned into another
    error, and the run would not end as interrupted (exit 130).
    """

    def __init__(self) -> None:
        self.requested = False

    def handle(self, _signum: int, _frame: Any) -> None:
        self.requested = True


def _die_with_parent() -> None:
    """In the child: get SIGTERM if the launcher dies, so no node outlives its run (Linux)."""
    import ctypes

    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except OSError:
        pass
