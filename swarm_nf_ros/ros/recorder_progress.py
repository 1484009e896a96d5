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

Told the world's ``marker_every`` (K; None: neither counts), the progress also covers
/swarm/markers and /swarm/episode. Each has writers that keep their messages in order, so what
is written of a writer is all it sent up to the newest one written; what the progress needs to
know is whether more is due, and it knows that from the episodes' shape:

- the arena's markers go out once per episode, at its start: every start known (heard, or
  inferred as above) holds the progress at the step before it until its arena is written;
- the agents' frames go out at an episode's start, every K steps of it, and at its last step:
  the progress is at most K - 1 steps past the newest frame written, and every known start and
  end holds it at the step before until that step's frame is written (K = 0: none);
- the events come with the rewards: a START reward (agent i, episode e) foretells e's start, an
  ARRIVED one i's arrival, and once every agent of e has an ARRIVED or TRUNCATED reward (or an
  arrival written), e's end at the last of their stamps. A foretold event not yet written holds
  the progress at the step before its stamp. The world sends each of these with (or before)
  the rewards that foretell them, so nothing not yet sent is waited for; the run's end, the
  respawn events and the events before their rewards are not foretold.

With the events counted, the next episode's messages of an agent whose arrival is heard hold
the progress too (its episode's end is foretold before the progress passes it). Not covered:
an agent's diagnostics before the first one is written (an agent may send none). The run's end
written, nothing more is due.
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
    EventKind,
    RunAborted,
    RunFinished,
)
from swarm_nf_ros.ros.names import (
    CLOCK,
    EPISODE,
    MARKERS,
    POSES,
    Status,
    action_topic,
    diagnostics_topic,
    reward_topic,
)

__all__ = ["RecorderProgress"]

_EventKey = tuple[EventKind, int, int]
"""An episode event as the rewards foretell it: (kind, episode, agent or -1)."""


def _key(event: Event) -> _EventKey | None:
    if isinstance(event, EpisodeStarted):
        return EventKind.START, event.episode, -1
    if isinstance(event, AgentArrived):
        return EventKind.ARRIVAL, event.episode, event.agent
    if isinstance(event, EpisodeEnded):
        return EventKind.END, event.record.episode, -1
    return None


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
    whose steps are ``period_ns`` apart, whose agents publish diagnostics after every
    ``diagnostics_every``-th update, and whose world its markers every ``marker_every`` steps
    (None: the markers and the events do not count)."""

    def __init__(self, n_agents: int, period_ns: int = 100_000_000,
                 diagnostics_every: int = 1, marker_every: int | None = None) -> None:
        if period_ns <= 0 or diagnostics_every < 1 or (marker_every or 0) < 0:
            raise ValueError(f"period_ns must be > 0, diagnostics_every >= 1 and marker_every "
                             f">= 0, got {period_ns}, {diagnostics_every} and {marker_every}")
        self._n = n_agents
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
        self._markers = marker_every is not None
        """Whether /swarm/markers counts (and the events: both come with ``marker_every``)."""
        self._marker_every = marker_every or 0
        self._frames = _Series()
        """The agents' frames on /swarm/markers (not the arena's)."""
        self._frames_written: set[int] = set()
        self._arenas_written: set[int] = set()
        self._frames_due: set[int] = set()
        """Stamps of episode starts and ends known, whose frame is not written yet."""
        self._arenas_due: set[int] = set()
        """Stamps of episode starts known, whose arena is not written yet."""
        self._foretold: dict[_EventKey, int] = {}
        """Episode events the rewards (or arrivals) foretell and not written yet: their stamp."""
        self._heard: set[_EventKey] = set()
        self._finished: dict[int, dict[int, int]] = {}
        """Per episode, the agents known to have made their last step in it, and its stamp."""
        self._over = False
        """The run's end is written: nothing more is expected."""

    def counted(self, topic: str) -> bool:
        """Whether a message on ``topic`` matters to the progress (its stamp is worth reading)."""
        return topic in self._by_topic or (self._markers and topic in (MARKERS, EPISODE))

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

    def marker(self, ns: int, arena: bool) -> None:
        """A message on /swarm/markers stamped ``ns`` is in the bag: the arena's or a frame."""
        if not self._markers:
            return
        if arena:
            self._arenas_written.add(ns)
            self._arenas_due.discard(ns)
        else:
            self._frames.write(ns)
            self._frames_written.add(ns)
            self._frames_due.discard(ns)

    def reward(self, i: int, ns: int, status: Status, episode: int) -> None:
        """Agent ``i``'s reward stamped ``ns`` in ``episode`` is in the bag: what it says of the
        events the world sends with it (only with the markers counted: see the docstring)."""
        if not self._markers or self._over:
            return
        if status is Status.START:
            self._foretell((EventKind.START, episode, -1), ns)
        elif status is Status.ARRIVED:
            self._foretell((EventKind.ARRIVAL, episode, i), ns)
            self._finish(episode, i, ns)
        elif status is Status.TRUNCATED:
            self._finish(episode, i, ns)

    def _foretell(self, key: _EventKey, ns: int) -> None:
        if key not in self._heard:
            self._foretold[key] = ns

    def _finish(self, episode: int, i: int, ns: int) -> None:
        """Agent ``i`` made its last step of ``episode`` at ``ns``: once every agent has, the
        episode's end is foretold, and its last frame is due."""
        if not 0 <= i < self._n:
            return
        done = self._finished.setdefault(episode, {})
        done[i] = ns
        if len(done) == self._n:
            end = max(done.values())
            self._foretell((EventKind.END, episode, -1), end)
            self._due_frame(end)

    def _due_frame(self, ns: int) -> None:
        if self._marker_every and not self._over and ns not in self._frames_written:
            self._frames_due.add(ns)

    def _agent(self, i: int) -> tuple[_Series, _Series, _Diagnostics] | None:
        if 0 <= i < len(self._actions):
            return self._actions[i], self._rewards[i], self._diagnostics[i]
        return None

    def event(self, ns: int, event: Event) -> None:
        """An episode event stamped ``ns`` (the world's sim time when it sent it)."""
        if self._markers:
            self._written_event(ns, event)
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

    def _written_event(self, ns: int, event: Event) -> None:
        """What an event in the bag settles of those foretold and of the markers due."""
        if isinstance(event, (RunFinished, RunAborted)):
            self._over = True
            for pending in (self._foretold, self._frames_due, self._arenas_due):
                pending.clear()
            return
        key = _key(event)
        if key is None:
            return
        self._heard.add(key)
        self._foretold.pop(key, None)
        kind, episode, agent = key
        if kind is EventKind.ARRIVAL:
            self._finish(episode, agent, ns)
        elif kind is EventKind.END:
            self._due_frame(ns)
        # What is left of episodes long over is not needed (the rewards come in order).
        for old in [e for e in self._finished if e < episode - 2]:
            del self._finished[old]
        self._heard = {k for k in self._heard if k[1] >= episode - 2}

    def _start(self, ns: int) -> None:
        """An episode starts at ``ns``: every agent counts again (once per episode, whether
        heard or inferred first)."""
        if ns <= self._started:
            return
        self._started = ns
        self._ended = None
        if self._markers and not self._over:
            if ns not in self._arenas_written:
                self._arenas_due.add(ns)
            self._due_frame(ns)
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
        if self._markers and not self._over:
            for pending in (self._frames_due, self._arenas_due, self._foretold.values()):
                if pending:  # written up to the step before the first one still due
                    low = min(low, min(pending) - self._period)
            newest = self._frames.newest
            if self._marker_every and newest is not None:
                low = min(low, newest + (self._marker_every - 1) * self._period)
        return low

    def advance(self) -> int | None:
        """The progress to report now: :attr:`value` when it is past :attr:`reported` (which it
        then becomes), else None (nothing new to report)."""
        value = self.value
        if value is None or value <= self.reported:
            return None
        self.reported = value
        for written in (self._frames_written, self._arenas_written):
            written.difference_update([ns for ns in written if ns < value])
        return value
