"""The world's stepping protocol as a state machine: plain calls with the time in, what to publish
out. No rclpy: :class:`~swarm_nf_ros.ros.world_node.WorldNode` feeds it what it hears and
publishes what it returns, and the tests drive it without a ROS graph (tests/ros/test_lockstep.py).

Lockstep (``mode: lockstep``): the world starts only when every agent (and, with ``recorder``,
the recorder) is matched on every topic, else, after ``start_timeout``, it aborts naming who is
missing. Then, for each step t, it sends each travelling agent's reward (with a
:class:`~swarm_nf_ros.ros.names.Status`) and all poses, stamped with sim time t * step period,
and waits for every travelling agent's action stamped t. An action missing after
``action_timeout`` counts as "stay"; after ``max_missed`` in a row the agent is declared lost and
the run is aborted with a report. Episodes run back to back; an episode's start takes a step of
sim time of its own, so stamps never repeat. In ``mode: realtime`` the world steps whenever
:meth:`Lockstep.realtime_step` is called (the node's ``rate_hz`` timer) with each agent's latest
action.

With a recorder (``recorder`` and ``recorder_window`` > 0, lockstep only) the world also holds
what would overrun a writer's history past what the recorder reports written on every topic
(:meth:`Lockstep.on_progress`; swarm_nf_ros.ros.recorder_progress): a recorder short of CPU
then slows the run instead of losing messages. It holds

- a step while it would run more than ``recorder_window`` steps ahead of that progress (the
  per-step writers keep :data:`~swarm_nf_ros.ros.names.STEP_HISTORY` steps; the frames of
  /swarm/markers come at most one a step);
- a step while the events sent past the progress, and as many as one step can send, would be
  more than the events' writer keeps (:data:`~swarm_nf_ros.ros.names.EVENT_HISTORY`): short
  episodes send several a step;
- an episode's start while the progress has not reached the last episode's start: the arena's
  markers, which the next start replaces, have a writer that keeps one.

A recorder that reports nothing for ``recorder_timeout`` seconds while the world holds is not
waited for (one warning) until it reports again.

With ``respawn`` (lockstep only; ``swarm-nf run --respawn K``) an agent whose process is gone
(:meth:`Lockstep.on_agent_lost`: its action writer lost its DDS liveliness) holds the lockstep:
no action times out and no step is taken (announced once, ``missing``) until a new process of it
has joined (:meth:`Lockstep.on_agent_back`, announced as ``back``: the step it goes on from and
whether the world waits for its action there); after ``start_timeout`` missing, the run is
aborted.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from enum import Enum
from typing import Literal, Protocol, get_args

from swarm_nf_ros.errors import ConfigError
from swarm_nf_ros.ros.events import (
    AgentArrived,
    AgentBack,
    AgentMissing,
    EpisodeEnded,
    EpisodeRecord,
    EpisodeStarted,
    Event,
    RunAborted,
    RunFinished,
)
from swarm_nf_ros.ros.names import EVENT_HISTORY, STEP_HISTORY, Status
from swarm_nf_ros.world import Action, Position, StepInfo

__all__ = [
    "Done",
    "Lockstep",
    "LockstepConfig",
    "LockstepWorld",
    "Log",
    "Mode",
    "Output",
    "Phase",
    "SendEvent",
    "SendReward",
    "SendState",
]

Mode = Literal["lockstep", "realtime"]


@dataclass(frozen=True)
class LockstepConfig:
    """How the world steps; validated on construction (:class:`ConfigError` names the field)."""

    mode: Mode = "lockstep"
    """``lockstep``: step once every action for the step is in; ``realtime``: at ``rate_hz``."""
    step_period_ns: int = 100_000_000
    """Sim time one step advances /clock."""
    rate_hz: float = 10.0
    """Steps per wall second in realtime mode."""
    action_timeout: float = 5.0
    """Wall seconds to wait for an action before it counts as stay."""
    start_timeout: float = 30.0
    """Wall seconds to wait for every agent (and the recorder) to be matched."""
    max_missed: int = 3
    """Consecutive missed actions after which an agent is declared lost."""
    recorder: bool = False
    """A recorder records the run: wait for it at the start (and, with a window, while stepping)."""
    recorder_window: int = 90
    """Steps the world may run ahead of the recorder's progress; 0 never waits for it."""
    recorder_timeout: float = 5.0
    """Wall seconds the world holds for a silent recorder before it steps on without it (until
    it reports again)."""
    respawn: bool = False
    """Hold the lockstep while an agent's process is missing, until a new one is back (lockstep
    only; ``swarm-nf run --respawn``); it may stay missing for ``start_timeout``."""

    def __post_init__(self) -> None:
        if self.mode not in get_args(Mode):
            raise ConfigError(f"mode: must be lockstep or realtime, got {self.mode!r}")
        for name in ("rate_hz", "action_timeout", "start_timeout", "recorder_timeout"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ConfigError(f"{name}: must be a number > 0, got {value!r}")
        if self.step_period_ns <= 0:
            raise ConfigError(f"step_period: must be > 0, got {self.step_period_ns} ns")
        if self.max_missed < 1:
            raise ConfigError(f"max_missed: must be >= 1, got {self.max_missed}")
        if not 0 <= self.recorder_window < STEP_HISTORY:
            raise ConfigError(
                f"recorder_window: must be 0..{STEP_HISTORY - 1} (below the writers' history "
                f"of {STEP_HISTORY} steps), got {self.recorder_window}"
            )

    @property
    def gated(self) -> bool:
        """Steps wait for the recorder's progress (see the module docstring)."""
        return self.recorder and self.recorder_window > 0 and self.mode == "lockstep"


class LockstepWorld(Protocol):
    """What the protocol needs of a world: the ParallelEnv calls of
    :class:`swarm_nf_ros.world.SwarmWorld`."""

    @property
    def possible_agents(self) -> Sequence[str]: ...

    @property
    def agents(self) -> Sequence[str]:
        """The agents still travelling in this episode."""

    @property
    def positions(self) -> Mapping[str, Position]: ...

    @property
    def step_count(self) -> int: ...

    def reset(self) -> object: ...

    def step(self, actions: dict[str, Action]) -> tuple[
        object, Mapping[str, float], Mapping[str, bool], Mapping[str, bool],
        Mapping[str, StepInfo],
    ]: ...


# --- what the state machine asks its node to do, in order -------------------------------------
# Plain slotted records, not frozen ones: a few are made every step, and a frozen dataclass
# costs three times as much to build. Nothing changes them once made.


@dataclass(slots=True)
class SendReward:
    """Publish agent ``index``'s reward message."""

    index: int
    ns: int
    reward: float
    status: Status
    episode: int
    crashed: bool = False


@dataclass(slots=True)
class SendState:
    """Publish every agent's pose, then /clock, stamped ``ns``."""

    ns: int
    positions: tuple[Position, ...]


@dataclass(slots=True)
class SendEvent:
    """Publish an episode event stamped ``ns``."""

    ns: int
    event: Event


@dataclass(slots=True)
class Log:
    """Log a line; ``throttle_s`` > 0: at most once per that many seconds."""

    level: Literal["info", "warning", "error"]
    text: str
    throttle_s: float = 0.0


@dataclass(slots=True)
class Done:
    """The run is over: ``error`` is None when it finished, else why it was aborted."""

    error: str | None


Output = SendReward | SendState | SendEvent | Log | Done


class Phase(Enum):
    WAITING = "waiting"
    """For every agent (and the recorder) to be matched."""
    RUNNING = "running"
    DONE = "done"


class Lockstep:
    """One run of ``episodes`` episodes of ``world``. Every method takes ``now``, a monotonic
    time in seconds, and returns the outputs to apply in order."""

    def __init__(
        self, world: LockstepWorld, config: LockstepConfig, episodes: int, now: float
    ) -> None:
        self.world = world
        self.config = config
        self.episodes = episodes
        self.names = list(world.possible_agents)
        self._index = {name: i for i, name in enumerate(self.names)}
        self.phase = Phase.WAITING
        self.records: list[EpisodeRecord] = []
        self.error: str | None = None
        self.t = 0
        """Global step counter: sim time is t * step period and never goes back."""
        self.episode = 0
        self.timeouts = 0
        """Actions counted as stay in the current episode."""
        self.holds = 0
        """Steps held for the recorder."""
        self.gated = config.gated
        """Whether steps still wait for the recorder (no longer once it timed out)."""
        self._period = config.step_period_ns
        self._realtime = config.mode == "realtime"
        self._created = now
        self._actions: dict[str, Action] = {}
        self._waiting: set[str] = set()
        self._sent_at = now
        self._missed = [0] * len(self.names)
        self._arrivals: list[int | None] = []
        self._latest: dict[str, Action] = {}
        self._recorded_t = -1
        """The last step the recorder reports written."""
        self._recorded_ns = -1
        self._recorded_at = now
        self._held_since: float | None = None
        self._held_start = False
        """What is held for the recorder is the next episode's start, not a step."""
        self._sent_events: deque[int] = deque()
        """With a recorder window: the stamps of the events sent past the recorder's progress."""
        self._events_per_step = min(len(self.names) + 3, EVENT_HISTORY)
        """At most: every agent's arrival, the episode's end, the run's end, the next start."""
        self._start_ns = 0
        """The stamp of the current episode's start."""
        self.missing: dict[int, float] = {}
        """Under ``respawn``: the agents whose process is gone, and since when."""
        self.returns = [0] * len(self.names)
        """Under ``respawn``: per agent, how many new processes of it have joined the run."""
        self._stalled = False
        """Every action of the step is in, but an agent is missing: step once it is back."""

    @property
    def ns(self) -> int:
        """Sim time of the current step, in nanoseconds."""
        return self.t * self._period

    @property
    def awaited(self) -> frozenset[str]:
        """The agents whose action for the current step has not come yet."""
        return frozenset(self._waiting)

    @property
    def held(self) -> bool:
        """A step is being held for the recorder."""
        return self._held_since is not None

    # --- inputs ---------------------------------------------------------------------------------

    def check_start(self, now: float, missing: Sequence[str]) -> list[Output]:
        """While waiting: start once nothing is ``missing`` (names not yet matched on every
        topic), abort after ``start_timeout``."""
        out: list[Output] = []
        if self.phase is not Phase.WAITING:
            return out
        if not missing:
            self.phase = Phase.RUNNING
            self._start_episode(now, out)
        elif now - self._created > self.config.start_timeout:
            self._abort(
                f"start timeout after {self.config.start_timeout:g} s: "
                f"not matched on every topic: {', '.join(missing)}", out,
            )
        return out

    def tick(self, now: float) -> list[Output]:
        """Called often (the node's 10 ms timer): the action and recorder timeouts."""
        out: list[Output] = []
        if self.phase is not Phase.RUNNING or self._realtime:
            return out
        if self.missing:
            since = min(self.missing.values())
            if now - since > self.config.start_timeout:
                gone = ", ".join(self.names[i] for i in sorted(self.missing))
                self._abort(f"{gone} lost: missing for {now - since:.1f} s, no new process "
                            f"joined (episode {self.episode}, step {self.world.step_count})", out)
            return out  # no action times out while its process may be coming back
        if self._waiting and now - self._sent_at > self.config.action_timeout:
            self._time_out(now, out)
        elif self._held_since is not None:
            quiet = now - max(self._held_since, self._recorded_at)
            if quiet > self.config.recorder_timeout:
                out.append(Log("warning", f"the recorder reported nothing for {quiet:.1f} s: "
                               "stepping on without waiting for it until it reports again (it "
                               "may lose messages)"))
                self.gated = False
                self._release(now, out)
        return out

    def on_action(self, now: float, index: int, ns: int, action: Action) -> list[Output]:
        """Agent ``index``'s action for the state stamped ``ns``."""
        out: list[Output] = []
        if self.phase is not Phase.RUNNING:
            return out
        name = self.names[index]
        if self._realtime:
            self._latest[name] = action
            return out
        if ns != self.ns or name not in self._waiting:
            return out  # late (already counted as stay) or duplicate
        self._actions[name] = action
        self._missed[index] = 0
        self._waiting.discard(name)
        if not self._waiting:
            self._advance(now, out)
        return out

    def on_progress(self, now: float, recorded_ns: int) -> list[Output]:
        """The recorder has written everything up to the stamp ``recorded_ns`` (on the topics
        swarm_nf_ros.ros.recorder_progress counts)."""
        out: list[Output] = []
        self._recorded_ns = max(self._recorded_ns, recorded_ns)
        self._recorded_t = self._recorded_ns // self._period
        self._recorded_at = now
        sent = self._sent_events
        while sent and sent[0] <= self._recorded_ns:
            sent.popleft()
        if self.config.gated and not self.gated and self.phase is Phase.RUNNING:
            self.gated = True  # it reports again after a silence: wait for it again
            out.append(Log("info", "the recorder reports again: waiting for it again"))
        if self._held_since is not None and self.phase is Phase.RUNNING and (
            not (self._start_ahead() if self._held_start else self._ahead_of_recorder())
        ):
            self._release(now, out)
        return out

    # --- respawn: agents whose process died and comes back ------------------------------------

    def _respawning(self) -> bool:
        return self.config.respawn and not self._realtime and self.phase is Phase.RUNNING

    def on_agent_lost(self, now: float, index: int) -> list[Output]:
        """Agent ``index``'s process is gone (its action writer is no longer alive)."""
        out: list[Output] = []
        if not self._respawning() or index in self.missing:
            return out
        self.missing[index] = now
        out.append(Log("warning", f"{self.names[index]} missing: holding the lockstep at "
                       f"episode {self.episode}, step {self.world.step_count} until it is back"))
        self._event(self.ns, AgentMissing(
            self.episode, index, self.world.step_count, self.config.start_timeout), out)
        return out

    def on_agent_alive(self, now: float, index: int) -> list[Output]:
        """Agent ``index``'s process, thought gone, is alive after all (it was only stalled)."""
        out: list[Output] = []
        if index in self.missing:
            del self.missing[index]
            out.append(Log("info", f"{self.names[index]} alive again"))
            self._go_on(now, out)
        return out

    def on_agent_back(self, now: float, index: int) -> list[Output]:
        """A new process of agent ``index`` has joined: it goes on from the current step."""
        out: list[Output] = []
        if not self._respawning():
            return out
        self.missing.pop(index, None)
        self.returns[index] += 1
        name = self.names[index]
        back = AgentBack(
            self.episode, index, self.world.step_count, self.ns, self.returns[index],
            acting=name in self._waiting, held_s=now - self._sent_at,
        )
        out.append(Log("info", f"{name} back (new process {back.returns}) after "
                       f"{back.held_s:.1f} s held, at episode {self.episode}, step {back.step}"))
        self._event(self.ns, back, out)
        self._missed[index] = 0
        self._go_on(now, out)
        return out

    def _go_on(self, now: float, out: list[Output]) -> None:
        """Nobody missing any more: the actions awaited get a fresh ``action_timeout``, and a
        step whose actions were all in is taken."""
        if self.missing:
            return
        self._sent_at = now
        if self._stalled and not self._waiting:
            self._stalled = False
            self._advance(now, out)

    def realtime_step(self, now: float) -> list[Output]:
        """Realtime mode: one step with each travelling agent's latest action."""
        out: list[Output] = []
        if self.phase is Phase.RUNNING:
            self._actions = {a: self._latest.get(a) for a in self.world.agents}
            self._step(now, out)
        return out

    def abort(self, error: str) -> list[Output]:
        """Stop the run now with ``error`` (a foreign publisher, say); nothing once it is over."""
        out: list[Output] = []
        if self.phase is not Phase.DONE:
            self._abort(error, out)
        return out

    # --- stepping -------------------------------------------------------------------------------

    def _start_episode(self, now: float, out: list[Output]) -> None:
        if self.episode:
            self.t += 1
        self.episode += 1
        self.world.reset()
        self.timeouts = 0
        self._arrivals = [None] * len(self.names)
        ns = self._start_ns = self.ns
        self._event(ns, EpisodeStarted(self.episode, 0), out)
        for i in range(len(self.names)):
            out.append(SendReward(i, ns, 0.0, Status.START, self.episode))
        self._send_state(ns, out)
        self._await_actions(now)

    def _await_actions(self, now: float) -> None:
        self._actions = {}
        self._waiting = set(self.world.agents)
        self._sent_at = now

    def _time_out(self, now: float, out: list[Output]) -> None:
        for name in sorted(self._waiting):
            i = self._index[name]
            self._actions[name] = None
            self._missed[i] += 1
            self.timeouts += 1
            out.append(Log(
                "warning",
                f"{name}: no action within {self.config.action_timeout:g} s, counted as stay",
                throttle_s=10.0,
            ))
            if self._missed[i] >= self.config.max_missed:
                self._abort(
                    f"{name} lost: no action for {self._missed[i]} steps in a row "
                    f"(episode {self.episode}, step {self.world.step_count})", out,
                )
                return
        self._waiting.clear()
        self._advance(now, out)

    def _event(self, ns: int, event: Event, out: list[Output]) -> None:
        out.append(SendEvent(ns, event))
        if self.config.gated:
            self._sent_events.append(ns)

    def _ahead_of_recorder(self) -> bool:
        """The next step would be more than ``recorder_window`` steps past the recorder's
        progress, or could send more events past it than the events' writer keeps."""
        if not self.gated:
            return False
        return (self.t + 1 - self._recorded_t > self.config.recorder_window
                or len(self._sent_events) + self._events_per_step > EVENT_HISTORY)

    def _start_ahead(self) -> bool:
        """The next episode's start would replace the arena's markers of this one (a writer
        that keeps one) before the recorder has written them: its progress is short of this
        episode's start."""
        return self.gated and self._recorded_ns < self._start_ns

    def _advance(self, now: float, out: list[Output]) -> None:
        """Step, unless that would run too far ahead of the recorder: then hold until it
        reports progress (:meth:`on_progress`) or times out (:meth:`tick`); hold while an
        agent is missing (:meth:`on_agent_back`)."""
        if self.missing:
            self._stalled = True
            return
        if self._ahead_of_recorder():
            self._held_since = now
            self.holds += 1
            return
        self._step(now, out)

    def _release(self, now: float, out: list[Output]) -> None:
        """Take the step, or start the episode, that was held for the recorder (a step not
        while an agent is missing)."""
        self._held_since = None
        if self._held_start:
            self._held_start = False
            self._start_episode(now, out)
            return
        if self.missing:
            self._stalled = True
            return
        self._step(now, out)

    def _step(self, now: float, out: list[Output]) -> None:
        world = self.world
        _obs, rewards, terms, truncs, infos = world.step(self._actions)
        self.t += 1
        ns = self.ns
        arrived = []
        for name, r in rewards.items():
            i = self._index[name]
            status = (
                Status.ARRIVED if terms[name]
                else Status.TRUNCATED if truncs[name]
                else Status.TRAVELLING
            )
            out.append(SendReward(i, ns, r, status, self.episode, infos[name].crash))
            if terms[name]:
                arrived.append(i)
        self._send_state(ns, out)
        for i in arrived:
            self._arrivals[i] = world.step_count
            self._event(ns, AgentArrived(self.episode, i, world.step_count), out)
        if world.agents:
            self._await_actions(now)
        else:
            self._end_episode(now, out)

    def _send_state(self, ns: int, out: list[Output]) -> None:
        positions = self.world.positions
        out.append(SendState(ns, tuple([positions[a] for a in self.names])))

    def _end_episode(self, now: float, out: list[Output]) -> None:
        record = EpisodeRecord(
            episode=self.episode,
            steps=self.world.step_count,
            capped=any(a is None for a in self._arrivals),
            arrivals=tuple(self._arrivals),
            timeouts=self.timeouts,
        )
        self.records.append(record)
        self._event(self.ns, EpisodeEnded(record), out)
        if self.episode >= self.episodes:
            self._finish(out)
        elif self._start_ahead():
            self._held_since, self._held_start = now, True
            self.holds += 1
        else:
            self._start_episode(now, out)

    # --- the end --------------------------------------------------------------------------------

    def _finish(self, out: list[Output]) -> None:
        self.phase = Phase.DONE
        self._event(self.ns, RunFinished(self.episode, self.t), out)
        held = f" (held {self.holds} times for the recorder)" if self.holds else ""
        out.append(Log("info", f"finished {self.episode} episodes, {self.t} steps{held}"))
        out.append(Done(None))

    def _abort(self, error: str, out: list[Output]) -> None:
        self.phase = Phase.DONE
        self.error = error
        out.append(Log("error", error))
        self._event(self.ns, RunAborted(error, self.episode), out)
        out.append(Done(error))
