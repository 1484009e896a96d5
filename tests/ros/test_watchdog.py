"""Orphans end: an agent or a recorder whose world is gone exits by itself."""

import contextlib
import os
import signal
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
import yaml

from swarm_nf_ros.core.actor_critic import FuzzyActorCritic
from swarm_nf_ros.errors import ConfigError
from swarm_nf_ros.ros.testing import node_commands, poll_until, stop_processes
from swarm_nf_ros.ros.watchdog import WorldWatchdog, check_world_timeout


def test_silence_counts_from_the_last_message_from_the_world():
    dog = WorldWatchdog(2.0, now=0.0)
    assert dog.expired(1.9) is None
    dog.heard(1.5)
    assert dog.expired(3.4) is None
    assert dog.expired(3.6) == pytest.approx(2.1)
    assert "no message from the world for 2.1 s (world_timeout 2 s)" in dog.reason(2.1)


def test_a_world_seen_in_the_graph_counts_as_heard_only_before_its_first_message():
    dog = WorldWatchdog(2.0, now=0.0)
    assert dog.expired(5.0, world_seen=True) is None  # waiting for its agents: no messages yet
    assert dog.expired(7.5) == pytest.approx(2.5)  # then it left the graph
    dog.heard(8.0)
    assert dog.expired(10.5, world_seen=True) == pytest.approx(2.5)  # killed, still in the graph


def test_a_world_that_holds_for_a_missing_agent_is_given_its_wait():
    dog = WorldWatchdog(2.0, now=0.0)
    dog.heard(1.0)
    dog.quiet_for(1.5, 30.0)  # its `missing` event: it waits up to 30 s for the agent
    assert dog.expired(33.0) is None
    assert dog.expired(33.6) == pytest.approx(2.1)


def test_world_timeout_zero_waits_for_ever_and_negative_is_refused():
    assert WorldWatchdog(check_world_timeout(0.0), now=0.0).expired(1e9) is None
    with pytest.raises(ConfigError, match="parameter world_timeout: must be a number"):
        check_world_timeout(-1.0)


@contextlib.contextmanager
def _nodes(commands: dict[str, list[str]], env: dict[str, str], logs: Path
           ) -> Iterator[dict[str, subprocess.Popen[bytes]]]:
    """Start each node as a process of its own (as a user does by hand); kill what is left."""
    procs: dict[str, subprocess.Popen[bytes]] = {}
    try:
        for name, cmd in commands.items():
            with open(logs / f"{name}.log", "wb") as log:
                procs[name] = subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT)
        yield procs
    finally:
        stop_processes(procs)


def test_agents_and_recorder_of_a_killed_world_save_and_exit_by_themselves(domain_id, tmp_path):
    world_timeout = 2.0
    ckpt = [tmp_path / f"agent_{i}.npz" for i in range(2)]
    params = {
        "/**": {"ros__parameters": {
            "scenario": "paper-b-individual", "episodes": 500, "seed": 0,
            "overrides": ["world.max_steps=400"], "recorder": True,
            "world_timeout": world_timeout,
        }},
        "/recorder": {"ros__parameters": {"bag_root": str(tmp_path / "bags"), "bag_name": "b"}},
        **{f"/agent_{i}/agent_{i}": {"ros__parameters": {"checkpoint": str(ckpt[i])}}
           for i in range(2)},
    }
    params_file = tmp_path / "params.yaml"
    params_file.write_text(yaml.safe_dump(params))
    commands = node_commands(params_file, 2)
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    with _nodes(commands, env, tmp_path) as procs:
        # Every agent has ended an episode (and saved it): the run is well under way.
        poll_until(lambda: all(p.is_file() for p in ckpt), 90, "both agents' first episode")
        procs["world"].send_signal(signal.SIGKILL)
        killed_at, killed_wall = time.monotonic(), time.time()
        ended: dict[str, float] = {}
        for name in ("agent_0", "agent_1", "recorder"):
            procs[name].wait(timeout=world_timeout + 30)
            ended[name] = time.monotonic() - killed_at
        codes = {name: procs[name].returncode for name in ended}
    logs = {name: (tmp_path / f"{name}.log").read_text() for name in ended}
    assert codes == dict.fromkeys(ended, 1), logs
    assert all(t <= world_timeout + 2.0 for t in ended.values()), ended
    for name, log in logs.items():
        assert f"ERROR: {name}: no message from the world for" in log, log[-2000:]
    for i in range(2):
        assert f"learner saved to {ckpt[i]}" in logs[f"agent_{i}"]
        assert ckpt[i].stat().st_mtime >= killed_wall  # saved on the way out
        assert FuzzyActorCritic.load(ckpt[i]).net.n_rules > 0
    assert "closed" in logs["recorder"] and (tmp_path / "bags" / "b" / "metadata.yaml").is_file()
