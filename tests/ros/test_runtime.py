"""Process plumbing of the node scripts (swarm_nf_ros.ros.runtime)."""

import fcntl
import os
import time

import pytest

from swarm_nf_ros.ros import agent_node, world_node
from swarm_nf_ros.ros.runtime import remove_stale_shm


def _segment(folder, name, age_s):
    for path in (folder / name, folder / f"{name}_el", folder / f"sem.{name}_mutex"):
        path.write_bytes(b"x")
        os.utime(path, (time.time() - age_s, time.time() - age_s))


def test_only_segments_of_dead_owners_are_removed(tmp_path):
    _segment(tmp_path, "fastrtps_dead", age_s=60)
    _segment(tmp_path, "fastrtps_alive", age_s=60)
    _segment(tmp_path, "fastrtps_port7411", age_s=60)
    _segment(tmp_path, "fastrtps_young", age_s=0)
    (tmp_path / "other_el").write_bytes(b"x")
    held = os.open(tmp_path / "fastrtps_alive_el", os.O_RDWR)
    fcntl.flock(held, fcntl.LOCK_EX)  # as a live participant holds its lock file
    try:
        assert remove_stale_shm(tmp_path) == 6
    finally:
        os.close(held)
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "fastrtps_alive", "fastrtps_alive_el", "fastrtps_young", "fastrtps_young_el",
        "other_el", "sem.fastrtps_alive_mutex", "sem.fastrtps_young_mutex",
    ]


def test_the_runtime_knows_no_concrete_node():
    """The nodes' scripts use the runtime; the system of all nodes is swarm_nf_ros.ros.system."""
    import subprocess
    import sys

    code = ("import sys, swarm_nf_ros.ros.runtime\n"
            "print(sorted(m for m in sys.modules if m.startswith('swarm_nf_ros.')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == str(["swarm_nf_ros.errors", "swarm_nf_ros.ros",
                                      "swarm_nf_ros.ros.runtime"])


@pytest.mark.parametrize("content, message", [
    (None, "no such file"),
    ("/**: {ros__parameters: {episodes: [1,\n", "not valid YAML (line"),
    ("- just\n- a list\n", "not a ROS parameter file"),
    ("/**:\n  episodes: 3\n", "not a ROS parameter file"),
])
@pytest.mark.parametrize("script", ["world", "agent"])
def test_a_node_script_with_a_broken_or_missing_params_file_is_one_line(
    script, content, message, tmp_path, capsys
):
    path = tmp_path / "params.yaml"
    if content is not None:
        path.write_text(content)
    if script == "world":
        code = world_node.main(["world_node", "--ros-args", "--params-file", str(path)])
    else:
        code = agent_node.main(["agent_node", "--index", "0", "--ros-args",
                                "--params-file", str(path)])
    err = capsys.readouterr().err.strip().splitlines()
    label = "world" if script == "world" else "agent_0"
    assert code == 2 and len(err) == 1, err
    assert err[0].startswith(f"ERROR: {label}: --params-file {path}: {message}"), err


def test_an_agent_script_with_a_negative_index_is_one_line(capsys, domain_id, monkeypatch):
    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain_id))
    code = agent_node.main(["agent_node", "--index", "-1"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and err == ["ERROR: agent_-1: index: must be >= 0, got -1"]


def test_ros_arguments_rcl_refuses_are_one_line(capsys, domain_id, monkeypatch):
    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain_id))
    code = world_node.main(["world_node", "--ros-args", "-p", "mode"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and err[0].startswith(
        "ERROR: world: ROS refused the arguments: "), err
