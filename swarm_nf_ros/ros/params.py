"""ROS parameters of the nodes: declared once with typed defaults and descriptions, read into one
frozen, validated settings object per node. A bad value raises :class:`ConfigError` naming the
parameter, and the node refuses to start."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rcl_interfaces.msg import ParameterDescriptor, ParameterType
from rclpy.exceptions import InvalidParameterTypeException, ParameterUninitializedException
from rclpy.node import Node
from rclpy.parameter import Parameter

from swarm_nf_ros.bag.mcap_file import COMPRESSIONS, Compression
from swarm_nf_ros.config import ScenarioConfig, apply_overrides
from swarm_nf_ros.errors import ConfigError
from swarm_nf_ros.ros.lockstep import LockstepConfig
from swarm_nf_ros.ros.watchdog import check_world_timeout
from swarm_nf_ros.scenarios import resolve

__all__ = [
    "AgentSettings",
    "GuardSettings",
    "BridgeSettings",
    "RecorderSettings",
    "WorldSettings",
    "initial_learner",
    "read_agent_settings",
    "read_bridge_settings",
    "read_recorder_settings",
    "read_world_settings",
]

# name: (default or type, description)
_SCENARIO_PARAMS: dict[str, tuple[Any, str]] = {
    "scenario": ("paper-b-swarm", "preset name (see `swarm-nf scenarios`); ignored if config is set"),
    "config": ("", "path of a scenario YAML file (overrides scenario)"),
    "overrides": (Parameter.Type.STRING_ARRAY, "section.key=value overrides, as `train --set`"),
    "episodes": (0, "episodes to run; 0 takes the scenario's experiment.episodes"),
    "seed": (-1, "run seed; -1 takes the scenario's experiment.seed"),
    "step_period": (0.1, "sim seconds one step advances /clock (every node of a run must "
                    "agree: an agent refuses stamps far ahead of its current step)"),
}
_GUARD_PARAMS: dict[str, tuple[Any, str]] = {
    "allow_foreign_publishers": (False, "a publisher the publisher policy does not allow on a "
                                 "topic this node reads is logged and counted instead of "
                                 "stopping the run (docs/security.md)"),
    "report_file": ("", "at the end, write the foreign publishers seen and the messages "
                    "refused per topic here (JSON); empty: nowhere"),
}
_WORLD_PARAMS: dict[str, tuple[Any, str]] = {
    "mode": ("lockstep", "lockstep: step when every action for the step is in; realtime: rate_hz"),
    "rate_hz": (10.0, "steps per wall second in realtime mode"),
    "action_timeout": (5.0, "wall seconds to wait for an action before it counts as stay"),
    "start_timeout": (30.0, "wall seconds to wait for every agent to be matched on every topic"),
    "max_missed": (3, "consecutive missed actions after which an agent is declared lost"),
    "recorder": (False, "also wait for the recorder node before the first step"),
    "recorder_window": (90, "steps the world may run ahead of what the recorder has written "
                        "(below the writers' 100-step history); 0: never wait for it"),
    "recorder_timeout": (5.0, "wall seconds the world waits on a recorder that writes nothing "
                         "before it steps on without waiting for it, until it reports again"),
    "marker_every": (10, "publish the agents' markers on /swarm/markers every this many steps "
                     "(and at each episode's end); 0: none (the arena's still once per episode)"),
    "respawn": (False, "hold the lockstep while an agent's process is gone, until a new one "
                "joins (swarm-nf run --respawn sets it)"),
    "respawn_file": ("", "under respawn: where the launcher lists the agent processes it "
                     "started again; a new writer of an agent is only taken as its next process "
                     "once listed there"),
    "events_file": ("", "append every episode event sent here, one JSON line each (the run's "
                    "record that swarm-nf run reads); empty: nowhere"),
}
_WORLD_TIMEOUT = ("seconds without a message from the world after which this node ends by "
                  "itself (an agent saves its learner first); 0: wait for ever")
_AGENT_PARAMS: dict[str, tuple[Any, str]] = {
    "learning": (True, "false freezes the learner's weights (evaluation)"),
    "greedy": (False, "select actions by argmax instead of the Boltzmann policy (Eq. 6)"),
    "temperature": (0.0, "Boltzmann temperature T; 0 takes the scenario's learner.temperature"),
    "checkpoint": ("", "save the learner here after each of its episodes and on shutdown"),
    "resume_from": ("", "start from this saved learner instead of a fresh one"),
    "diagnostics": (True, "publish TD error, V and net size after every update"),
    "recorder": (False, "a recorder records the run: subscribe to the poses (which the world "
                 "waits on) only once the recorder is matched on this agent's topics"),
    "world_timeout": (10.0, _WORLD_TIMEOUT),
    "diagnostics_every": (1, "publish the diagnostics after every this many updates of an "
                          "episode (and after its last); 1: after every update"),
    "checkpoint_every": (0, "also save the learner to checkpoint every this many updates; "
                         "0: only after each episode and on shutdown"),
    "rejoin": (0, "n > 0: this is the n-th new process of an agent whose process died in a run "
               "in progress (swarm-nf run --respawn sets it): resume from resume_from with its "
               "saved random stream, and act from the step the world announces"),
}
_RECORDER_PARAMS: dict[str, tuple[Any, str]] = {
    "bag_root": ("msg_bags", "folder of the bags"),
    "bag_name": ("", "bag name; default <scenario>-<time>"),
    "background": (False, "once every topic is matched, run this process's threads in "
                   "SCHED_IDLE while it keeps up, at normal priority while it lags (only for a "
                   "recorder in a process of its own; where the kernel does not let it leave "
                   "SCHED_IDLE, at normal priority)"),
    "writer_process": (False, "write the bag from a child process (for a recorder that "
                       "shares an executor with the lockstep nodes)"),
    "bag_compression": (COMPRESSIONS[0], f"chunk compression: {', '.join(COMPRESSIONS)}"),
    "world_timeout": (10.0, _WORLD_TIMEOUT),
    "diagnostics_every": (1, "the agents' diagnostics_every: the progress counts an agent's "
                          "diagnostics as written up to this many steps - 1 past the newest"),
    "marker_every": (_WORLD_PARAMS["marker_every"][0], "the world's marker_every: the progress "
                     "counts the frames on /swarm/markers as written up to this many steps - 1 "
                     "past the newest"),
    "world_events_file": ("", "the world's events_file: an end event is believed there when "
                          "the graph shows other publishers than the world on /swarm/episode"),
}


@dataclass(frozen=True)
class GuardSettings:
    """What a node does about foreign publishers and where it reports them."""

    allow_foreign_publishers: bool = False
    report_file: str = ""


@dataclass(frozen=True)
class WorldSettings:
    scenario: ScenarioConfig
    lockstep: LockstepConfig
    """How the world steps (mode, timeouts, the recorder window)."""
    guard: GuardSettings = GuardSettings()
    marker_every: int = 10
    """Steps between two frames of the agents' markers; 0: none."""
    events_file: str = ""
    """Where every episode event sent is appended (empty: nowhere)."""
    respawn_file: str = ""
    """Under respawn: the launcher's list of the agent processes it started again."""


@dataclass(frozen=True)
class RecorderSettings:
    scenario: ScenarioConfig
    """The run's scenario: which topics there are, and the bag's description."""
    bag_root: str
    bag_name: str
    """Empty: ``<scenario>-<time>``."""
    background: bool
    writer_process: bool
    bag_compression: Compression
    """The MCAP chunks' compression (zstd, lz4 or none)."""
    guard: GuardSettings = GuardSettings()
    world_timeout: float = 10.0
    """Seconds without a message from the world before the recorder closes its bag and ends."""
    step_period_ns: int = 100_000_000
    diagnostics_every: int = 1
    """What the agents were given (swarm_nf_ros.ros.recorder_progress)."""
    marker_every: int = 10
    """What the world was given (swarm_nf_ros.ros.recorder_progress)."""
    world_events_file: str = ""
    """The world's ``events_file`` (empty: none), read to confirm the run's end."""


@dataclass(frozen=True)
class AgentSettings:
    scenario: ScenarioConfig
    index: int
    learning: bool
    greedy: bool
    checkpoint: str
    resume_from: str
    diagnostics: bool
    recorder: bool
    guard: GuardSettings = GuardSettings()
    step_period_ns: int = 100_000_000
    world_timeout: float = 10.0
    """Seconds without a message from the world before the agent saves and ends."""
    diagnostics_every: int = 1
    """Diagnostics after every this many updates of an episode, and after its last."""
    checkpoint_every: int = 0
    """Also save every this many updates (0: at episode ends and on shutdown only)."""
    rejoin: int = 0
    """n > 0: the n-th new process of this agent, joining a run in progress."""


def _declare(node: Node, params: dict[str, tuple[Any, str]]) -> dict[str, Any]:
    values: dict[str, Any] = {}
    for name, (default, description) in params.items():
        descriptor = ParameterDescriptor(name=name, description=description, read_only=True)
        try:
            if isinstance(default, Parameter.Type):
                descriptor.type = ParameterType.PARAMETER_STRING_ARRAY
                node.declare_parameter(name, default, descriptor)
                try:
                    values[name] = list(node.get_parameter(name).value or [])
                except ParameterUninitializedException:
                    values[name] = []
            else:
                values[name] = node.declare_parameter(name, default, descriptor).value
        except InvalidParameterTypeException as exc:
            want = type(default).__name__
            raise ConfigError(f"parameter {name}: must be of type {want} ({exc})") from None
    return values


def _scenario(values: dict[str, Any]) -> ScenarioConfig:
    if values["episodes"] < 0:
        raise ConfigError(f"parameter episodes: must be >= 0, got {values['episodes']}")
    if values["seed"] < -1:
        raise ConfigError(f"parameter seed: must be >= 0 (or -1), got {values['seed']}")
    return resolve(
        None if values["config"] else values["scenario"], values["config"] or None,
        values["overrides"],
        episodes=values["episodes"] or None,
        seed=values["seed"] if values["seed"] >= 0 else None,
    )


def _guard(values: dict[str, Any]) -> GuardSettings:
    return GuardSettings(values["allow_foreign_publishers"], values["report_file"])


def _positive(name: str, value: float) -> None:
    if not (math.isfinite(value) and value > 0):
        raise ConfigError(f"parameter {name}: must be a number > 0, got {value!r}")


def read_world_settings(node: Node) -> WorldSettings:
    values = _declare(node, {**_SCENARIO_PARAMS, **_GUARD_PARAMS, **_WORLD_PARAMS})
    scenario = _scenario(values)
    _positive("step_period", values["step_period"])
    try:
        lockstep = LockstepConfig(
            mode=values["mode"],
            step_period_ns=round(values["step_period"] * 1e9),
            rate_hz=values["rate_hz"],
            action_timeout=values["action_timeout"],
            start_timeout=values["start_timeout"],
            max_missed=values["max_missed"],
            recorder=values["recorder"],
            recorder_window=values["recorder_window"],
            recorder_timeout=values["recorder_timeout"],
            respawn=values["respawn"],
        )
    except ConfigError as exc:  # its fields are named as the parameters are
        raise ConfigError(f"parameter {exc}") from None
    if values["marker_every"] < 0:
        raise ConfigError(f"parameter marker_every: must be >= 0, got {values['marker_every']}")
    return WorldSettings(
        scenario=scenario, lockstep=lockstep, guard=_guard(values),
        marker_every=values["marker_every"], events_file=values["events_file"],
        respawn_file=values["respawn_file"],
    )


def read_recorder_settings(node: Node) -> RecorderSettings:
    values = _declare(node, {**_SCENARIO_PARAMS, **_GUARD_PARAMS, **_RECORDER_PARAMS})
    _positive("step_period", values["step_period"])
    compression = values["bag_compression"]
    if compression not in COMPRESSIONS:
        raise ConfigError(f"parameter bag_compression: must be one of {', '.join(COMPRESSIONS)}, "
                          f"got {compression!r}")
    return RecorderSettings(
        scenario=_scenario(values),
        bag_root=values["bag_root"],
        bag_name=values["bag_name"],
        background=values["background"],
        writer_process=values["writer_process"],
        guard=_guard(values),
        bag_compression=compression,
        world_timeout=check_world_timeout(values["world_timeout"]),
        step_period_ns=round(values["step_period"] * 1e9),
        diagnostics_every=_at_least_one("diagnostics_every", values["diagnostics_every"]),
        marker_every=_non_negative("marker_every", values["marker_every"]),
        world_events_file=values["world_events_file"],
    )


def initial_learner(scenario: ScenarioConfig, index: int, resume_from: str = "") -> str:
    """The learner file agent ``index`` starts from ("" for a fresh one), as ``swarm-nf
    train`` chooses it for run 0: ``resume_from``, else ``experiment.init_from``'s
    ``run_0/agent_<i>.npz``. A pretraining (``experiment.pretrain``, paper-d's) is not run
    through ROS: refused (:class:`ConfigError`) unless a learner is given."""
    from swarm_nf_ros.train import learner_path

    exp = scenario.experiment
    if resume_from:
        return resume_from
    if exp.init_from is not None:
        return str(learner_path(Path(exp.init_from), 0, index))
    if exp.pretrain is not None:
        raise ConfigError(
            f"experiment.pretrain: {scenario.name} starts from {exp.pretrain}'s learners, and "
            f"swarm-nf run does not pretrain: train them (swarm-nf train --scenario "
            f"{exp.pretrain} --runs 1 --out DIR) and add --set experiment.init_from=DIR/learners")
    return ""


def _non_negative(name: str, value: int) -> int:
    if value < 0:
        raise ConfigError(f"parameter {name}: must be >= 0, got {value}")
    return value


def _at_least_one(name: str, value: int) -> int:
    if value < 1:
        raise ConfigError(f"parameter {name}: must be >= 1, got {value}")
    return value


def read_agent_settings(node: Node, index: int) -> AgentSettings:
    """``index`` names the node (agent_<i>), so it is given before any parameter is read."""
    values = _declare(node, {**_SCENARIO_PARAMS, **_GUARD_PARAMS, **_AGENT_PARAMS})
    scenario = _scenario(values)
    n = scenario.world.n_agents
    if not 0 <= index < n:
        raise ConfigError(f"index: must be 0..{n - 1} for {scenario.name}, got {index}")
    _positive("step_period", values["step_period"])
    if values["temperature"] < 0 or not math.isfinite(values["temperature"]):
        raise ConfigError(f"parameter temperature: must be >= 0, got {values['temperature']!r}")
    if values["temperature"] > 0:
        scenario = apply_overrides(scenario, [{"learner": {"temperature": values["temperature"]}}])
    return AgentSettings(
        scenario=scenario,
        index=index,
        learning=values["learning"],
        greedy=values["greedy"],
        checkpoint=values["checkpoint"],
        resume_from=initial_learner(scenario, index, values["resume_from"]),
        diagnostics=values["diagnostics"],
        recorder=values["recorder"],
        guard=_guard(values),
        step_period_ns=round(values["step_period"] * 1e9),
        world_timeout=check_world_timeout(values["world_timeout"]),
        diagnostics_every=_at_least_one("diagnostics_every", values["diagnostics_every"]),
        checkpoint_every=_non_negative("checkpoint_every", values["checkpoint_every"]),
        rejoin=_non_negative("rejoin", values["rejoin"]),
    )


_BRIDGE_PARAMS: dict[str, tuple[Any, str]] = {
    "port": (8765, "TCP port of the Foxglove WebSocket server (0: any free port)"),
    "address": ("127.0.0.1", "address the server binds to (127.0.0.1: this machine only)"),
    "backlog": (1024, "messages the server queues per client before it drops that client's "
                "oldest"),
}


@dataclass(frozen=True)
class BridgeSettings:
    scenario: ScenarioConfig
    """The run's scenario: which topics there are."""
    port: int
    address: str
    backlog: int


def read_bridge_settings(node: Node) -> BridgeSettings:
    values = _declare(node, {**_SCENARIO_PARAMS, **_BRIDGE_PARAMS})
    if not 0 <= values["port"] <= 65535:
        raise ConfigError(f"parameter port: must be 0-65535, got {values['port']}")
    if values["backlog"] < 1:
        raise ConfigError(f"parameter backlog: must be >= 1, got {values['backlog']}")
    if not values["address"]:
        raise ConfigError("parameter address: must not be empty")
    return BridgeSettings(scenario=_scenario(values), port=values["port"],
                          address=values["address"], backlog=values["backlog"])
