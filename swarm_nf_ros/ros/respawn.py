"""``swarm-nf run --respawn K``: a dead agent process is started again, at most K times per
agent, from its latest checkpoint. No rclpy: the launcher asks :class:`Respawner` after each
spin whether an agent process has died, and it starts the new one.

What each part does (docs/ros.md, "Agents that die and come back"):

- an agent saves its learner atomically after each of its episodes (and every
  ``checkpoint_every`` updates, if set);
- the world (``respawn``) holds the lockstep while an agent's process is gone, and announces
  ``back`` when a new one has joined, with the step it goes on from;
- the launcher waits until the dead process has left the ROS graph (its participant's lease
  runs out, up to 10 s), so that the new one is never a second writer of the agent beside it;
- it then copies the dead agent's latest checkpoint to ``learners/agent_<i>.resume-<n>.npz``
  (the file the new process resumed from stays as it was), starts ``agent_node`` with
  ``resume_from`` that copy and ``rejoin`` n, and lists the new process, with its process id,
  in the world's ``respawn_file``. The world takes a new writer of the agent as that process
  only once it is listed there (and, where the GIDs carry process ids, in that process); any
  other new writer is foreign. The new process goes on with the episode in progress
  (:mod:`swarm_nf_ros.ros.rejoin`);
- ``run.json`` lists every restart (:class:`Restart`).
"""

from __future__ import annotations

import json
import shutil
import subprocess
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from swarm_nf_ros.ros.events import AgentBack

__all__ = ["Restart", "Respawner", "read_started"]


def read_started(path: Path) -> dict[tuple[str, int], int]:
    """The launcher's ``respawn_file``: the process id of every new agent process it started,
    by (agent, process number); empty if there is none yet. Lines that are not one are
    skipped."""
    try:
        lines = path.read_text().splitlines()
    except (FileNotFoundError, UnicodeDecodeError):
        return {}
    out: dict[tuple[str, int], int] = {}
    for line in lines:
        try:
            row = json.loads(line)
            out[(str(row["agent"]), int(row["process"]))] = int(row["pid"])
        except (ValueError, TypeError, KeyError):
            continue
    return out


@dataclass
class Restart:
    """One new process of an agent, as ``run.json`` lists it."""

    agent: str
    process: int
    """1 for the agent's first new process, 2 for the next, ..."""
    died_s: float
    """When its predecessor was found dead, in seconds since the launch."""
    exit: int | None
    """The predecessor's exit status (negative: the signal that killed it)."""
    resumed_from: str | None
    """The checkpoint it resumed from (a copy the run does not overwrite); None: a fresh
    learner (the agent had not saved one yet)."""
    learner_sha256: str | None
    """The digest of that checkpoint's learner (:func:`swarm_nf_ros.ros.rejoin.learner_digest`),
    which the new process logs as it starts."""
    started_s: float | None = None
    """When the new process was started (once the dead one had left the ROS graph); None: it
    never left it while the run went on."""
    episode: int | None = None
    """Where the world went on with it (its ``back`` event); None if it never came back."""
    step: int | None = None
    held_s: float | None = None
    """Wall seconds the world held the lockstep for it."""

    def as_json(self) -> dict[str, Any]:
        return dict(vars(self))


class Respawner:
    """Starts a new process for each agent that died in a run in progress, at most ``limit``
    times per agent, once the dead one has left the ROS graph."""

    def __init__(
        self, limit: int, learners: Path, start: Callable[[str, Sequence[str]], Any],
        t0: float, started_file: Path,
    ) -> None:
        """``start(name, extra_ros_args)`` starts node ``name``'s process with these ROS
        arguments after its usual ones and returns it (with its ``pid``); ``t0`` is the launch's
        monotonic time; ``started_file`` the world's ``respawn_file``."""
        self.limit = limit
        self.learners = learners
        self.restarts: list[Restart] = []
        self.started_file = started_file
        self._start = start
        self._t0 = t0
        self._count: dict[str, int] = {}
        self._dead: dict[str, Restart] = {}
        """Agents found dead whose new process waits for the old one to leave the graph."""

    def check(
        self, procs: dict[str, subprocess.Popen[bytes]], now: float, gone: Callable[[str], bool]
    ) -> None:
        """Call while the run is in progress: replace each agent process of ``procs`` that has
        died (any exit before the end of the run) by a new one, up to the limit, as soon as
        ``gone(name)`` says the graph shows none of the dead one's writers."""
        for name, proc in list(procs.items()):
            code = proc.poll()
            if not name.startswith("agent_") or code is None:
                continue
            restart = self._dead.get(name)
            if restart is None:
                n = self._count.get(name, 0) + 1
                if n > self.limit:
                    continue
                self._count[name] = n
                restart = Restart(agent=name, process=n, died_s=round(now - self._t0, 3),
                                  exit=code, resumed_from=None, learner_sha256=None)
                self.restarts.append(restart)
                self._dead[name] = restart
                print(f"{name} died ({'exit' if code >= 0 else 'signal'} {abs(code)}): new "
                      f"process {n} of {self.limit} once the dead one has left the ROS graph")
            if gone(name):
                del self._dead[name]
                procs[name] = self._respawn(restart, now)

    def _respawn(self, restart: Restart, now: float) -> Any:
        from swarm_nf_ros.core.actor_critic import FuzzyActorCritic
        from swarm_nf_ros.errors import CheckpointError
        from swarm_nf_ros.ros.rejoin import learner_digest

        name, n = restart.agent, restart.process
        target = self.learners / f"{name}.resume-{n}.npz"
        copy: Path | None = target
        try:
            shutil.copyfile(self.learners / f"{name}.npz", target)  # saved atomically: whole
            restart.learner_sha256 = learner_digest(FuzzyActorCritic.load(target).state_arrays())
        except (FileNotFoundError, CheckpointError):
            copy = None  # died before its first save: it starts afresh
        extra = ["-p", f"rejoin:={n}"] + ([] if copy is None else ["-p", f"resume_from:={copy}"])
        restart.resumed_from = None if copy is None else str(copy)
        restart.started_s = round(now - self._t0, 3)
        print(f"{name}: new process {n} of {self.limit}"
              + (f", from {copy}" if copy else ", from a fresh learner"))
        proc = self._start(name, extra)
        with open(self.started_file, "a") as fh:  # the world takes its writers from now on
            fh.write(json.dumps({"agent": name, "process": n, "pid": proc.pid}) + "\n")
        return proc

    def on_back(self, events: Sequence[AgentBack]) -> None:
        """Attach the world's ``back`` events to the restarts they answer."""
        by_process: Mapping[tuple[int, int], AgentBack] = {(e.agent, e.returns): e for e in events}
        for r in self.restarts:
            back = by_process.get((int(r.agent.removeprefix("agent_")), r.process))
            if back is not None:
                r.episode, r.step, r.held_s = back.episode, back.step, round(back.held_s, 3)
