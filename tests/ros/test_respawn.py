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
from swarm_nf_ros.ros.respawn import Respawner, read_started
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

class _Proc:
    def __init__(self, code, pid=0):
        self.returncode = code
        self.pid = pid

    def poll(self):
        return self.returncode


def test_the_respawner_waits_for_the_dead_process_to_leave_the_graph_and_restarts_at_most_k_times(
    tmp_path
):
    from swarm_nf_ros.config import LearnerConfig

    learner = FuzzyActorCritic(LearnerConfig(), 2, np.random.default_rng(0))
    learner.save(tmp_path / "agent_1.npz")
    started, listed = [], tmp_path / "respawned.jsonl"
    respawner = Respawner(1, tmp_path, lambda name, extra: started.append((name, extra))
                          or _Proc(None, pid=4321), t0=0.0, started_file=listed)
    dead = _Proc(-9)
    procs = {"world": _Proc(None), "agent_0": _Proc(None), "agent_1": dead}
    in_graph = {"agent_1": True}
    respawner.check(procs, now=2.5, gone=lambda name: not in_graph[name])
    respawner.check(procs, now=5.0, gone=lambda name: not in_graph[name])
    # Its writers are still in the graph: nothing is started, nothing listed for the world.
    assert started == [] and procs["agent_1"] is dead and read_started(listed) == {}
    in_graph["agent_1"] = False
    respawner.check(procs, now=9.0, gone=lambda name: not in_graph[name])
    copy = tmp_path / "agent_1.resume-1.npz"
    assert started == [("agent_1", ["-p", "rejoin:=1", "-p", f"resume_from:={copy}"])]
    assert read_started(listed) == {("agent_1", 1): 4321}
    procs["agent_1"] = _Proc(-9)
    respawner.check(procs, now=10.0, gone=lambda name: True)  # dead again: the limit is reached
    assert len(started) == 1
    (restart,) = respawner.restarts
    assert (restart.agent, restart.process, restart.exit) == ("agent_1", 1, -9)
    assert (restart.died_s, restart.started_s) == (2.5, 9.0)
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


def test_an_impostor_beside_a_live_agent_under_respawn_stops_the_run_naming_it(
    domain_id, tmp_path
):
    """``--respawn`` allows no second writer: a node named agent_0 in /agent_0 that answers
    every step beside the real agent is refused as without respawn."""
    from tests.ros.test_guard import Rogue
    from swarm_nf_ros.ros.topics import ACTION_QOS, action_topic

    launcher, out = _launch_recorded(domain_id, tmp_path, 200, "impostor", "--respawn", "1",
                                     "--no-eval")
    with _watching(domain_id, launcher) as watch:
        assert spin_until(watch.executor, lambda: watch.kinds.count("end") >= 1, 90)
        rogue = Rogue(domain_id, action_topic(0), name="agent_0", namespace="/agent_0",
                      qos=ACTION_QOS)  # the agents' QoS: its moves reach the world
        try:
            _, stderr = launcher.communicate(timeout=120)
        finally:
            rogue.close()
    why = ("/agent_0/action: a second publisher from a node named 'agent_0' in namespace "
           "'/agent_0' (another run on this domain, or a node impersonating it)")
    assert launcher.returncode == 1 and f"ERROR: world: {why}; stopped" in stderr, stderr[-3000:]
    record = json.loads((out / "run.json").read_text())
    assert record["end"] == "aborted" and why in record["foreign_publishers"], record
    assert record["restarts"] == []


def test_a_node_in_a_dead_agents_place_is_not_taken_for_its_new_process(domain_id, tmp_path):
    """agent_1 is SIGKILLed; once its process has left the graph, a node of its name appears at
    once, as the launcher starts agent_1's new process: the world does not take it for that
    process (not the pid the launcher started), takes not one step with it, and stops the run
    naming it."""
    from tests.ros.test_guard import Rogue
    from swarm_nf_ros.ros.topics import ACTION_QOS, action_topic

    launcher, out = _launch_recorded(domain_id, tmp_path, 200, "replaced", "--respawn", "1",
                                     "--no-eval")
    with _watching(domain_id, launcher) as watch:
        assert spin_until(watch.executor, lambda: watch.kinds.count("end") >= 1, 90)
        os.kill(_child(launcher.pid, "--index\x001"), signal.SIGKILL)
        node = watch.executor.get_nodes()[0]

        def left() -> bool:
            return not [i for i in node.get_publishers_info_by_topic(action_topic(1))
                        if i.node_name == "agent_1"]

        assert spin_until(watch.executor, left, 60), "agent_1's writer still in the graph"
        ticks = watch.ticks
        rogue = Rogue(domain_id, action_topic(1), name="agent_1", namespace="/agent_1",
                      qos=ACTION_QOS)
        try:
            _, stderr = launcher.communicate(timeout=120)
        finally:
            rogue.close()
        assert watch.ticks == ticks  # the world held from the death to the end
    record = json.loads((out / "run.json").read_text())
    assert launcher.returncode == 1, stderr[-3000:]
    assert record["end"] == "aborted" and record["error"].startswith("/agent_1/action: a "), record
    assert "node named 'agent_1' in namespace '/agent_1'" in record["error"]
    (restart,) = record["restarts"]
    assert restart["episode"] is None  # no new process of agent_1 came back
