"""`swarm-nf run`'s inputs: what it refuses before anything starts (one line, exit 2), and the
scenario fields it honours as `swarm-nf train` does."""

import json

import numpy as np
import pytest

from swarm_nf_ros.cli import main
from swarm_nf_ros.core.actor_critic import FuzzyActorCritic
from swarm_nf_ros.ros import launch as launch_module

COMMON = ["--scenario", "paper-b-swarm", "--set", "world.max_steps=80", "--episodes", "3",
          "--quiet"]


def _err(capsys):
    return [line for line in capsys.readouterr().err.splitlines() if line.strip()]


def _starts(n):
    return "world.starts=[" + ",".join(f"[{1 + i % 30},{1 + i // 30}]" for i in range(n)) + "]"


def test_more_agents_than_the_limit_are_refused_before_anything_starts(tmp_path, capsys):
    out = tmp_path / "out"
    n = launch_module.MAX_AGENTS + 1
    assert main(["run", "--scenario", "paper-b-swarm", "--set", _starts(n), "--no-record",
                 "--out", str(out)]) == 2
    assert _err(capsys) == [
        f"ERROR: world.starts: {n} agents; swarm-nf run starts at most 64 (a node process "
        "each, about 85 MiB); train headless for more"]
    assert not out.exists()


def test_a_run_that_does_not_fit_in_memory_is_refused_before_anything_starts(
    tmp_path, capsys, monkeypatch
):
    monkeypatch.setattr(launch_module, "memory_available_mib", lambda: 500.0)
    out = tmp_path / "out"
    assert main(["run", "--scenario", "paper-b-swarm", "--set", _starts(8), "--no-record",
                 "--out", str(out)]) == 2
    assert _err(capsys) == [
        "ERROR: 8 agents need about 850 MiB (10 nodes x 85 MiB), only 500 MiB are available"]
    assert not out.exists()


def test_a_pretraining_is_refused_in_one_line(tmp_path, capsys):
    assert main(["run", "--scenario", "paper-d", "--no-record", "--out", str(tmp_path)]) == 2
    (err,) = _err(capsys)
    assert err.startswith("ERROR: experiment.pretrain: paper-d starts from paper-b-swarm's "
                          "learners, and swarm-nf run does not pretrain"), err


@pytest.mark.parametrize("content", [None, b"not a learner"])
def test_a_missing_or_corrupt_init_from_is_refused_in_one_line(tmp_path, capsys, content):
    root = tmp_path / "learners"
    if content is not None:
        (root / "run_0").mkdir(parents=True)
        (root / "run_0" / "agent_0.npz").write_bytes(content)
    assert main(["run", *COMMON, "--set", f"experiment.init_from={root}", "--no-record",
                 "--out", str(tmp_path / "out")]) == 2
    (err,) = _err(capsys)
    assert err.startswith(f"ERROR: {root / 'run_0' / 'agent_0.npz'}: "), err


def test_run_starts_from_init_from_as_train_does(tmp_path, domain_id, monkeypatch):
    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain_id))
    pre, ref, out = tmp_path / "pre", tmp_path / "ref", tmp_path / "out"
    assert main(["train", *COMMON, "--runs", "1", "--workers", "1", "--no-plots",
                 "--out", str(pre)]) == 0
    init = ["--set", f"experiment.init_from={pre / 'learners'}"]
    assert main(["train", *COMMON, *init, "--runs", "1", "--workers", "1", "--no-plots",
                 "--out", str(ref)]) == 0
    assert main(["run", *COMMON, *init, "--in-process", "--no-record", "--no-eval",
                 "--out", str(out)]) == 0
    steps = [e["steps"] for e in json.loads((out / "run.json").read_text())["episodes"]]
    assert steps == json.loads((ref / "results.json").read_text())["runs"][0]["episode_steps"]
    for i in range(2):
        ours = FuzzyActorCritic.load(out / "learners" / f"agent_{i}.npz")
        theirs = FuzzyActorCritic.load(ref / "learners" / "run_0" / f"agent_{i}.npz")
        fresh = FuzzyActorCritic.load(pre / "learners" / "run_0" / f"agent_{i}.npz")
        assert np.array_equal(ours.v, theirs.v) and np.array_equal(ours.w, theirs.w)
        assert ours.net.n_rules >= fresh.net.n_rules


def test_a_run_removes_the_port_files_dead_processes_left_in_dev_shm(tmp_path, monkeypatch):
    """Fast DDS port files (``fastrtps_port<N>``, its ``_el`` lock and its semaphore) of
    processes that are gone, as the segments: at the start of every run."""
    import os
    import time

    from swarm_nf_ros.ros.runtime import SHM_DIR

    name = f"fastrtps_port{70000 + os.getpid() % 10000}"  # above any real port
    paths = [SHM_DIR / name, SHM_DIR / f"{name}_el", SHM_DIR / f"sem.{name}_mutex"]
    old = time.time() - 60
    for path in paths:
        path.write_bytes(b"x")
        os.utime(path, (old, old))
    monkeypatch.setenv("ROS_DOMAIN_ID", "233")  # refused just after the clean-up: no run
    try:
        assert main(["run", *COMMON, "--no-record", "--out", str(tmp_path / "out")]) == 2
        assert not any(p.exists() for p in paths)
    finally:
        for path in paths:
            path.unlink(missing_ok=True)
