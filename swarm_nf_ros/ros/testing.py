"""The whole ROS system in your own tests: world, agents and optionally the recorder in-process.

:func:`running_system` builds the nodes in an rclpy context of their own, on a domain id of
their own, with discovery kept to this machine (``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``),
so tests never hear each other or anyone else. Every wait spins the executor until a condition
holds or a deadline passes; a missed deadline raises :class:`SystemTimeout` saying what was
awaited and where the world stood. The pytest fixture :func:`swarm_system` (enable it with
``pytest_plugins = ["swarm_nf_ros.ros.testing"]``) gives each test its own domain id.
docs/testing.md has an example.
"""

from __future__ import annotations

import contextlib
import itertools
import os
import random
import subprocess
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

from rclpy.parameter import Parameter

from swarm_nf_ros.errors import SwarmNfError
from swarm_nf_ros.ros.agent_node import AgentNode
from swarm_nf_ros.ros.events import EpisodeRecord
from swarm_nf_ros.ros.launch.plan import node_commands
from swarm_nf_ros.ros.runtime import remove_stale_shm, spin_until, use_fast_discovery
from swarm_nf_ros.ros.system import InProcessRun, run_in_process
from swarm_nf_ros.ros.world_node import WorldNode

__all__ = [
    "DOMAIN_IDS",
    "RunningSystem",
    "SystemResult",
    "SystemTimeout",
    "next_domain_id",
    "node_commands",
    "poll_until",
    "running_system",
    "stop_processes",
    "swarm_system",
]

DOMAIN_IDS = range(100, 200)
"""The domain ids :func:`next_domain_id` hands out (DDS derives its ports from the id; these
stay clear of the default 0 and of what ``swarm-nf run`` picks, 1-100)."""

# A random start per process, so that two test sessions on one machine rarely meet.
_next_ids = itertools.count(random.Random(os.getpid()).randrange(len(DOMAIN_IDS)))


def next_domain_id() -> int:
    """A domain id of :data:`DOMAIN_IDS` not handed out before in this process (until all of
    them have been)."""
    return DOMAIN_IDS[next(_next_ids) % len(DOMAIN_IDS)]


class SystemTimeout(SwarmNfError, TimeoutError):
    """A condition a test waited for did not hold within its deadline."""


@dataclass(frozen=True)
class SystemResult:
    """How a run ended."""

    episodes: tuple[EpisodeRecord, ...]
    """Every episode the world reported."""
    error: str | None
    """Why the world aborted the run; None if it finished."""
    bag: Path | None
    """The finalised bag folder, when the run was recorded."""


class RunningSystem:
    """The nodes of one in-process run (see :func:`running_system`)."""

    def __init__(self, run: InProcessRun, bag: Path | None) -> None:
        self.run = run
        self.bag = bag

    @property
    def world(self) -> WorldNode:
        return self.run.world

    @property
    def agents(self) -> list[AgentNode]:
        return list(self.run.agents)

    @property
    def episodes(self) -> tuple[EpisodeRecord, ...]:
        """The episodes reported so far."""
        return tuple(self.run.world.records)

    def wait_until(self, predicate: Callable[[], bool], timeout_s: float, what: str) -> None:
        """Spin until ``predicate()`` holds; :class:`SystemTimeout` after ``timeout_s`` seconds,
        naming ``what`` was awaited."""
        if not spin_until(self.run.executor, predicate, timeout_s):
            raise SystemTimeout(f"{what}: not within {timeout_s:g} s ({self._state()})")

    def wait_finished(self, timeout_s: float = 60.0) -> SystemResult:
        """Spin until every node is done (the world finished or aborted the run, and the
        recorder closed its bag)."""
        self.wait_until(self.run.finished, timeout_s, "the end of the run")
        return SystemResult(self.episodes, self.run.world.error, self.bag)

    def _state(self) -> str:
        lockstep = self.run.world.lockstep
        waiting = ", ".join(sorted(lockstep.awaited)) or "nobody"
        return (f"world {lockstep.phase.value}, episode {lockstep.episode}, step {lockstep.t}, "
                f"waiting for {waiting}" + (", holding for the recorder" if lockstep.held else ""))


def _parameters(values: Mapping[str, Any]) -> list[Parameter]:
    return [Parameter(k, value=list(v) if isinstance(v, tuple) else v) for k, v in values.items()]


@contextlib.contextmanager
def _localhost_discovery() -> Iterator[None]:
    """ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST while a context initialises (rcl reads it then)."""
    key = "ROS_AUTOMATIC_DISCOVERY_RANGE"
    previous = os.environ.get(key)
    os.environ[key] = "LOCALHOST"
    try:
        yield
    finally:
        if previous is None:
            del os.environ[key]
        else:
            os.environ[key] = previous


@contextlib.contextmanager
def running_system(
    scenario: str = "paper-b-swarm",
    *,
    episodes: int,
    seed: int = 0,
    overrides: Sequence[str] = (),
    config: str | Path | None = None,
    domain_id: int | None = None,
    bag_root: str | Path | None = None,
    bag_name: str = "bag",
    world_params: Mapping[str, Any] | None = None,
    agent_params: Mapping[int, Mapping[str, Any]] | None = None,
    recorder_params: Mapping[str, Any] | None = None,
    executor_kind: str | None = None,
) -> Iterator[RunningSystem]:
    """The world and every agent of ``scenario`` (or of the YAML file ``config``) on one
    executor, ``episodes`` episodes from ``seed`` with ``section.key=value`` ``overrides``;
    with ``bag_root``, also the recorder, writing ``bag_root/bag_name``.

    ``world_params``, ``agent_params`` (per agent index) and ``recorder_params`` are further
    ROS parameters (docs/ros.md's parameter table). ``domain_id`` defaults to
    :func:`next_domain_id`. The nodes are destroyed and the context shut down on leaving (a
    recorder still running closes its bag).
    """
    shared: dict[str, Any] = {"episodes": episodes, "seed": seed}
    if config is not None:
        shared["config"] = str(config)
    else:
        shared["scenario"] = scenario
    if overrides:
        shared["overrides"] = list(overrides)
    recorder = None
    bag = None
    if bag_root is not None:
        shared["recorder"] = True  # the world and the agents wait for it
        bag = Path(bag_root) / bag_name
        # The recorder's progress counts the frames with the world's marker_every.
        every = {k: v for k, v in (world_params or {}).items() if k == "marker_every"}
        recorder = _parameters({"bag_root": str(bag_root), "bag_name": bag_name, **every,
                                **(recorder_params or {})})
    use_fast_discovery()
    with _localhost_discovery():
        run = run_in_process(
            _parameters(shared),
            domain_id=next_domain_id() if domain_id is None else domain_id,
            agent_params={i: _parameters(p) for i, p in (agent_params or {}).items()},
            world_params=_parameters(world_params or {}),
            recorder_params=recorder,
            executor_kind=executor_kind,
        )
    try:
        yield RunningSystem(run, bag)
    finally:
        run.close()


try:
    import pytest
except ImportError:  # the fixture only where pytest is installed
    pass
else:

    @pytest.fixture
    def swarm_system() -> Callable[..., contextlib.AbstractContextManager[RunningSystem]]:
        """:func:`running_system` on a domain id of this test's own."""
        return partial(running_system, domain_id=next_domain_id())


# --- nodes started as processes of their own, as a user starts them by hand -----------------


def poll_until(
    predicate: Callable[[], bool], timeout_s: float, what: str, interval_s: float = 0.05
) -> None:
    """Until ``predicate()`` holds, asking every ``interval_s``: for conditions that no executor
    of this process can wait on (other processes, the ROS graph that rmw's own threads fill, a
    socket). :class:`SystemTimeout` after ``timeout_s``, naming ``what`` was awaited."""
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() >= deadline:
            raise SystemTimeout(f"{what}: not within {timeout_s:g} s")
        time.sleep(interval_s)


def stop_processes(procs: Mapping[str, subprocess.Popen[Any]]) -> None:
    """Kill what is still running and remove the shared memory the dead left behind."""
    for p in procs.values():
        if p.poll() is None:
            p.kill()
            p.wait()
    remove_stale_shm()
