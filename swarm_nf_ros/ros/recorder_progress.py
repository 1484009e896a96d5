"""What the recorder reports as its progress on ``/recorder/progress``. No rclpy: the recorder
feeds it the stamp of every message it has written and the episode events it has heard, and
publishes :meth:`RecorderProgress.advance` (tests/ros/test_recorder_progress.py drives it
without a ROS graph).

The progress is the newest stamp up to which the recorder has written every per-step topic that
is still being published: the minimum over the newest /clock, the newest /swarm/poses and, for
each agent still travelling in the current episode, the newest stamp written on its action
topic and on its reward topic, and what its diagnostics are complete up to (below). All of them
are stamped with the step's sim time (an action and the diagnostics after it with the step they
answer). The world sends step t's rewards and poses, and waits for every travelling agent's
action stamped t, before it steps to t + 1; so whenever it stands at step t, every counted topic
has its messages up to t sent, and the world, which holds only while it is more than
``recorder_window`` (>= 1) steps past the progress, never waits on a message that is not
already sent: no deadlock. (An action that timed out, counted as stay, is never sent, but an
agent that does not answer for ``max_missed`` steps in a row ends the run, so its newest action
stays within that many steps; past ``recorder_timeout`` the world stops waiting anyway.)

An agent's topics stop counting where they legitimately go silent, at the stamp of the event
that says so, and count again from the agent's next message (on any of its topics) newer than
that stamp, or the event that ends the silence, whichever the recorder sees first: events come
through an executor callback, the written messages through the drain timer, in either order.

- ``AgentArrived``: an arrived agent gets no more rewards and sends no more actions in that
  episode (only its last diagnostics). What its readers had not taken then is at most about the
  window: its writers write nothing more, so their history keeps it;
- ``EpisodeEnded`` (also for a truncated episode's agents, which get no arrival),
  ``RunFinished`` and ``RunAborted``: every agent;
- ``AgentMissing`` (respawn): its action and its diagnostics (the process that wrote them is
  gone; the world holds anyway until a new one is back), until ``AgentBack`` or a newer message;
- ``EpisodeStarted``: every agent counts again, and also once a /clock or a pose past the last
  episode's end is written (episodes run back to back, the next starting one step after the
  last one's end), whichever comes first. A topic whose reader is still behind on the last
  episode then holds the progress there until it has caught up, on messages already sent.

The progress reported never goes back (:meth:`RecorderProgress.advance`): a topic that counts
again with an older stamp only holds it where it is.

An agent's diagnostics come after every ``diagnostics_every``-th (K) update of an episode and
after its last: at most one per step, sometimes none for K - 1 steps, and none at all with
``diagnostics: false``. So they count only from the first one written (until then a reader that
lags on them is not waited for), and as complete up to K - 1 steps past the newest one: the next
one is not due before. Past an episode's start that bound moves to K - 1 steps past the start,
once the last episode's diagnostics are in (its last ones carry the agent's arrival, or the
episode's end); after ``AgentBack``, past the step the new process goes on from. With K = 1 (the
default) this is the newest stamp, as for the actions; with K > 1 the next one is always sent
before the world would hold on it (it holds only more than the window past the bound). The
recorder is told K (its ``diagnostics_every``; ``swarm-nf run --diagnostics-every`` passes it):
an agent given a smaller one is covered a little less (by the difference, in steps), and one
given a larger one by ``recorder_window`` - 1 or more could hold the world until
``recorder_timeout``.

Not covered: /swarm/markers, /swarm/episode (see swarm_nf_ros.ros.recorder); the gap between an
agent's arrival heard and its episode's end heard, during which the next episode's messages of
that agent do not hold the progress (the events' reader has to lag for that).
"""

from __future__ import annotations

from dataclasses import dataclass

from swarm_nf_ros.ros.events import (
    AgentArrived,
    AgentBack,
    AgentMissing,
    EpisodeEnded,
    EpisodeStarted,
    Event,
    RunAborted,
    RunFinished,
)
from swarm_nf_ros.ros.topics import CLOCK, POSES, action_topic, diagnostics_topic, reward_topic

__all__ = ["RecorderProgress"]


@dataclass(slots=True)
class _Series:
    """One counted topic: the newest stamp written, and where it went silent (None: it counts)."""

    newest: int | None = None
    silent_from: int | None = None

    def counts(self, latest: int | None) -> bool:
        """Whether it counts, given the agent's newest stamp on any of its topics: a message
        newer than the silence means a new episode (or a new process) has begun."""
        silent = self.silent_from
        return silent is None or (latest is not None and latest > silent)

    def silence(self, ns: int) -> None:
        self.silent_from = ns

    def wake(self) -> None:
        self.silent_from = None

    def write(self, ns: int) -> None:
        if self.newest is None or ns > self.newest:
            self.newest = ns


@dataclass(slots=True)
class _Diagnostics(_Series):
    """An agent's diagnostics: also where its current stretch of them began (an episode's
    start, or a new process's first step) and the stamp of the one it sent last before that."""

    base: int | None = None
    """The stamp of the current episode's start, or of the step a new process went on from."""
    end: int | None = None
    """The stamp of the agent's last step in the current episode (arrival or the episode's
    end), once heard: its last diagnostics of the episode carry it."""
    owed: int | None = None
    """The ``end`` of the episode before ``base``: what the diagnostics of that episode end
    with (None: nothing owed, as after a new process)."""

    def bound(self, span: int, period: int) -> int:
        """The stamp up to which every diagnostics message of this agent is written, given
        ``span`` (``diagnostics_every`` - 1 steps: the next one comes at most that much later
        than the newest) and the step ``period``; only for a series with a newest stamp."""
        newest = self.newest
        assert newest is not None
        base, owed = self.base, self.owed
        if base is None or newest >= base:
            return newest + span
        if owed is None or newest >= owed:  # the last stretch is complete: the next is new
            return base + span
        return min(newest + span, owed - period)  # still on the last episode's


class RecorderProgress:
    """The recorder's progress over a run with ``n_agents`` agents (see the module docstring),
    whose steps are ``period_ns`` apart and whose agents publish diagnostics after every
    ``diagnostics_every``-th update."""

    def __init__(self, n_agents: int, period_ns: int = 100_000_000,
                 diagnostics_every: int = 1) -> None:
        if period_ns <= 0 or diagnostics_every < 1:
            raise ValueError(f"period_ns must be > 0 and diagnostics_every >= 1, got "
                             f"{period_ns} and {diagnostics_every}")
        self._period = period_ns
        self._span = (diagnostics_every - 1) * period_ns
        self._clock = _Series()
        self._poses = _Series()
        self._actions = [_Series() for _ in range(n_agents)]
        self._rewards = [_Series() for _ in range(n_agents)]
        self._diagnostics = [_Diagnostics() for _ in range(n_agents)]
        self._by_topic: dict[str, _Series] = {CLOCK: self._clock, POSES: self._poses}
        for i in range(n_agents):
            self._by_topic[action_topic(i)] = self._actions[i]
            self._by_topic[reward_topic(i)] = self._rewards[i]
            self._by_topic[diagnostics_topic(i)] = self._diagnostics[i]
        self._ended: int | None = None
        """The stamp of the last episode's end heard, while the next one's start is not."""
        self._started = -1
        """The stamp of the last episode's start (heard, or inferred from /clock)."""
        self.reported = -1
        """The progress last reported (:meth:`advance`); -1: none yet."""

    def counted(self, topic: str) -> bool:
        """Whether a message on ``topic`` matters to the progress (its stamp is worth reading)."""
        return topic in self._by_topic

    def newest(self, topic: str) -> int | None:
        """The newest stamp written on a counted ``topic`` (None: none yet)."""
        return self._by_topic[topic].newest

    def written(self, topic: str, ns: int) -> None:
        """A message on ``topic`` stamped ``ns`` is in the bag (topics not counted are ignored)."""
        series = self._by_topic.get(topic)
        if series is None:
            return
        series.write(ns)
        if self._ended is not None and ns > self._ended and series in (self._clock, self._poses):
            # Episodes run back to back, the next starting a step after the last one's end: a
            # world message past that end means the next has begun, heard of or not.
            self._start(self._ended + self._period)

    def _agent(self, i: int) -> tuple[_Series, _Series, _Diagnostics] | None:
        if 0 <= i < len(self._actions):
            return self._actions[i], self._rewards[i], self._diagnostics[i]
        return None

    def event(self, ns: int, event: Event) -> None:
        """An episode event stamped ``ns`` (the world's sim time when it sent it)."""
        if isinstance(event, EpisodeStarted):
            self._start(ns)
        elif isinstance(event, (EpisodeEnded, RunFinished, RunAborted)):
            for i in range(len(self._actions)):
                self._stop(i, ns)
            if isinstance(event, EpisodeEnded) and ns >= self._started:
                self._ended = ns
                newest = max(s for s in (self._clock.newest, self._poses.newest, -1)
                             if s is not None)
                if newest > ns:
                    self._start(ns + self._period)
        elif isinstance(event, AgentArrived):
            self._stop(event.agent, ns)
        elif isinstance(event, AgentMissing):
            if (agent := self._agent(event.agent)) is not None:
                agent[0].silence(ns)  # its process is gone: so are its writers
                agent[2].silence(ns)
        elif isinstance(event, AgentBack):
            if (agent := self._agent(event.agent)) is not None:
                agent[0].wake()
                agent[2].wake()
                agent[2].base, agent[2].owed = ns, None  # what the old one did not send is gone

    def _start(self, ns: int) -> None:
        """An episode starts at ``ns``: every agent counts again (once per episode, whether
        heard or inferred first)."""
        if ns <= self._started:
            return
        self._started = ns
        self._ended = None
        for action, reward, diagnostics in zip(
                self._actions, self._rewards, self._diagnostics, strict=True):
            action.wake()
            reward.wake()
            diagnostics.wake()
            diagnostics.base, diagnostics.owed, diagnostics.end = ns, diagnostics.end, None

    def _stop(self, i: int, ns: int) -> None:
        """Agent ``i``'s last step in this episode (or the run) is stamped ``ns``."""
        if (agent := self._agent(i)) is None:
            return
        for series in agent:
            series.silence(ns)
        if agent[2].end is None:
            agent[2].end = ns

    @property
    def value(self) -> int | None:
        """The newest stamp up to which every counted topic is written; None while one of them
        has nothing yet (or /clock or /swarm/poses has nothing)."""
        clock, poses = self._clock.newest, self._poses.newest
        if clock is None or poses is None:
            return None
        low = min(clock, poses)
        for action, reward, diagnostics in zip(
                self._actions, self._rewards, self._diagnostics, strict=True):
            stamps = [s for s in (action.newest, reward.newest, diagnostics.newest)
                      if s is not None]
            latest = max(stamps) if stamps else None
            for series in (action, reward):
                if series.counts(latest):
                    if series.newest is None:
                        return None
                    low = min(low, series.newest)
            if diagnostics.newest is not None and diagnostics.counts(latest):
                low = min(low, diagnostics.bound(self._span, self._period))
        return low

    def advance(self) -> int | None:
        """The progress to report now: :attr:`value` when it is past :attr:`reported` (which it
        then becomes), else None (nothing new to report)."""
        value = self.value
        if value is None or value <= self.reported:
            return None
        self.reported = value
        return value
