"""The world's stepping protocol, driven by plain calls with explicit times: no DDS, no rclpy."""

import pytest

from swarm_nf_ros.errors import ConfigError
from swarm_nf_ros.ros.events import (
    AgentArrived,
    EpisodeEnded,
    EpisodeRecord,
    EpisodeStarted,
    RunAborted,
    RunFinished,
)
from swarm_nf_ros.ros.lockstep import (
    Done,
    Lockstep,
    LockstepConfig,
    Log,
    Phase,
    SendEvent,
    SendReward,
    SendState,
)
from swarm_nf_ros.ros.names import EVENT_HISTORY, Status
from swarm_nf_ros.world import StepInfo

PERIOD = 100_000_000  # the default step period, ns
MOVE = 3  # any grid move: the fake world only tells moves from stays
WALL = 0  # the move the fake world calls a crash: the agent stays where it was


class LineWorld:
    """Agent i walks along y = i and arrives after ``arrive_after[i]`` moves (a stay does not
    count, and :data:`WALL` is a crash); an episode is cut at ``max_steps``. Records the
    actions of every step."""

    def __init__(self, arrive_after, max_steps=50):
        self.arrive_after = list(arrive_after)
        self.max_steps = max_steps
        self.possible_agents = [f"agent_{i}" for i in range(len(self.arrive_after))]
        self.agents = []
        self.positions = {}
        self.step_count = 0
        self.steps = []
        self.resets = 0

    def reset(self):
        self.resets += 1
        self.agents = list(self.possible_agents)
        self.positions = {a: (0.0, float(i)) for i, a in enumerate(self.possible_agents)}
        self.step_count = 0
        self._moves = dict.fromkeys(self.possible_agents, 0)
        return dict(self.positions), {}

    def step(self, actions):
        self.steps.append(dict(actions))
        self.step_count += 1
        terms, truncs, rewards, infos = {}, {}, {}, {}
        for a in self.agents:
            i = self.possible_agents.index(a)
            crash = actions.get(a) == WALL
            if actions.get(a) is not None and not crash:
                self._moves[a] += 1
                self.positions[a] = (float(self._moves[a]), float(i))
            terms[a] = self._moves[a] >= self.arrive_after[i]
            truncs[a] = self.step_count >= self.max_steps and not terms[a]
            rewards[a] = 1.0 if terms[a] else -1.0 if crash else -0.1
            infos[a] = StepInfo(crash, terms[a], None)
        self.agents = [a for a in self.agents if not (terms[a] or truncs[a])]
        return {}, rewards, terms, truncs, infos


def _machine(arrive_after=(5, 5), episodes=1, max_steps=50, **config):
    world = LineWorld(arrive_after, max_steps)
    return Lockstep(world, LockstepConfig(**config), episodes, now=0.0), world


def _started(arrive_after=(5, 5), episodes=1, max_steps=50, **config):
    lockstep, world = _machine(arrive_after, episodes, max_steps, **config)
    assert lockstep.check_start(0.1, [])
    return lockstep, world


def _events(outputs):
    return [o.event for o in outputs if isinstance(o, SendEvent)]


def _rewards(outputs):
    return [(o.index, o.ns, o.status) for o in outputs if isinstance(o, SendReward)]


def _all_act(lockstep, now, action=MOVE):
    """Every awaited agent acts on the current step; the outputs of the last action."""
    out = []
    for name in sorted(lockstep.awaited):
        out = lockstep.on_action(now, lockstep.names.index(name), lockstep.ns, action)
    return out


# --- start ------------------------------------------------------------------------------------


def test_the_world_waits_until_every_agent_and_the_recorder_are_matched():
    lockstep, world = _machine(recorder=True)
    assert lockstep.check_start(0.5, ["agent_1", "recorder"]) == []
    assert lockstep.check_start(1.0, ["recorder"]) == []
    assert lockstep.phase is Phase.WAITING and world.resets == 0
    assert lockstep.tick(1.0) == [] and lockstep.on_action(1.0, 0, 0, MOVE) == []
    out = lockstep.check_start(1.1, [])
    assert lockstep.phase is Phase.RUNNING
    assert out == [
        SendEvent(0, EpisodeStarted(episode=1, step=0)),
        SendReward(0, 0, 0.0, Status.START, 1),
        SendReward(1, 0, 0.0, Status.START, 1),
        SendState(0, ((0.0, 0.0), (0.0, 1.0))),
    ]
    assert lockstep.awaited == {"agent_0", "agent_1"}
    assert lockstep.check_start(1.2, []) == []  # once


def test_the_start_timeout_aborts_naming_who_is_missing():
    lockstep, _ = _machine(start_timeout=30.0, recorder=True)
    assert lockstep.check_start(29.9, ["agent_1", "recorder"]) == []
    out = lockstep.check_start(30.1, ["agent_1", "recorder"])
    error = "start timeout after 30 s: not matched on every topic: agent_1, recorder"
    assert out == [Log("error", error), SendEvent(0, RunAborted(error, 0)), Done(error)]
    assert lockstep.phase is Phase.DONE and lockstep.error == error
    assert lockstep.check_start(31.0, []) == [] and lockstep.tick(31.0) == []


# --- stepping ---------------------------------------------------------------------------------


def test_a_step_is_taken_once_every_travelling_agent_has_acted_on_it():
    lockstep, world = _started()
    assert lockstep.on_action(0.2, 0, 0, MOVE) == []
    assert lockstep.awaited == {"agent_1"}
    out = lockstep.on_action(0.3, 1, 0, None)
    assert world.steps == [{"agent_0": MOVE, "agent_1": None}]
    assert out == [
        SendReward(0, PERIOD, -0.1, Status.TRAVELLING, 1),
        SendReward(1, PERIOD, -0.1, Status.TRAVELLING, 1),
        SendState(PERIOD, ((1.0, 0.0), (0.0, 1.0))),
    ]
    assert lockstep.t == 1 and lockstep.awaited == {"agent_0", "agent_1"}


def test_the_worlds_crash_goes_out_with_the_reward_and_a_timed_out_stay_is_none():
    lockstep, _ = _started(max_steps=2, action_timeout=1.0)
    lockstep.on_action(0.2, 0, 0, WALL)
    out = lockstep.on_action(0.3, 1, 0, MOVE)
    assert [(o.index, o.status, o.crashed) for o in out if isinstance(o, SendReward)] == [
        (0, Status.TRAVELLING, True), (1, Status.TRAVELLING, False)]
    lockstep.on_action(0.4, 0, PERIOD, WALL)  # agent_1 times out: a stay, not a crash
    out = lockstep.tick(2.0)
    assert [(o.index, o.status, o.crashed) for o in out if isinstance(o, SendReward)] == [
        (0, Status.TRUNCATED, True), (1, Status.TRUNCATED, False)]


def test_late_duplicate_and_wrongly_stamped_actions_are_ignored():
    lockstep, world = _started()
    _all_act(lockstep, 0.2)
    assert lockstep.on_action(0.3, 0, 0, MOVE) == []  # for step 0, which is over
    assert lockstep.on_action(0.3, 0, 5 * PERIOD, MOVE) == []  # a step not yet sent
    assert lockstep.on_action(0.3, 0, PERIOD, MOVE) == []
    assert lockstep.on_action(0.3, 0, PERIOD, None) == []  # a second action for step 1
    assert len(world.steps) == 1 and lockstep.awaited == {"agent_1"}


def test_an_agent_that_arrived_is_no_longer_waited_for():
    lockstep, world = _started(arrive_after=(1, 3))
    out = _all_act(lockstep, 0.2)
    assert _rewards(out) == [(0, PERIOD, Status.ARRIVED), (1, PERIOD, Status.TRAVELLING)]
    assert _events(out) == [AgentArrived(episode=1, agent=0, step=1)]
    assert lockstep.awaited == {"agent_1"}
    out = lockstep.on_action(0.3, 1, PERIOD, MOVE)
    assert _rewards(out) == [(1, 2 * PERIOD, Status.TRAVELLING)]
    assert world.steps[-1] == {"agent_1": MOVE}
    assert len(next(o for o in out if isinstance(o, SendState)).positions) == 2  # every pose


# --- missed actions ---------------------------------------------------------------------------


def test_a_missed_action_counts_as_stay_after_the_action_timeout():
    lockstep, world = _started(action_timeout=1.0)
    assert lockstep.on_action(0.2, 0, 0, MOVE) == []
    assert lockstep.tick(1.0) == []  # 0.9 s since the step went out
    out = lockstep.tick(1.2)
    assert out[0] == Log("warning", "agent_1: no action within 1 s, counted as stay",
                         throttle_s=10.0)
    assert world.steps == [{"agent_0": MOVE, "agent_1": None}]
    assert _rewards(out) == [(0, PERIOD, Status.TRAVELLING), (1, PERIOD, Status.TRAVELLING)]
    assert lockstep.timeouts == 1
    # Its action for step 0, late, changes nothing; its action for step 1 counts.
    assert lockstep.on_action(1.3, 1, 0, MOVE) == []
    assert lockstep.awaited == {"agent_0", "agent_1"}


def test_an_agent_silent_for_max_missed_steps_in_a_row_is_lost():
    lockstep, _ = _started(action_timeout=1.0, max_missed=3)
    now = 0.1
    for missed in range(1, 3):
        lockstep.on_action(now, 0, lockstep.ns, MOVE)
        now += 1.1
        assert not any(isinstance(o, Done) for o in lockstep.tick(now)), missed
    lockstep.on_action(now, 0, lockstep.ns, MOVE)
    out = lockstep.tick(now + 1.1)
    error = "agent_1 lost: no action for 3 steps in a row (episode 1, step 2)"
    assert out[-3:] == [Log("error", error), SendEvent(2 * PERIOD, RunAborted(error, 1)),
                        Done(error)]
    assert lockstep.phase is Phase.DONE and lockstep.error == error
    assert lockstep.timeouts == 3


def test_an_action_in_between_resets_the_count_of_missed_ones():
    lockstep, _ = _started(arrive_after=(50, 50), action_timeout=1.0, max_missed=2)
    now = 0.1
    for answers in (False, True, False, True, False):
        lockstep.on_action(now, 0, lockstep.ns, MOVE)
        if answers:
            out = lockstep.on_action(now, 1, lockstep.ns, MOVE)
        else:
            now += 1.1
            out = lockstep.tick(now)
        assert not any(isinstance(o, Done) for o in out)
    assert lockstep.error is None and lockstep.timeouts == 3


# --- the recorder -----------------------------------------------------------------------------


def _gated(window=3, timeout=5.0):
    """One agent, a world that waits for the recorder; at step 2, the action for it in."""
    lockstep, world = _started(arrive_after=(50,), recorder=True, recorder_window=window,
                               recorder_timeout=timeout)
    assert lockstep.gated
    for now in (0.2, 0.3):  # steps 1 and 2: within the window of a recorder at -1
        assert _rewards(lockstep.on_action(now, 0, lockstep.ns, MOVE))
    assert lockstep.on_action(1.0, 0, lockstep.ns, MOVE) == []  # step 3 would be 4 ahead
    return lockstep, world


def test_the_world_holds_when_more_than_the_window_ahead_of_the_recorder():
    lockstep, world = _gated()
    assert lockstep.held and lockstep.holds == 1 and lockstep.t == 2 and len(world.steps) == 2
    assert lockstep.tick(2.0) == []
    # Progress that is not enough keeps it held; enough takes the held step.
    assert lockstep.on_progress(2.1, -PERIOD) == [] and lockstep.held
    out = lockstep.on_progress(2.2, 0)
    assert _rewards(out) == [(0, 3 * PERIOD, Status.TRAVELLING)] and not lockstep.held
    assert lockstep.on_progress(2.3, 2 * PERIOD) == []  # nothing held: nothing to release


def test_a_recorder_silent_for_the_recorder_timeout_is_not_waited_for_until_it_reports():
    lockstep, _ = _gated(timeout=5.0)
    assert lockstep.on_progress(4.0, -PERIOD) == []  # a report, still held
    assert lockstep.tick(8.9) == []  # 4.9 s since that report
    out = lockstep.tick(9.1)
    assert out[0] == Log("warning", "the recorder reported nothing for 5.1 s: stepping on "
                         "without waiting for it until it reports again (it may lose messages)")
    assert _rewards(out) == [(0, 3 * PERIOD, Status.TRAVELLING)]
    assert not lockstep.gated
    # While it says nothing the world steps on, however far ahead, without another word.
    for k in range(10):
        out = lockstep.on_action(10.0 + k, 0, lockstep.ns, MOVE)
        assert _rewards(out) and not any(isinstance(o, Log) for o in out)
    assert lockstep.holds == 1 and lockstep.t == 13
    # Once it reports again, the world waits for it again: it is far behind now.
    out = lockstep.on_progress(20.0, 2 * PERIOD)
    assert out == [Log("info", "the recorder reports again: waiting for it again")]
    assert lockstep.gated
    assert lockstep.on_action(20.1, 0, lockstep.ns, MOVE) == [] and lockstep.holds == 2
    assert _rewards(lockstep.on_progress(20.2, 11 * PERIOD)) == [
        (0, 14 * PERIOD, Status.TRAVELLING)]


def test_the_next_episode_waits_until_the_recorder_has_written_the_last_ones_start():
    """The arena's markers of an episode (a writer that keeps one) go out at its start: the
    next start, which replaces them, waits until the recorder's progress has reached it, even
    well within the window."""
    lockstep, _ = _started(arrive_after=(2,), episodes=3, recorder=True)
    _all_act(lockstep, 0.2)
    out = _all_act(lockstep, 0.3)  # the last step of episode 1 (start at 0)
    assert [type(e) for e in _events(out)] == [AgentArrived, EpisodeEnded]
    assert lockstep.held and lockstep.holds == 1 and lockstep.episode == 1
    assert lockstep.on_progress(0.4, -1) == [] and lockstep.held
    out = lockstep.on_progress(0.5, 0)
    assert _events(out) == [EpisodeStarted(2, 0)] and lockstep.ns == 3 * PERIOD
    _all_act(lockstep, 0.6)
    assert EpisodeEnded in [type(e) for e in _events(_all_act(lockstep, 0.7))]
    assert lockstep.held and lockstep.holds == 2  # the recorder is at step 0, not 3 yet
    assert _events(lockstep.on_progress(0.8, 3 * PERIOD)) == [EpisodeStarted(3, 0)]
    # A recorder already past the episode's start holds nothing.
    lockstep, _ = _started(arrive_after=(2,), episodes=3, recorder=True)
    lockstep.on_progress(0.15, 0)
    _all_act(lockstep, 0.2)
    assert EpisodeStarted(2, 0) in _events(_all_act(lockstep, 0.3))


def test_events_past_the_recorders_progress_never_outrun_the_events_history():
    """60 agents, one arriving per step: events pile up as fast as steps, and one step could
    send 63 (every arrival, the episode's end, the run's end, the next start). The world holds
    before that many more could be past what the recorder has written than the events' writer
    keeps (EVENT_HISTORY), well within the window."""
    lockstep, _ = _started(arrive_after=range(1, 61), episodes=3, max_steps=100, recorder=True)
    lockstep.on_progress(0.15, 0)  # the recorder stays at the first episode's start
    sent: list[int] = []
    now = 0.2
    while not lockstep.held:
        now += 0.001
        sent += [o.ns for o in _all_act(lockstep, now) if isinstance(o, SendEvent)]
    beyond = [ns for ns in sent if ns > 0]
    assert len(beyond) + 60 + 3 > EVENT_HISTORY >= len(beyond)
    assert lockstep.episode == 1 and lockstep.t < 40, "held for the events, not the window"
    out = lockstep.on_progress(now + 0.1, 0)  # still too many
    assert out == [] and lockstep.held
    out = lockstep.on_progress(now + 0.2, 30 * PERIOD)
    assert _rewards(out) and not lockstep.held


def test_no_recorder_window_means_never_waiting():
    lockstep, _ = _started(arrive_after=(50,), recorder=True, recorder_window=0)
    assert not lockstep.gated
    for k in range(20):
        assert _rewards(lockstep.on_action(0.2 + k, 0, lockstep.ns, MOVE))
    assert lockstep.holds == 0


# --- episodes and the end ---------------------------------------------------------------------


def test_episodes_run_back_to_back_until_the_run_is_finished():
    lockstep, world = _started(arrive_after=(1, 2), episodes=2, max_steps=3)
    _all_act(lockstep, 0.2)  # agent_0 arrives on step 1
    out = _all_act(lockstep, 0.3)  # agent_1 on step 2: the end of episode 1
    record = EpisodeRecord(episode=1, steps=2, capped=False, arrivals=(1, 2), timeouts=0)
    # The next episode's start takes a step of sim time of its own: stamps never repeat.
    assert _events(out) == [AgentArrived(1, 1, 2), EpisodeEnded(record),
                            EpisodeStarted(episode=2, step=0)]
    assert [o.ns for o in out if isinstance(o, SendEvent)] == [2 * PERIOD, 2 * PERIOD, 3 * PERIOD]
    assert _rewards(out)[-2:] == [(0, 3 * PERIOD, Status.START), (1, 3 * PERIOD, Status.START)]
    assert world.resets == 2 and lockstep.episode == 2
    world.arrive_after = [9, 9]  # the second episode runs into the cap
    _all_act(lockstep, 0.4)
    _all_act(lockstep, 0.5)
    out = _all_act(lockstep, 0.6)
    assert _rewards(out) == [(0, 6 * PERIOD, Status.TRUNCATED), (1, 6 * PERIOD, Status.TRUNCATED)]
    capped = EpisodeRecord(episode=2, steps=3, capped=True, arrivals=(None, None), timeouts=0)
    assert _events(out) == [EpisodeEnded(capped), RunFinished(episodes=2, steps=6)]
    assert out[-2:] == [Log("info", "finished 2 episodes, 6 steps"), Done(None)]
    assert lockstep.records == [record, capped] and lockstep.phase is Phase.DONE
    assert _all_act(lockstep, 0.7) == [] and lockstep.tick(99.0) == []


def test_the_finish_log_says_how_often_the_world_held():
    lockstep, world = _gated()
    world.arrive_after = [3]
    out = lockstep.on_progress(2.0, 2 * PERIOD)  # releases step 3, on which the agent arrives
    assert lockstep.phase is Phase.DONE
    assert Log("info", "finished 1 episodes, 3 steps (held 1 times for the recorder)") in out


# --- realtime ---------------------------------------------------------------------------------


def test_realtime_steps_with_each_agents_latest_action():
    lockstep, world = _started(mode="realtime", action_timeout=0.5)
    assert lockstep.on_action(0.2, 0, 0, 1) == []
    assert lockstep.on_action(0.2, 0, 0, 2) == []  # the latest counts
    assert lockstep.tick(5.0) == []  # no action timeouts in realtime
    out = lockstep.realtime_step(5.0)
    assert world.steps == [{"agent_0": 2, "agent_1": None}]
    assert _rewards(out) == [(0, PERIOD, Status.TRAVELLING), (1, PERIOD, Status.TRAVELLING)]
    lockstep.realtime_step(5.1)
    assert world.steps[-1] == {"agent_0": 2, "agent_1": None}  # kept until replaced


def test_realtime_does_not_step_before_the_start():
    lockstep, world = _machine(mode="realtime")
    assert lockstep.realtime_step(1.0) == [] and world.steps == []


# --- configuration ----------------------------------------------------------------------------


@pytest.mark.parametrize(("field", "value", "message"), [
    ("mode", "fast", "mode: must be lockstep or realtime, got 'fast'"),
    ("recorder_window", 100, "recorder_window: must be 0..99"),
    ("action_timeout", 0.0, "action_timeout: must be a number > 0"),
    ("rate_hz", float("nan"), "rate_hz: must be a number > 0"),
    ("max_missed", 0, "max_missed: must be >= 1"),
])
def test_a_bad_setting_is_refused_naming_it(field, value, message):
    with pytest.raises(ConfigError, match=message):
        LockstepConfig(**{field: value})
