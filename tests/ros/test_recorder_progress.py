"""The recorder's progress bookkeeping (swarm_nf_ros.ros.recorder_progress), without DDS:
which topics hold it, when an agent's stop and start counting, and that it never waits for a
topic gone silent; then a real recorder node fed by hand (the progress it publishes)."""

from __future__ import annotations

import random

import pytest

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
from swarm_nf_ros.ros.names import EPISODE, Status
from swarm_nf_ros.ros.recorder_progress import RecorderProgress
from swarm_nf_ros.ros.topics import (
    CLOCK,
    MARKERS,
    POSES,
    action_topic,
    diagnostics_topic,
    reward_topic,
)

P = 100_000_000  # one step of sim time


def _world(progress: RecorderProgress, t: int) -> None:
    progress.written(CLOCK, t * P)
    progress.written(POSES, t * P)


def _agent(progress: RecorderProgress, i: int, t: int, *, action: bool = True) -> None:
    progress.written(reward_topic(i), t * P)
    if action:
        progress.written(action_topic(i), t * P)


def _step(progress: RecorderProgress, t: int, agents: range | list[int]) -> None:
    _world(progress, t)
    for i in agents:
        _agent(progress, i, t)


def _ended(episode: int, steps: int, n: int) -> EpisodeEnded:
    return EpisodeEnded(EpisodeRecord(episode, steps, False, (steps,) * n, 0))


def test_nothing_until_every_counted_topic_has_a_message():
    progress = RecorderProgress(2)
    progress.event(0, EpisodeStarted(1))
    _world(progress, 0)
    _agent(progress, 0, 0)
    assert progress.value is None and progress.advance() is None
    _agent(progress, 1, 0, action=False)
    assert progress.value is None
    progress.written(action_topic(1), 0)
    assert progress.value == 0 and progress.advance() == 0


def test_the_oldest_counted_topic_holds_it():
    progress = RecorderProgress(2)
    for t in range(10):
        _step(progress, t, [0, 1])
    assert progress.value == 9 * P
    _world(progress, 30)
    _agent(progress, 0, 30)
    progress.written(reward_topic(1), 30 * P)
    assert progress.value == 9 * P, "agent 1's action lags: it holds the progress"
    progress.written(action_topic(1), 25 * P)
    assert progress.value == 25 * P
    progress.written(action_topic(1), 30 * P)
    progress.written(reward_topic(1), 12 * P)  # an older stamp never takes a topic back
    assert progress.value == 30 * P


def test_a_lagging_reward_or_clock_or_poses_holds_it():
    for late in (reward_topic(0), CLOCK, POSES):
        progress = RecorderProgress(1)
        _step(progress, 0, [0])
        for topic in (CLOCK, POSES, reward_topic(0), action_topic(0)):
            if topic != late:
                progress.written(topic, 40 * P)
        assert progress.value == 0, late


def test_without_the_worlds_marker_every_markers_and_events_do_not_count():
    progress = RecorderProgress(1)
    _step(progress, 5, [0])
    for topic in (MARKERS, "/swarm/episode", "/elsewhere"):
        assert not progress.counted(topic)
        progress.written(topic, P)
    assert progress.value == 5 * P
    for topic in (action_topic(0), reward_topic(0), diagnostics_topic(0)):
        assert progress.counted(topic)


def test_diagnostics_count_from_the_first_one_written():
    """An agent may publish none (diagnostics: false): they never hold the progress then."""
    progress = RecorderProgress(2)
    progress.event(0, EpisodeStarted(1))
    for t in range(50):
        _step(progress, t, [0, 1])
    assert progress.value == 49 * P
    progress.written(diagnostics_topic(1), 3 * P)
    assert progress.value == 3 * P, "a lagging diagnostics reader holds it"
    progress.written(diagnostics_topic(1), 49 * P)
    assert progress.value == 49 * P


def test_diagnostics_every_k_steps_hold_it_with_their_period_in_mind():
    k = 10
    progress = RecorderProgress(1, P, diagnostics_every=k)
    progress.event(0, EpisodeStarted(1))
    for t in range(36):
        _step(progress, t, [0])
        if t and t % k == 0:
            progress.written(diagnostics_topic(0), t * P)
    assert progress.value == 35 * P, "the next ones (step 40) are not due yet"
    _step(progress, 45, [0])
    assert progress.value == (30 + k - 1) * P, "the one of step 40 is due and not written"
    progress.written(diagnostics_topic(0), 40 * P)
    assert progress.value == 45 * P


def test_diagnostics_over_an_episodes_end():
    k = 10
    progress = RecorderProgress(1, P, diagnostics_every=k)
    progress.event(0, EpisodeStarted(1))
    for t in range(13):
        _step(progress, t, [0])
    progress.written(diagnostics_topic(0), 10 * P)
    _world(progress, 13)
    _agent(progress, 0, 13, action=False)  # arrives at 13; its last diagnostics carry 13
    progress.event(13 * P, AgentArrived(1, 0, 13))
    progress.event(13 * P, _ended(1, 13, 1))
    assert progress.value == 13 * P
    progress.event(14 * P, EpisodeStarted(2))
    for t in range(14, 30):
        _step(progress, t, [0])
    assert progress.value == 12 * P, "the last one of episode 1 (step 13) is not written"
    progress.written(diagnostics_topic(0), 13 * P)
    assert progress.value == (14 + k - 1) * P, "episode 2's first is due at step 24"
    progress.written(diagnostics_topic(0), 24 * P)
    assert progress.value == 29 * P


def test_diagnostics_of_an_agent_that_arrives_before_any_is_due():
    k = 50
    progress = RecorderProgress(2, P, diagnostics_every=k)
    progress.event(0, EpisodeStarted(1))
    for t in range(60):
        _step(progress, t, [0, 1])
        if t == 50:
            progress.written(diagnostics_topic(1), t * P)
    _world(progress, 60)
    _agent(progress, 0, 60, action=False)
    progress.written(diagnostics_topic(0), 60 * P)  # agent 0's first and last: it arrived
    progress.event(60 * P, AgentArrived(1, 0, 60))
    _agent(progress, 1, 60)
    assert progress.value == 60 * P
    progress.event(200 * P, _ended(1, 200, 2))
    progress.event(201 * P, EpisodeStarted(2))
    for t in range(61, 260):
        _step(progress, t, [1])
    for t in range(201, 260):
        _agent(progress, 0, t)
    progress.written(diagnostics_topic(1), 200 * P)  # agent 1's last of episode 1
    assert progress.value == (201 + k - 1) * P, "nothing is owed before step 251"


def test_respawn_diagnostics_of_a_gone_process_are_not_waited_for():
    progress = RecorderProgress(1)
    progress.event(0, EpisodeStarted(1))
    for t in range(5):
        _step(progress, t, [0])
        progress.written(diagnostics_topic(0), t * P)
    _world(progress, 5)
    progress.written(reward_topic(0), 5 * P)
    progress.written(action_topic(0), 5 * P)  # its diagnostics of step 5 die with it
    progress.event(5 * P, AgentMissing(1, 0, 5, 30.0))
    assert progress.value == 5 * P
    progress.event(5 * P, AgentBack(1, 0, 5, 5 * P, 1, acting=False, held_s=1.0))
    assert progress.value == 5 * P, "the new process owes nothing before its first step"
    _step(progress, 6, [0])
    assert progress.value == 5 * P, "its diagnostics of step 6 are due"
    progress.written(diagnostics_topic(0), 6 * P)
    assert progress.value == 6 * P


def test_an_arrived_agent_does_not_hold_it():
    progress = RecorderProgress(2)
    progress.event(0, EpisodeStarted(1))
    for t in range(4):
        _step(progress, t, [0, 1])
    # agent 1 arrives at step 4: a reward, no action; agent 0 travels on
    _world(progress, 4)
    _agent(progress, 0, 4)
    _agent(progress, 1, 4, action=False)
    progress.event(4 * P, AgentArrived(1, 1, 4))
    for t in range(5, 200):
        _world(progress, t)
        _agent(progress, 0, t)
    assert progress.value == 199 * P


def test_an_arrival_heard_before_the_agents_last_messages_are_written():
    """The event comes through the executor, the taps through the drain timer: an arrived
    agent's backlog does not hold the progress (its writers send nothing more)."""
    progress = RecorderProgress(2)
    _step(progress, 0, [0, 1])
    progress.event(3 * P, AgentArrived(1, 1, 3))  # agent 1's topics are still at step 0
    for t in range(1, 50):
        _world(progress, t)
        _agent(progress, 0, t)
    assert progress.value == 49 * P
    _agent(progress, 1, 2)  # its backlog, written late, changes nothing
    progress.written(reward_topic(1), 3 * P)
    assert progress.value == 49 * P


def test_an_arrival_heard_after_them_releases_it():
    progress = RecorderProgress(2)
    for t in range(3):
        _step(progress, t, [0, 1])
    _agent(progress, 1, 3, action=False)  # arrives at 3
    for t in range(3, 20):
        _world(progress, t)
        _agent(progress, 0, t)
    assert progress.advance() == 2 * P, "its last action (step 2) holds it until the event"
    progress.event(3 * P, AgentArrived(1, 1, 3))
    assert progress.advance() == 19 * P


def test_a_new_episode_counts_every_agent_again():
    progress = RecorderProgress(2)
    _step(progress, 0, [0, 1])
    _agent(progress, 1, 1, action=False)
    progress.event(P, AgentArrived(1, 1, 1))
    for t in range(1, 30):
        _world(progress, t)
        _agent(progress, 0, t, action=t < 29)
    progress.event(29 * P, AgentArrived(1, 0, 29))
    progress.event(29 * P, _ended(1, 29, 2))
    assert progress.advance() == 29 * P
    progress.event(30 * P, EpisodeStarted(2))
    _step(progress, 30, [0])
    assert progress.value == 0, "agent 1 counts again: its old stamps hold the value"
    assert progress.advance() is None, "and the progress reported never goes back"
    _agent(progress, 1, 30, action=False)
    assert progress.value == 0, "its action of the last episode is step 0's"
    progress.written(action_topic(1), 30 * P)
    assert progress.advance() == 30 * P


def test_a_newer_message_counts_again_before_the_start_is_heard():
    progress = RecorderProgress(1)
    _step(progress, 0, [0])
    _agent(progress, 0, 1, action=False)
    progress.event(P, AgentArrived(1, 0, 1))
    progress.event(P, _ended(1, 1, 1))
    _world(progress, 1)
    assert progress.value == P
    # episode 2 starts at step 2; its first reward is written before EpisodeStarted is heard
    _world(progress, 2)
    progress.written(reward_topic(0), 2 * P)
    assert progress.value == 0, "the agent counts again: its stale action holds it"
    progress.written(action_topic(0), 2 * P)
    assert progress.value == 2 * P
    progress.event(2 * P, EpisodeStarted(2))
    assert progress.value == 2 * P


def test_a_world_message_past_the_episodes_end_starts_the_next_one():
    """The next episode starts a step after the last one's end: a /clock or a pose past it
    counts every agent again, whether EpisodeStarted is heard before or after (once)."""
    for start_heard in (False, True):
        progress = RecorderProgress(1, P, diagnostics_every=3)
        progress.event(0, EpisodeStarted(1))
        for t in range(5):
            _step(progress, t, [0])
        progress.written(diagnostics_topic(0), 3 * P)
        _world(progress, 5)
        _agent(progress, 0, 5, action=False)
        progress.written(diagnostics_topic(0), 5 * P)
        progress.event(5 * P, AgentArrived(1, 0, 5))
        progress.event(5 * P, _ended(1, 5, 1))
        assert progress.value == 5 * P
        _world(progress, 6)  # episode 2's first step; its reward to agent 0 not written yet
        assert progress.value == 4 * P, "agent 0 counts again: its action of step 4 holds it"
        if start_heard:
            progress.event(6 * P, EpisodeStarted(2))
        _agent(progress, 0, 6)
        assert progress.value == 6 * P
        for t in range(7, 9):
            _step(progress, t, [0])
        if not start_heard:
            progress.event(6 * P, EpisodeStarted(2))  # heard late: changes nothing
        assert progress.value == (6 + 3 - 1) * P, "its diagnostics are due at step 9"


def test_an_episodes_end_heard_after_the_next_ones_first_step():
    progress = RecorderProgress(1)
    progress.event(0, EpisodeStarted(1))
    for t in range(3):
        _step(progress, t, [0])
    _world(progress, 3)
    _agent(progress, 0, 3, action=False)
    _world(progress, 4)  # episode 2 began, the recorder has not heard episode 1 end yet
    progress.event(3 * P, _ended(1, 3, 1))
    assert progress.value == 2 * P, "agent 0 is in episode 2: its action of step 2 holds it"
    _agent(progress, 0, 4)
    assert progress.value == 4 * P


def test_an_arrival_heard_after_the_agents_next_episode_began_keeps_it_counting():
    progress = RecorderProgress(1)
    _step(progress, 0, [0])
    _agent(progress, 0, 1, action=False)
    _world(progress, 1)
    _step(progress, 2, [0])  # episode 2's first step, written before episode 1's events
    progress.event(P, AgentArrived(1, 0, 1))
    progress.event(P, _ended(1, 1, 1))
    _world(progress, 3)
    _agent(progress, 0, 3, action=False)
    assert progress.value == 2 * P, "its action of step 3 is not written: it still holds"


def test_a_truncated_episode_and_the_runs_end():
    progress = RecorderProgress(2)
    for t in range(10):
        _step(progress, t, [0, 1])
    _world(progress, 10)  # the step cap: rewards TRUNCATED, no actions
    _agent(progress, 0, 10, action=False)
    _agent(progress, 1, 10, action=False)
    assert progress.value == 9 * P
    progress.event(10 * P, EpisodeEnded(EpisodeRecord(1, 10, True, (None, None), 0)))
    assert progress.value == 10 * P
    progress.event(10 * P, RunFinished(1, 10))
    assert progress.advance() == 10 * P


@pytest.mark.parametrize("end", [RunFinished(1, 5), RunAborted("stopped", 1)])
def test_nothing_waits_for_the_agents_once_the_run_is_over(end: Event):
    progress = RecorderProgress(2)
    _step(progress, 0, [0, 1])
    _world(progress, 5)
    progress.event(5 * P, end)
    assert progress.value == 5 * P


def test_respawn_a_missing_agents_action_does_not_hold_it_its_reward_does():
    progress = RecorderProgress(2)
    for t in range(5):
        _step(progress, t, [0, 1])
    _world(progress, 5)
    _agent(progress, 0, 5)
    progress.written(reward_topic(1), 5 * P)  # its process died before its action of step 5
    progress.event(5 * P, AgentMissing(1, 1, 5, 30.0))
    assert progress.value == 5 * P
    progress.event(5 * P, AgentBack(1, 1, 5, 5 * P, 1, acting=True, held_s=2.0))
    assert progress.value == 4 * P, "back: its action counts again"
    progress.written(action_topic(1), 5 * P)  # the new process's answer
    assert progress.value == 5 * P


def test_respawn_the_new_processs_action_counts_before_back_is_heard():
    progress = RecorderProgress(1)
    _step(progress, 0, [0])
    _world(progress, 1)
    progress.written(reward_topic(0), P)
    progress.event(P, AgentMissing(1, 0, 1, 30.0))
    assert progress.value == P
    _world(progress, 2)
    progress.written(reward_topic(0), 2 * P)
    progress.written(action_topic(0), 2 * P)
    progress.written(action_topic(0), P)  # the new process's late answer to step 1
    _world(progress, 3)
    progress.written(reward_topic(0), 3 * P)
    assert progress.value == 2 * P, "the new process's newer action counts again"


def test_events_for_agents_out_of_range_are_ignored():
    progress = RecorderProgress(1)
    _step(progress, 0, [0])
    for event in (AgentArrived(1, 7, 0), AgentMissing(1, -1, 0), AgentBack(1, 3, 0, 0, 1,
                                                                             True, 0.0)):
        progress.event(0, event)
    assert progress.value == 0


# --- /swarm/markers and /swarm/episode (with the world's marker_every) -----------------------


def _started_with_markers(k: int = 10, n: int = 1) -> RecorderProgress:
    """Episode 1 begun at 0 and everything of its start written: events, arena, frame."""
    progress = RecorderProgress(n, P, marker_every=k)
    assert progress.counted(MARKERS) and progress.counted(EPISODE)
    for i in range(n):
        progress.reward(i, 0, Status.START, 1)
    progress.event(0, EpisodeStarted(1))
    progress.marker(0, arena=True)
    progress.marker(0, arena=False)
    return progress


def test_frames_come_every_marker_every_steps_and_a_missing_one_holds_it():
    k = 10
    progress = _started_with_markers(k)
    for t in range(1, 26):
        _step(progress, t, [0])
        if t % k == 0:
            progress.marker(t * P, arena=False)
    assert progress.value == 25 * P, "the next frame (step 30) is not due yet"
    _step(progress, 35, [0])
    assert progress.value == (20 + k - 1) * P, "the frame of step 30 is due and not written"
    progress.marker(30 * P, arena=False)
    assert progress.value == 35 * P


def test_no_frames_only_the_arena_with_marker_every_0():
    progress = RecorderProgress(1, P, marker_every=0)
    progress.reward(0, 0, Status.START, 1)
    progress.event(0, EpisodeStarted(1))
    for t in range(40):
        _step(progress, t, [0])
    assert progress.value == -P, "the arena of episode 1 is not written"
    progress.marker(0, arena=True)
    assert progress.value == 39 * P


def test_an_episodes_start_waits_for_its_arena_and_first_frame():
    progress = RecorderProgress(1, P, marker_every=10)
    progress.reward(0, 0, Status.START, 1)
    _step(progress, 0, [0])
    assert progress.value == -P, "EpisodeStarted, foretold by the START reward, not written"
    progress.event(0, EpisodeStarted(1))
    for t in range(1, 5):
        _step(progress, t, [0])
    assert progress.value == -P, "neither the arena nor the first frame"
    progress.marker(0, arena=False)
    assert progress.value == -P, "the arena, which its writer keeps only until the next one"
    progress.marker(0, arena=True)
    assert progress.value == 4 * P


def test_an_episodes_end_waits_for_its_events_and_last_frame():
    """Two agents: one arrives at 3, the other at 7. Its ARRIVED rewards foretell the
    arrivals, and with the last one the episode's end; the end's frame (step 7, not a
    multiple of marker_every) is due too."""
    progress = _started_with_markers(10, n=2)
    for t in range(1, 4):
        _step(progress, t, [0, 1])
    progress.reward(0, 3 * P, Status.ARRIVED, 1)
    _world(progress, 4)
    _agent(progress, 1, 4)
    assert progress.value == 2 * P, "AgentArrived(1, 0) foretold and not written"
    progress.event(3 * P, AgentArrived(1, 0, 3))
    assert progress.value == 4 * P, "agent 0's action of step 3 (never sent) does not hold it"
    for t in range(5, 8):
        _world(progress, t)
        _agent(progress, 1, t, action=False)
    progress.reward(1, 7 * P, Status.ARRIVED, 1)
    progress.written(action_topic(1), 6 * P)
    assert progress.value == 6 * P, "the arrival and the end of step 7 are foretold"
    progress.event(7 * P, AgentArrived(1, 1, 7))
    progress.event(7 * P, _ended(1, 7, 2))
    assert progress.value == 6 * P, "the last frame (step 7)"
    progress.marker(7 * P, arena=False)
    assert progress.value == 7 * P
    assert progress.advance() == 7 * P
    _world(progress, 8)  # the next episode's start: its events and markers are due now
    assert progress.value == 3 * P, "agent 0 counts again, from its last stamp (3)"
    assert progress.advance() is None, "(what was reported does not go back)"
    for i in range(2):
        progress.reward(i, 8 * P, Status.START, 2)
        _agent(progress, i, 8)
    progress.event(8 * P, EpisodeStarted(2))
    progress.marker(8 * P, arena=True)
    progress.marker(8 * P, arena=False)
    assert progress.value == 8 * P


def test_a_truncated_episode_foretells_its_end_once_every_agent_is_truncated():
    progress = _started_with_markers(10, n=2)
    for t in range(1, 5):
        _step(progress, t, [0, 1])
    _world(progress, 5)
    progress.reward(0, 5 * P, Status.TRUNCATED, 1)
    _agent(progress, 0, 5, action=False)
    progress.reward(1, 5 * P, Status.TRUNCATED, 1)
    _agent(progress, 1, 5, action=False)
    progress.marker(5 * P, arena=False)
    assert progress.value == 4 * P, "EpisodeEnded of step 5 foretold"
    progress.event(5 * P, EpisodeEnded(EpisodeRecord(1, 5, True, (None, None), 0)))
    assert progress.value == 5 * P
    progress.event(5 * P, RunFinished(1, 5))
    assert progress.advance() == 5 * P


def test_an_event_written_before_the_reward_that_foretells_it_is_not_waited_for():
    progress = _started_with_markers(10)
    for t in range(1, 4):
        _step(progress, t, [0])
    progress.event(3 * P, AgentArrived(1, 0, 3))
    progress.reward(0, 3 * P, Status.ARRIVED, 1)  # its reward, written later
    progress.event(3 * P, _ended(1, 3, 1))
    progress.marker(3 * P, arena=False)
    assert progress.value == 3 * P


# --- a simulated run, in any order the recorder may see it ----------------------------------

Send = tuple[str, int] | tuple[int, Event] | tuple[str, int, object]
"""A message (topic, ns), a reward (topic, ns, (status, episode)), a marker message
(ARENA or FRAMES, ns, None), or an event (ns, event)."""
ARENA, FRAMES = "arena", "frames"
"""The two writers of /swarm/markers, each a queue of its own."""


def _run(rng: random.Random, n: int, episodes: int, cap: int, every: int,
         diagnostics: list[bool], marker_every: int | None
         ) -> tuple[list[Send], list[tuple[int, int]], set[Send]]:
    """What a lockstep world and its agents send, in order; the points (how many sends) at
    which the world stands at step t with every action of it in (or the run is over); and the
    diagnostics each agent sends at its episode's last step."""
    sends: list[Send] = []
    standing: list[tuple[int, int]] = []
    last: set[Send] = set()
    t = 0

    def state(step: int, force: bool = False) -> None:
        sends.extend([(POSES, t * P), (CLOCK, t * P)])
        if marker_every and (step % marker_every == 0 or force):
            sends.append((FRAMES, t * P, None))

    for episode in range(1, episodes + 1):
        if episode > 1:
            t += 1
        if marker_every is not None:
            sends.append((ARENA, t * P, None))
        sends.append((t * P, EpisodeStarted(episode)))
        travelling = list(range(n))
        sends += [(reward_topic(i), t * P, (Status.START, episode)) for i in range(n)]
        state(0)
        sends += [(action_topic(i), t * P) for i in travelling]
        step = 0
        while True:
            standing.append((len(sends), t))
            t += 1
            step += 1
            arrived = [i for i in travelling if rng.random() < 0.15]
            capped = step >= cap
            ending = not [i for i in travelling if i not in arrived] or capped
            sends += [(reward_topic(i), t * P, (
                Status.ARRIVED if i in arrived else Status.TRUNCATED if capped
                else Status.TRAVELLING, episode)) for i in travelling]
            state(step, force=ending)
            sends += [(t * P, AgentArrived(episode, i, step)) for i in arrived]
            for i in travelling:  # each agent's answer: its action, then its diagnostics
                if i in arrived or ending:
                    if diagnostics[i]:
                        sends.append((diagnostics_topic(i), t * P))
                        last.add((diagnostics_topic(i), t * P))
                    continue
                sends.append((action_topic(i), t * P))
                if diagnostics[i] and step % every == 0:
                    sends.append((diagnostics_topic(i), t * P))
            travelling = [i for i in travelling if i not in arrived]
            if ending:
                sends.append((t * P, _ended(episode, step, n)))
                break
    sends.append((t * P, RunFinished(episodes, t)))
    standing.append((len(sends), t))
    return sends, standing, last


@pytest.mark.parametrize("seed", range(80))
def test_a_simulated_run_in_any_order_never_waits_on_a_silent_topic(seed: int):
    """Each topic's messages and the events come in their own order, but interleaved at
    random (a reader that lags, an event heard early or late). Whenever everything sent so far
    is written and heard, the progress is the step the world stands at: it waits on nothing not
    already sent, however the agents arrived. In between, the progress reported only goes
    forward, and the progress never passes a message still on its way on a topic that counts
    (only an agent's messages from before a silence it has heard of, and, without the world's
    marker_every, the next episode's of an agent whose arrival it has heard but not yet the
    episode's end, its last diagnostics of an episode whose end it has not heard yet, and its
    diagnostics before the first one is written). With marker_every the markers and the
    episode events count too: none of them is passed while on its way, but the run's end."""
    rng = random.Random(seed)
    n = rng.randint(1, 4)
    every = rng.choice([1, 1, 2, 5, 30])
    marker_every = rng.choice([None, 0, 1, 3, 10, 10, 30])
    diagnostics = [rng.random() < 0.8 for _ in range(n)]
    sends, standing, last = _run(rng, n, rng.randint(1, 5), rng.randint(1, 60), every,
                                 diagnostics, marker_every)
    queues: dict[str, list[Send]] = {}
    """Per topic (and one for the events), what is sent and not yet taken, in order."""
    progress = RecorderProgress(n, P, every, marker_every)
    silenced = [-1] * n
    """Per agent, the stamp of the latest event heard after which it is silent."""
    unended: set[int] = set()
    """The agents whose arrival is heard, but not yet the end of its episode."""
    reported = -1
    done = 0
    over = []

    def take(key: str) -> None:
        item = queues[key].pop(0)
        if key in (ARENA, FRAMES):
            progress.marker(item[1], key == ARENA)  # type: ignore[arg-type]
            return
        if isinstance(item[0], str):
            progress.written(item[0], item[1])  # type: ignore[arg-type]
            if len(item) == 3:  # a reward: its status, when it says more than travelling
                status, episode = item[2]  # type: ignore[misc]
                if status is not Status.TRAVELLING:
                    i = int(item[0].split("/")[1].removeprefix("agent_"))
                    progress.reward(i, item[1], status, episode)  # type: ignore[arg-type]
            return
        ns, event = item
        progress.event(ns, event)  # type: ignore[arg-type]
        if isinstance(event, AgentArrived):
            silenced[event.agent] = ns
            unended.add(event.agent)
        elif isinstance(event, (EpisodeEnded, RunFinished)):
            silenced[:] = [ns] * n
            unended.clear()
        if isinstance(event, RunFinished):
            over.append(ns)  # what is still on its way then can no longer be overwritten

    def check_safe() -> None:
        value = progress.value
        if value is None or over:
            return
        for key, queue in queues.items():
            for item in queue:
                if key == "events":
                    ns, event = item
                    assert marker_every is None or ns > value or isinstance(  # type: ignore
                        event, RunFinished), (seed, event, ns, value)
                    continue
                if item[1] > value:  # type: ignore[operator]
                    continue
                assert key not in (CLOCK, POSES, ARENA, FRAMES), (seed, key, item, value)
                i = int(key.split("/")[1].removeprefix("agent_"))
                first = key == diagnostics_topic(i) and progress.newest(key) is None
                stamp: int = item[1]  # type: ignore[assignment]
                assert stamp <= silenced[i] or item in last or first or (
                    i in unended and marker_every is None), (seed, key, item, value)

    for upto, t in standing:
        for item in sends[done:upto]:
            key = item[0] if isinstance(item[0], str) else "events"
            queues.setdefault(key, []).append(item)
        done = upto
        for _ in range(rng.randint(0, 60)):  # a random share of it, in a random interleaving
            ready = [k for k, q in queues.items() if q]
            if not ready:
                break
            take(rng.choice(ready))
            check_safe()
            value = progress.advance()
            if value is not None:
                assert value > reported
                reported = value
        for key in rng.sample(list(queues), len(queues)):  # then the rest
            while queues[key]:
                take(key)
        assert progress.value == t * P, (seed, t)


# --- the recorder node: what it publishes on /recorder/progress -------------------------------


def test_swarm_nf_run_tells_the_recorder_the_agents_diagnostics_period(tmp_path):
    from swarm_nf_ros.ros.launch import LaunchOptions, _recorder_params
    from swarm_nf_ros.scenarios import get_scenario

    scenario = get_scenario("paper-b-individual")
    opts = LaunchOptions(scenario, "paper-b-individual", None, (), tmp_path,
                         agent_params={"diagnostics_every": 7}, bag_root=tmp_path)
    assert _recorder_params(opts)["diagnostics_every"] == 7
    plain = LaunchOptions(scenario, "paper-b-individual", None, (), tmp_path, bag_root=tmp_path)
    assert "diagnostics_every" not in _recorder_params(plain)  # the recorder's default: 1


def test_swarm_nf_run_tells_the_recorder_the_worlds_marker_every(tmp_path):
    from swarm_nf_ros.ros.launch import LaunchOptions, _recorder_params
    from swarm_nf_ros.ros.params import _RECORDER_PARAMS, _WORLD_PARAMS
    from swarm_nf_ros.scenarios import get_scenario

    scenario = get_scenario("paper-b-individual")
    opts = LaunchOptions(scenario, "paper-b-individual", None, (), tmp_path,
                         world_params={"marker_every": 4}, bag_root=tmp_path)
    assert _recorder_params(opts)["marker_every"] == 4
    plain = LaunchOptions(scenario, "paper-b-individual", None, (), tmp_path, bag_root=tmp_path)
    assert "marker_every" not in _recorder_params(plain)
    assert _RECORDER_PARAMS["marker_every"][0] == _WORLD_PARAMS["marker_every"][0]


def test_the_recorder_reports_the_progress_of_the_agents_topics_too(tmp_path, domain_id):
    """A real recorder, fed by hand: an agent's action that lags holds the progress it
    publishes (the world waits on it); its arrival, foretold by its reward, holds it until the
    event is written, and then, while nothing else comes, lets it go on at once. The markers
    (the arena, and a frame every 10 steps) count too."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PoseArray, TwistStamped, Vector3Stamped
    from rclpy.context import Context
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from rosgraph_msgs.msg import Clock
    from visualization_msgs.msg import MarkerArray

    from swarm_nf_ros.ros import convert
    from swarm_nf_ros.ros.names import Status
    from swarm_nf_ros.ros.recorder import RecorderNode
    from swarm_nf_ros.ros.scene import Scene
    from swarm_nf_ros.scenarios import get_scenario
    from swarm_nf_ros.ros.runtime import make_executor, spin_until
    from swarm_nf_ros.ros.testing import _localhost_discovery
    from swarm_nf_ros.ros.topics import (
        ACTION_QOS,
        EPISODE,
        EVENT_QOS,
        PROGRESS_QOS,
        RECORDER_PROGRESS,
        STEP_QOS,
    )

    context = Context()
    with _localhost_discovery():
        rclpy.init(context=context, domain_id=domain_id)
    try:
        recorder = RecorderNode(context=context, parameter_overrides=[
            Parameter("scenario", value="paper-b-individual"),  # 2 agents
            Parameter("bag_root", value=str(tmp_path)), Parameter("bag_name", value="p"),
            Parameter("world_timeout", value=0.0)])
        feeder = Node("feeder", context=context)
        clock = feeder.create_publisher(Clock, CLOCK, STEP_QOS)
        poses = feeder.create_publisher(PoseArray, POSES, STEP_QOS)
        episode = feeder.create_publisher(DiagnosticArray, EPISODE, EVENT_QOS)
        markers = feeder.create_publisher(MarkerArray, MARKERS, STEP_QOS)
        rewards = [feeder.create_publisher(Vector3Stamped, reward_topic(i), STEP_QOS)
                   for i in range(2)]
        actions = [feeder.create_publisher(TwistStamped, action_topic(i), ACTION_QOS)
                   for i in range(2)]
        reported: list[int] = []
        feeder.create_subscription(
            Clock, RECORDER_PROGRESS, lambda m: reported.append(convert.clock_from_msg(m)),
            PROGRESS_QOS)
        executor = make_executor(context)
        executor.add_node(recorder)
        executor.add_node(feeder)
        writers = [clock, poses, episode, markers, *rewards, *actions]
        assert spin_until(executor, lambda: all(
            w.get_subscription_count() >= 1 for w in writers)
            and recorder._progress.get_subscription_count() >= 1, 20), "not matched"

        sc = get_scenario("paper-b-individual")
        scene = Scene(sc.world, sc.rewards)

        def world(t: int) -> None:
            poses.publish(convert.poses_msg(t * P, [(1.0, 1.0), (2.0, 2.0)]))
            clock.publish(convert.clock_msg(t * P))
            if t % 10 == 0:  # the world's default marker_every
                markers.publish(convert.markers_cdr(t * P, scene.frame([(1, 1), (2, 2)])))

        def agent(i: int, t: int, *, act: bool = True) -> None:
            rewards[i].publish(convert.reward_msg(t * P, 0.0, Status.TRAVELLING, 1))
            if act:
                actions[i].publish(convert.action_msg(t * P, 0))

        progress = recorder.progress
        markers.publish(convert.markers_cdr(0, scene.arena()))
        episode.publish(convert.event_msg(0, EpisodeStarted(1)))
        for t in range(11):
            world(t)
            agent(0, t)
            agent(1, t, act=t <= 3)  # agent 1's actions lag (here: are not sent yet)
        assert spin_until(executor, lambda: progress.newest(CLOCK) == 10 * P
                          and progress.newest(reward_topic(1)) == 10 * P
                          and progress.newest(action_topic(0)) == 10 * P
                          and bool(reported) and reported[-1] == 3 * P, 20), reported
        assert max(reported) == 3 * P, "held by agent 1's action (before: the clock's 10)"
        for t in range(4, 11):
            actions[1].publish(convert.action_msg(t * P, 0))
        assert spin_until(executor, lambda: reported[-1] == 10 * P, 20), reported
        # agent 1 arrives at 11; the others go on to 20, its last action is step 10's
        rewards[1].publish(convert.reward_msg(11 * P, 1.0, Status.ARRIVED, 1))
        for t in range(11, 21):
            world(t)
            agent(0, t)
        assert spin_until(executor, lambda: progress.newest(CLOCK) == 20 * P
                          and progress.newest(action_topic(0)) == 20 * P
                          and progress.newest(reward_topic(1)) == 11 * P, 20)
        assert reported[-1] == 10 * P, "its arrival is not heard yet: it holds"
        episode.publish(convert.event_msg(11 * P, AgentArrived(1, 1, 11)))
        assert spin_until(executor, lambda: reported[-1] == 20 * P, 20), (
            "the event alone lets the progress go on", reported)
        recorder.on_shutdown()
        executor.shutdown()
        feeder.destroy_node()
        recorder.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
