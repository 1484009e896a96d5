"""Agents that die and come back: the world's hold (no DDS), the launcher's restarts, and
`swarm-nf run --respawn` with an agent process SIGKILLed mid-run (a new process's way back
into the run: tests/ros/test_rejoin.py)."""

import json
import os
import re
import signal
from pathlib import Path

import numpy as np
import pytest

from swarm_nf_ros.core.actor_critic import FuzzyActorCritic
from swarm_nf_ros.ros.events import AgentBack, AgentMissing, decode_event, encode_event
from swarm_nf_ros.ros.lockstep import Phase, SendState
from swarm_nf_ros.ros.rejoin import learner_digest
from swarm_nf_ros.ros.respawn import Respawner
from swarm_nf_ros.ros.runtime import spin_until
from tests.ros.test_launch import _child, _launch_recorded, _watching
from tests.ros.test_lockstep import MOVE, PERIOD, _events, _started


# --- the world's hold -------------------------------------------------------------------------

def test_a_missing_agent_holds_the_lockstep_until_a_new_process_is_back():
    lockstep, world = _started(arrive_after=(5, 5), respawn=True)
    lockstep.on_action(0.2, 0, 0, MOVE)
    out = lockstep.on_agent_lost(0.3, 1)
    assert _events(out) == [AgentMissing(episode=1, agent=1, step=0, wait_s=30.0)]
    assert lockstep.on_agent_lost(0.4, 1) == []  # announced once
    # Far past every timeout: nothing times out, nothing steps.
    assert lockstep.tick(20.0) == [] and lockstep.t == 0 and world.steps == []
    out = lockstep.on_agent_back(21.0, 1)
    (back,) = _events(out)
    assert back == AgentBack(episode=1, agent=1, step=0, ns=0, returns=1, acting=True,
                             held_s=pytest.approx(20.9))
    assert lockstep.tick(21.5) == [] and lockstep.t == 0  # a fresh action_timeout from now
    out = lockstep.on_action(21.6, 1, 0, MOVE)
    assert lockstep.t == 1 and world.steps == [{"agent_0": MOVE, "agent_1": MOVE}]
    assert lockstep.timeouts == 0


def test_a_step_whose_actions_are_in_waits_for_the_missing_agent():
    lockstep, world = _started(arrive_after=(5, 5), respawn=True)
    lockstep.on_action(0.2, 1, 0, MOVE)  # agent_1 acted, then died
    lockstep.on_agent_lost(0.3, 1)
    lockstep.on_action(0.4, 0, 0, MOVE)
    assert lockstep.t == 0
    out = lockstep.on_agent_back(3.0, 1)
    (back,) = _events(out)
    assert back.acting is False and back.returns == 1  # its action for step 0 is in
    assert lockstep.t == 1 and any(isinstance(o, SendState) for o in out)


def test_an_agent_that_never_comes_back_aborts_after_start_timeout():
    lockstep, _ = _started(respawn=True, start_timeout=5.0)
    lockstep.on_agent_lost(1.0, 0)
    assert lockstep.tick(5.9) == []
    lockstep.tick(6.1)
    assert lockstep.phase is Phase.DONE and "agent_0 lost: missing for 5.1 s" in lockstep.error


def test_without_respawn_a_lost_writer_changes_nothing():
    lockstep, _ = _started()
    assert lockstep.on_agent_lost(0.3, 1) == [] and lockstep.on_agent_back(0.4, 1) == []
    assert not lockstep.missing and lockstep.returns == [0, 0]


def test_a_stalled_process_alive_again_lets_the_world_go_on_without_a_back_event():
    lockstep, _ = _started(respawn=True)
    lockstep.on_action(0.2, 0, 0, MOVE)
    lockstep.on_agent_lost(0.3, 1)
    lockstep.on_action(0.4, 1, 0, MOVE)  # it was only slow
    assert lockstep.t == 0
    out = lockstep.on_agent_alive(2.0, 1)
    assert not _events(out) and lockstep.t == 1 and lockstep.returns == [0, 0]


def test_the_respawn_events_round_trip():
    back = AgentBack(episode=3, agent=1, step=17, ns=1_700_000_000, returns=2, acting=False,
                     held_s=2.5)
    for event in (back, AgentMissing(episode=3, agent=1, step=17, wait_s=30.0)):
        kind, values = encode_event(event)
        assert decode_event(kind, values) == event


def _back(ns, acting=True, returns=1, agent=1):
    return AgentBack(episode=2, agent=agent, step=ns // PERIOD, ns=ns, returns=returns,
                     acting=acting, held_s=1.0)


# --- the launcher's part ----------------------------------------------------------------------

class _Dead:
    def __init__(self, code):
        self.returncode = code

    def poll(self):
        return self.returncode


def test_the_respawner_copies_the_checkpoint_and_restarts_at_most_k_times(tmp_path):
    from swarm_nf_ros.config import LearnerConfig

    learner = FuzzyActorCritic(LearnerConfig(), 2, np.random.default_rng(0))
    learner.save(tmp_path / "agent_1.npz")
    started = []
    respawner = Respawner(1, tmp_path, lambda name, extra: started.append((name, extra))
                          or _Dead(-9), t0=0.0)
    procs = {"world": _Dead(None), "agent_0": _Dead(None), "agent_1": _Dead(-9)}
    respawner.check(procs, now=2.5)
    copy = tmp_path / "agent_1.resume-1.npz"
    assert started == [("agent_1", ["-p", "rejoin:=1", "-p", f"resume_from:={copy}"])]
    respawner.check(procs, now=3.0)  # dead again: the limit is reached
    assert len(started) == 1
    (restart,) = respawner.restarts
    assert (restart.agent, restart.process, restart.died_s, restart.exit) == ("agent_1", 1, 2.5, -9)
    assert restart.resumed_from == str(copy)
    assert restart.learner_sha256 == learner_digest(learner.state_arrays())
    respawner.on_back([_back(4 * PERIOD)])
    assert (restart.episode, restart.step, restart.held_s) == (2, 4, 1.0)


# --- the whole system -------------------------------------------------------------------------

def _assert_every_step_in_the_bag(bag: Path, restarted: int) -> None:
    """Every /clock, pose, reward and action of the run is in the bag; the restarted agent's
    diagnostics miss the steps its dead process had not published and the one its new process
    came in on (an action without an update)."""
    from swarm_nf_ros.bag.commands import episodes
    from swarm_nf_ros.bag.reader import BagReader

    rows, damage = episodes(bag)
    assert not damage
    counts: dict[str, int] = {}
    for msg in BagReader(bag).messages():
        counts[msg.topic] = counts.get(msg.topic, 0) + 1
    starts = len(rows)
    assert counts["/swarm/poses"] == counts["/clock"] == sum(r.steps for r in rows) + starts
    for i in range(len(rows[0].arrivals)):
        moves = sum(r.arrivals[i] or r.steps for r in rows)
        assert counts[f"/agent_{i}/action"] == moves, i
        assert counts[f"/agent_{i}/reward"] == moves + starts, i
        diagnostics = counts[f"/agent_{i}/diagnostics"]
        assert diagnostics == moves if i != restarted else moves - 2 <= diagnostics < moves, i


def test_an_agent_killed_mid_run_comes_back_from_its_checkpoint_and_the_run_finishes(
    domain_id, tmp_path
):
    episodes = 4
    launcher, out = _launch_recorded(domain_id, tmp_path, episodes, "respawn",
                                     "--respawn", "1", "--no-eval")
    with _watching(domain_id, launcher) as watch:
        # Mid-episode, once agent_1 has saved a learner (after its first episode).
        assert spin_until(watch.executor, lambda: watch.kinds.count("end") >= 1, 90)
        ticks = watch.ticks
        assert spin_until(watch.executor, lambda: watch.ticks >= ticks + 20, 30)
        os.kill(_child(launcher.pid, "--index\x001"), signal.SIGKILL)
        _, stderr = launcher.communicate(timeout=180)
    assert launcher.returncode == 0, stderr[-3000:]
    record = json.loads((out / "run.json").read_text())
    assert record["end"] == "finished" and len(record["episodes"]) == episodes
    assert record["exit"] == {"recorder": 0, "world": 0, "agent_0": 0, "agent_1": 0}
    (restart,) = record["restarts"]
    copy = out / "learners" / "agent_1.resume-1.npz"
    assert restart["agent"] == "agent_1" and restart["process"] == 1 and restart["exit"] == -9
    assert Path(restart["resumed_from"]) == copy
    assert restart["episode"] >= 1 and restart["held_s"] > 0
    # The new process had exactly the checkpoint's learner when it came back in.
    resumed = FuzzyActorCritic.load(copy)
    assert resumed.net.n_rules > 0  # a trained learner, not a fresh one
    digest = learner_digest(resumed.state_arrays())
    assert restart["learner_sha256"] == digest
    log = (out / "logs" / "agent_1.log").read_text()
    logged = re.findall(r"new process 1 of a run in progress, learner sha256 (\w+)", log)
    assert logged == [digest], log[-3000:]
    assert "rejoined at episode" in log
    _assert_every_step_in_the_bag(Path(record["bag"]), restarted=1)


def test_respawn_takes_a_count_of_agent_processes(capsys):
    from swarm_nf_ros.cli import main

    assert main(["run", "--respawn", "1", "--in-process"]) == 2
    assert main(["run", "--respawn", "-1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["ERROR: --respawn restarts agent processes: not with --in-process",
                   "ERROR: --respawn: must be >= 0, got -1"]
