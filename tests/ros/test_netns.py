"""Other hosts: the world, each agent and the recorder each in a network namespace of its own,
over UDP only, give the same run as one host (and as the headless runner)."""

import json
import os
import subprocess
import time

import numpy as np
import pytest
import yaml

from swarm_nf_ros.cli import main
from swarm_nf_ros.ros import netns
from swarm_nf_ros.ros.testing import node_commands, stop_processes

_REASON = netns.unavailable()


def _learner_arrays(path):
    with np.load(path) as data:
        return {k: data[k] for k in data.files if k != "meta"}


@pytest.mark.skipif(_REASON is not None, reason=f"network namespaces: {_REASON}")
def test_nodes_on_separate_hosts_over_udp_run_the_same_episodes_as_one_host(domain_id, tmp_path):
    scenario, episodes, seed = "paper-b-swarm", 6, 11
    common = ["--scenario", scenario, "--episodes", str(episodes), "--seed", str(seed),
              "--set", "world.max_steps=300"]
    assert main(["train", *common, "--runs", "1", "--out", str(tmp_path / "train"),
                 "--no-plots", "--quiet"]) == 0
    headless = json.loads((tmp_path / "train" / "results.json").read_text())["runs"][0]

    learners = tmp_path / "learners"
    params = {
        "/**": {"ros__parameters": {"scenario": scenario, "episodes": episodes, "seed": seed,
                                    "overrides": ["world.max_steps=300"], "recorder": True}},
        "/recorder": {"ros__parameters": {"bag_root": str(tmp_path / "bags"), "bag_name": "b"}},
        # Each agent's checkpoint is a path on its own host (here: the one file system).
        **{f"/agent_{i}/agent_{i}": {"ros__parameters": {
            "checkpoint": str(learners / f"agent_{i}.npz")}} for i in range(2)},
    }
    params_file = tmp_path / "params.yaml"
    params_file.write_text(yaml.safe_dump(params))
    commands = node_commands(params_file, 2)
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="SUBNET",
               FASTRTPS_DEFAULT_PROFILES_FILE=str(netns.UDP_PROFILE))
    procs: dict[str, subprocess.Popen[bytes]] = {}
    with netns.hosts(list(commands)) as hosts:
        try:
            for (name, cmd), host in zip(commands.items(), hosts):
                with open(tmp_path / f"{name}.log", "wb") as log:
                    procs[name] = subprocess.Popen(host.command(cmd), env=env, stdout=log,
                                                   stderr=subprocess.STDOUT)
            deadline = time.monotonic() + 240
            for name, p in procs.items():
                p.wait(timeout=max(1.0, deadline - time.monotonic()))
            traffic = {name: host.traffic() for name, host in zip(commands, hosts)}
        finally:
            stop_processes(procs)
    logs = {name: (tmp_path / f"{name}.log").read_text()[-2000:] for name in procs}
    assert {name: p.returncode for name, p in procs.items()} == dict.fromkeys(procs, 0), logs
    # Everything went through the bridge: each host sent and received the run's traffic.
    assert all(rx > 100_000 and tx > 20_000 for rx, tx in traffic.values()), traffic

    from swarm_nf_ros.bag.commands import episodes as bag_episodes

    rows, damage = bag_episodes(tmp_path / "bags" / "b")
    assert not damage
    assert [r.steps for r in rows] == headless["episode_steps"]
    for i in range(2):
        ros_arrays = _learner_arrays(learners / f"agent_{i}.npz")
        ref = _learner_arrays(tmp_path / "train" / "learners" / "run_0" / f"agent_{i}.npz")
        assert ros_arrays.keys() == ref.keys()
        for key in ref:
            np.testing.assert_array_equal(ros_arrays[key], ref[key], err_msg=f"agent {i} {key}")

