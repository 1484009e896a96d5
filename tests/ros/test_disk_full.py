"""A full disk: under the bag (the recorder dies, the run stops at once, the partial bag is
recovered), under the checkpoints (one line, the learner kept in memory and saved at the end)
and under --out. The disk is a 3 MiB tmpfs (the tests run as root); where mounting is not
allowed, the in-process tests inject ENOSPC instead."""

import contextlib
import errno
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from swarm_nf_ros.bag import writer as bag_writer
from swarm_nf_ros.bag.reader import BagReader
from swarm_nf_ros.cli import main
from swarm_nf_ros.core.actor_critic import FuzzyActorCritic
from swarm_nf_ros.ros.names import CLOCK

ENOSPC = "No space left on device (ENOSPC)"


@contextlib.contextmanager
def _tmpfs(path, size="3m"):
    """A small tmpfs at ``path``, or None where mounting is not allowed."""
    path.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(path)],
                      capture_output=True).returncode != 0:
        yield None
        return
    try:
        yield path
    finally:
        subprocess.run(["umount", "-l", str(path)], check=False)


def _fill(disk):
    """Fill ``disk`` up to the last byte; returns the filler file."""
    filler = disk / "filler"
    fd = os.open(filler, os.O_WRONLY | os.O_CREAT)
    try:
        for chunk in (65536, 4096, 1):
            with contextlib.suppress(OSError):
                while True:
                    os.write(fd, bytes(chunk))
    finally:
        os.close(fd)
    return filler


def _recover(bag, out):
    assert main(["bag", "recover", str(bag), str(out)]) == 0
    return BagReader(out)


def test_a_full_disk_under_the_bag_stops_the_run_at_once_and_the_bag_recovers(
    tmp_path, domain_id
):
    with _tmpfs(tmp_path / "disk") as disk:
        if disk is None:
            pytest.skip("mounting a tmpfs is not allowed here; the in-process test injects it")
        out = tmp_path / "out"
        env = {**os.environ, "ROS_DOMAIN_ID": str(domain_id)}
        proc = subprocess.run(
            [sys.executable, "-m", "swarm_nf_ros.cli", "run", "--scenario", "paper-b-swarm",
             "--episodes", "300", "--set", "world.max_steps=400", "--bag-root", str(disk),
             "--bag-name", "full", "--quiet", "--no-eval", "--out", str(out)],
            env=env, capture_output=True, text=True, timeout=300)
        err = [line for line in proc.stderr.splitlines() if line.startswith("ERROR")]
        bag = disk / "full"
        assert proc.returncode == 1 and err == [
            f"ERROR: recorder: cannot write the bag {bag}: {ENOSPC}; the partial bag stays "
            f"there (swarm-nf bag recover {bag} OUT makes a valid one); the run was stopped"
        ], proc.stderr
        report = json.loads((out / "run.json").read_text())
        assert report["error"] == err[0].removeprefix("ERROR: ")
        recovered = _recover(bag, tmp_path / "recovered")
    clocks = sum(1 for m in recovered.messages() if m.topic == CLOCK)
    assert clocks > 1000
    # Stopped at once: at most one more episode than the bag holds the start of.
    steps = sum(e["steps"] for e in report["episodes"])
    assert steps <= clocks + 400, (steps, clocks)
    assert report["exit"]["world"] == 130 and report["exit"]["recorder"] == 1


def test_a_recorder_that_cannot_write_stops_an_in_process_run(tmp_path, domain_id, monkeypatch,
                                                              capsys):
    write = bag_writer.BagWriter.write
    calls = []

    def full_after_2000(self, topic, data, log_time_ns):
        calls.append(1)
        if len(calls) > 2000:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        write(self, topic, data, log_time_ns)

    monkeypatch.setattr(bag_writer.BagWriter, "write", full_after_2000)
    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain_id))
    # The bag written in this process (not by the writer child), so that ENOSPC can be
    # injected into its writes.
    monkeypatch.setattr("swarm_nf_ros.ros.recorder.BagWriterProcess", bag_writer.BagWriter)
    out = tmp_path / "out"
    code = main(["run", "--scenario", "paper-b-swarm", "--episodes", "30", "--set",
                 "world.max_steps=400", "--in-process", "--bag-root", str(tmp_path),
                 "--bag-name", "full", "--quiet", "--no-eval", "--out", str(out)])
    err = [line for line in capsys.readouterr().err.splitlines() if line.startswith("ERROR")]
    bag = tmp_path / "full"
    assert code == 1 and err == [
        f"ERROR: recorder: cannot write the bag {bag}: {ENOSPC}; the partial bag stays there "
        f"(swarm-nf bag recover {bag} OUT makes a valid one); the run was stopped"], err
    assert len(json.loads((out / "run.json").read_text())["episodes"]) < 30
    monkeypatch.undo()  # room again for the recovered bag
    assert sum(1 for _ in _recover(bag, tmp_path / "recovered").messages()) > 0


def test_a_checkpoint_on_a_full_disk_is_one_line_and_saved_at_the_end(
    tmp_path, swarm_system, monkeypatch
):
    with _tmpfs(tmp_path / "disk") as disk:
        if disk is None:  # inject the full disk instead
            disk = tmp_path / "disk"
            save = FuzzyActorCritic.save
            monkeypatch.setattr(FuzzyActorCritic, "save", lambda self, path: (
                save(self, path) if not (disk / "filler").exists()
                else (_ for _ in ()).throw(OSError(errno.ENOSPC, os.strerror(errno.ENOSPC)))))
            (disk / "filler").write_bytes(b"x")
            filler = disk / "filler"
        else:
            filler = _fill(disk)
        ckpt = disk / "agent_0.npz"
        with swarm_system("paper-b-swarm", episodes=3, seed=2,
                          overrides=["world.max_steps=100"],
                          agent_params={0: {"checkpoint": str(ckpt)}}) as system:
            agent = system.agents[0]
            system.wait_until(lambda: agent.episodes_done >= 1, 30, "agent 0's first episode")
            assert agent._save_failed and not ckpt.exists()
            filler.unlink()  # room again before the end
            result = system.wait_finished(timeout_s=60)
            v = agent.learner.v.copy()
        assert result.error is None and agent.error is None
        assert np.array_equal(FuzzyActorCritic.load(ckpt).v, v)


def test_a_checkpoint_that_cannot_be_written_even_at_the_end_fails_the_agent_in_one_line(
    tmp_path, swarm_system, monkeypatch
):
    ckpt = tmp_path / "agent_0.npz"
    monkeypatch.setattr(FuzzyActorCritic, "save", lambda self, path: (_ for _ in ()).throw(
        OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))))
    with swarm_system("paper-a", episodes=2, overrides=["world.max_steps=100"],
                      agent_params={0: {"checkpoint": str(ckpt)}}) as system:
        result = system.wait_finished(timeout_s=60)
        agent = system.agents[0]
    assert result.error is None and len(result.episodes) == 2
    assert agent.error == f"cannot save the learner to {ckpt}: {ENOSPC}; it is lost"


def test_out_on_a_full_disk_is_one_line(tmp_path, capsys):
    with _tmpfs(tmp_path / "disk") as disk:
        if disk is None:
            pytest.skip("mounting a tmpfs is not allowed here")
        _fill(disk)
        assert main(["run", "--scenario", "paper-a", "--no-record",
                     "--out", str(disk / "out")]) == 2
        err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
        assert err == [f"ERROR: {disk / 'out'}: output folder is not writable (No space left "
                       "on device)"], err
