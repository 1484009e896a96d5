"""What ``swarm-nf run`` is asked to do (:class:`LaunchOptions`), and where a launched run keeps
its files under ``out_dir``."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from swarm_nf_ros.config import ScenarioConfig
from swarm_nf_ros.errors import SwarmNfError

__all__ = [
    "LaunchOptions", "check_bag_name", "events_file", "learner_file", "report_file",
    "respawn_file",
]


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


def check_bag_name(name: str) -> str:
    """``--bag-name``: one path component that stays inside ``--bag-root`` (one line if not)."""
    if (not name or name in (".", "..") or "/" in name or "\\" in name or "\0" in name
            or name != name.strip()):
        raise SwarmNfError(f"--bag-name: must be one folder name inside --bag-root (no '/', "
                           f"not '.' or '..'), got {name!r}")
    return name


def learner_file(opts: LaunchOptions, index: int) -> Path:
    """Where agent ``index`` saves its learner (its ``checkpoint``)."""
    return (opts.out_dir / "learners" / f"agent_{index}.npz").resolve()


def report_file(opts: LaunchOptions, node: str) -> Path:
    """Where node ``node`` reports what its publisher guard saw (gathered into run.json)."""
    return (opts.out_dir / "logs" / f"{node}.guard.json").resolve()


def events_file(opts: LaunchOptions) -> Path:
    """The world's record of the events it sent: the run's record (run.json is built from it)."""
    return (opts.out_dir / "logs" / "world.events.jsonl").resolve()


def respawn_file(opts: LaunchOptions) -> Path:
    """Where the launcher lists the agent processes it started again (the world reads it)."""
    return (opts.out_dir / "logs" / "respawned.jsonl").resolve()
