"""`swarm-nf run`: real processes (and one executor) against the headless runner."""

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.context import Context
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from swarm_nf_ros.cli import main
from swarm_nf_ros.ros import launch as launch_module
from swarm_nf_ros.ros.convert import event_from_msg
from swarm_nf_ros.ros.events import (
    EpisodeEnded,
    EpisodeRecord,
    EpisodeStarted,
    RunAborted,
    RunFinished,
)
from swarm_nf_ros.ros.runtime import make_executor, spin_until
from swarm_nf_ros.ros.testing import poll_until
from swarm_nf_ros.ros.convert import stamp_ns
from swarm_nf_ros.ros.topics import (
    CLOCK,
    EPISODE,
    EVENT_QOS,
    PROGRESS_QOS,
    RECORDER_PROGRESS,
    STEP_QOS,
)


def test_the_run_log_follows_the_episode_events_into_run_json(tmp_path):
    log = launch_module.RunLog()
    first = EpisodeRecord(episode=1, steps=400, capped=True, arrivals=(None, 377), timeouts=2)
    second = EpisodeRecord(episode=2, steps=90, capped=False, arrivals=(90, 88), timeouts=0)
    for now, event in [(1.0, EpisodeStarted(1)), (1.5, EpisodeEnded(first)),
                       (1.6, EpisodeStarted(2)), (2.0, EpisodeEnded(second)),
                       (2.0, RunFinished(episodes=2, steps=491))]:
        log.on_event(event, now)
    assert log.records == [first, second] and log.final == RunFinished(2, 491)
    assert log.steps_per_s() == 490.0
    report = launch_module.RunReport(
        scenario="paper-b-swarm", mode="processes", domain_id=7, episodes=tuple(log.records),
        end="finished", error=None, startup_s=1.0, wall_s=2.5, steps_per_s=log.steps_per_s(),
        exit={"world": 0, "agent_0": 0, "agent_1": -9}, bag=None,
    )
    launch_module.write_run_report(tmp_path / "run.json", report)
    record = json.loads((tmp_path / "run.json").read_text())
    assert list(record) == ["scenario", "mode", "domain_id", "episodes", "end", "error",
                            "startup_s", "wall_s", "steps_per_s", "exit", "bag",
                            "foreign_publishers", "refused", "restarts"]
    assert record["foreign_publishers"] == [] and record["refused"] == {}
    assert record["episodes"] == [
        {"episode": 1, "steps": 400, "capped": True, "timeouts": 2},
        {"episode": 2, "steps": 90, "capped": False, "timeouts": 0},
    ]
    assert record["exit"] == {"world": 0, "agent_0": 0, "agent_1": -9}


def test_an_aborted_run_is_reported_with_its_error():
    log = launch_module.RunLog()
    log.on_event(RunAborted(error="agent_1 lost", episode=3), 4.0)
    assert log.final == RunAborted("agent_1 lost", 3) and log.steps_per_s() is None


def _learner_arrays(path: Path) -> dict[str, np.ndarray]:
    with np.load(path) as data:
        return {k: data[k] for k in data.files if k != "meta"}


@pytest.mark.parametrize(("scenario", "episodes", "extra"), [
    ("paper-a", 30, []), ("paper-b-swarm", 30, []), ("paper-II-swarm", 12, []),
    ("paper-b-swarm", 12, ["--set", "learner.inputs=position+neighbour"]),
])
def test_ros_runs_equal_the_headless_runner(
    scenario, episodes, extra, domain_id, tmp_path, monkeypatch, capsys
):
    """Same seed, same episodes: the grid and the continuous maze (real-valued poses and
    directions through the messages), and inputs built from every agent's pose, as processes
    and in one process."""
    seed = 11
    common = ["--scenario", scenario, "--episodes", str(episodes), "--seed", str(seed),
              "--set", "world.max_steps=300", *extra]
    assert main(["train", *common, "--runs", "1", "--out", str(tmp_path / "train"),
                 "--no-plots", "--quiet"]) == 0
    headless = json.loads((tmp_path / "train" / "results.json").read_text())["runs"][0]

    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain_id))
    for mode, flags in (("processes", []), ("in-process", ["--in-process"])):
        out = tmp_path / mode
        with _SharedMemoryOfChildren() as shm:
            assert main(["run", *common, "--out", str(out), "--quiet", *flags,
                         "--bag-root", str(tmp_path / "bags"), "--bag-name", mode]) == 0, mode
        record = json.loads((out / "run.json").read_text())
        assert [e["steps"] for e in record["episodes"]] == headless["episode_steps"], mode
        _assert_every_step_recorded(tmp_path / "bags" / mode)
        if mode == "processes":  # the children ended with os._exit; their segments are gone
            assert shm.owned and not shm.left(), (sorted(shm.owned), shm.left())
            log = (out / "logs" / "recorder.log").read_text()
            busy = "the CPU is busy" in capsys.readouterr().out  # then at normal priority
            assert busy or "recording in the background (SCHED_IDLE" in log, log[-2000:]
        assert all(e["timeouts"] == 0 for e in record["episodes"])
        greedy = json.loads((out / "greedy.json").read_text())  # what the agents learned
        assert greedy["arrivals"] == headless["greedy_steps"], mode
        assert (out / "routes_greedy.png").exists()
        for i in range(len(headless["greedy_steps"])):
            ros = _learner_arrays(out / "learners" / f"agent_{i}.npz")
            ref = _learner_arrays(tmp_path / "train" / "learners" / "run_0" / f"agent_{i}.npz")
            assert ros.keys() == ref.keys()
            for key in ref:
                np.testing.assert_array_equal(ros[key], ref[key], err_msg=f"{mode} agent {i} {key}")


def test_a_foreground_recorder_records_every_step(domain_id, tmp_path, monkeypatch):
    """``--foreground-recorder``: the recorder stays at normal priority (elsewhere, as
    processes, it records in the background while it keeps up) and the bag holds every step."""
    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain_id))
    out = tmp_path / "run"
    assert main(["run", "--scenario", "paper-b-swarm", "--episodes", "12", "--seed", "3",
                 "--set", "world.max_steps=300", "--out", str(out), "--quiet",
                 "--foreground-recorder", "--bag-root", str(tmp_path / "bags"),
                 "--bag-name", "fg"]) == 0
    log = (out / "logs" / "recorder.log").read_text()
    assert "background" not in log, log[-2000:]
    _assert_every_step_recorded(tmp_path / "bags" / "fg")


def _assert_every_step_recorded(bag: Path) -> None:
    """Each topic of the bag from step 0 to the end: nothing lost at start-up or later."""
    from swarm_nf_ros.bag.commands import episodes
    from swarm_nf_ros.bag.reader import BagReader, decoded

    rows, damage = episodes(bag)
    assert not damage
    counts: dict[str, int] = {}
    first: dict[str, int] = {}
    for msg, content in decoded(BagReader(bag)):
        counts[msg.topic] = counts.get(msg.topic, 0) + 1
        header = getattr(content, "header", None)
        if header is not None and msg.topic not in first:
            first[msg.topic] = header.stamp.sec * 10**9 + header.stamp.nanosec
    starts = len(rows)
    assert counts["/swarm/poses"] == counts["/clock"] == sum(r.steps for r in rows) + starts
    for i in range(len(rows[0].arrivals)):
        moves = sum(r.arrivals[i] or r.steps for r in rows)  # one action per move
        assert counts[f"/agent_{i}/action"] == counts[f"/agent_{i}/diagnostics"] == moves, i
        assert counts[f"/agent_{i}/reward"] == moves + starts, i
    # Every per-step topic begins at step 0; diagnostics with the first update, after step 1.
    assert {t: ns for t, ns in first.items() if "diagnostics" not in t} == dict.fromkeys(
        (t for t in first if "diagnostics" not in t), 0)
    assert {ns for t, ns in first.items() if "diagnostics" in t} <= {0, 100_000_000}, first


class _SharedMemoryOfChildren:
    """The Fast DDS shared-memory files (/dev/shm/fastrtps_*) this process's children own, found
    while they run: each owner holds an flock on the file's ``_el`` lock file (/proc/locks).
    This run's, and no other process's on the machine (ports of 7000 and up are shared)."""

    def __init__(self) -> None:
        import threading

        self.owned: set[Path] = set()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._sample, daemon=True)

    def __enter__(self) -> "_SharedMemoryOfChildren":
        self._thread.start()
        return self

    def __exit__(self, *_exc: object) -> None:
        self._stop.set()
        self._thread.join(5)

    def _sample(self) -> None:
        while not self._stop.wait(0.05):
            children = {str(pid) for pid in _children(os.getpid())}
            locked = set()
            for line in Path("/proc/locks").read_text().splitlines():
                fields = line.split()
                if len(fields) > 5 and fields[4] in children:
                    locked.add(int(fields[5].rsplit(":", 1)[1]))
            for lock in Path("/dev/shm").glob("fastrtps_*_el"):
                try:
                    if lock.stat().st_ino in locked:
                        self.owned.add(lock.with_name(lock.name.removesuffix("_el")))
                except FileNotFoundError:
                    continue

    def left(self) -> list[Path]:
        """Those still on disk whose owner is gone (nobody holds their lock file)."""
        import fcntl

        left = []
        for path in sorted(self.owned):
            try:
                fd = os.open(f"{path}_el", os.O_RDWR)
            except FileNotFoundError:
                if path.exists():
                    left.append(path)  # a segment without its lock file
                continue
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                left.append(path)
            except OSError:
                pass  # held: another process has taken it since
            finally:
                os.close(fd)
        return left


def _children(pid: int) -> list[int]:
    out = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        try:
            out += [int(c) for c in (task / "children").read_text().split()]
        except FileNotFoundError:
            continue  # a thread that just ended
    return out


def _child(pid: int, marker: str) -> int:
    """The child process of ``pid`` whose command line holds ``marker`` (NUL-separated)."""
    return next(c for c in _children(pid) if marker in Path(f"/proc/{c}/cmdline").read_text())


def test_killing_an_agent_process_ends_the_run_with_a_report(domain_id, tmp_path):
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id))
    out = tmp_path / "run"
    launcher = subprocess.Popen(
        [sys.executable, "-m", "swarm_nf_ros.cli", "run", "--scenario", "paper-b-individual",
         "--episodes", "200", "--set", "world.max_steps=400", "--action-timeout", "0.5",
         "--out", str(out), "--quiet", "--bag-root", str(tmp_path / "bags")],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    with _watching(domain_id, launcher) as watch:
        # Two episodes ended: agent_1 has saved its learner after the first.
        assert spin_until(watch.executor, lambda: watch.kinds.count("end") >= 2, 60), \
            "no 2 episodes in 60 s"
        os.kill(_child(launcher.pid, "--index\x001"), signal.SIGKILL)
        stdout, stderr = launcher.communicate(timeout=60)
    assert launcher.returncode == 1
    assert "ERROR: world: agent_1 lost: no action for 3 steps in a row" in stderr
    assert "ERROR: agent_1 failed (killed by SIGKILL)" in stderr
    record = json.loads((out / "run.json").read_text())
    assert record["end"] == "aborted" and len(record["episodes"]) >= 1
    assert record["exit"]["world"] == 1 and record["exit"]["agent_0"] == 0
    # What was learned and recorded before the kill is on disk and readable.
    assert (out / "learners" / "agent_1.npz").is_file()
    bag = Path(record["bag"])
    assert (bag / "metadata.yaml").is_file()
    assert main(["bag", "info", str(bag)]) == 0


@dataclass
class _Watch:
    executor: Any
    kinds: list[str] = field(default_factory=list)
    """The kind of every episode event so far."""
    ticks: int = 0
    """/clock messages received: one per world step."""
    tick_at: float = 0.0
    """time.monotonic() of the latest."""
    step: int = -1
    """The step of the latest /clock (sim time / the default 0.1 s step period)."""
    recorded: int = -1
    """The step of the latest /clock the recorder reported written (/recorder/progress)."""


@contextlib.contextmanager
def _watching(domain_id: int, launcher: subprocess.Popen[str]) -> Iterator[_Watch]:
    """Follow a launched run's episode events; on leaving, tear the watcher down and kill the
    launcher if it is still running."""
    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    node = Node("test_watcher", context=context)
    executor = make_executor(context)
    watch = _Watch(executor)

    def on_event(msg):
        _, event = event_from_msg(msg)
        watch.kinds.append(event.kind.value)

    def on_clock(msg):
        watch.ticks += 1
        watch.tick_at = time.monotonic()
        watch.step = stamp_ns(msg.clock) // 100_000_000

    def on_progress(msg):
        watch.recorded = stamp_ns(msg.clock) // 100_000_000

    node.create_subscription(DiagnosticArray, EPISODE, on_event, EVENT_QOS)
    node.create_subscription(Clock, CLOCK, on_clock, STEP_QOS)
    node.create_subscription(Clock, RECORDER_PROGRESS, on_progress, PROGRESS_QOS)
    executor.add_node(node)
    try:
        yield watch
    finally:
        node.destroy_node()
        executor.shutdown()
        if launcher.poll() is None:
            launcher.kill()
        rclpy.try_shutdown(context=context)


def _launch_recorded(
    domain_id: int, tmp_path: Path, episodes: int, bag_name: str, *extra: str
) -> tuple[subprocess.Popen[str], Path]:
    """``swarm-nf run`` of paper-b-individual (trials capped at 400 steps) as processes,
    recorded into ``tmp_path/bags/<bag_name>``; the launcher and its output folder."""
    out = tmp_path / "run"
    launcher = subprocess.Popen(
        [sys.executable, "-m", "swarm_nf_ros.cli", "run", "--scenario", "paper-b-individual",
         "--episodes", str(episodes), "--set", "world.max_steps=400", "--out", str(out),
         "--quiet", "--bag-root", str(tmp_path / "bags"), "--bag-name", bag_name, *extra],
        env=dict(os.environ, ROS_DOMAIN_ID=str(domain_id)),
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    return launcher, out


def _nodes_after_two_episodes(watch: _Watch, launcher: subprocess.Popen[str]) -> list[int]:
    """The launcher's children once two episodes have ended: recorder, world, two agents."""
    assert spin_until(watch.executor, lambda: watch.kinds.count("end") >= 2, 60)
    children = _children(launcher.pid)
    assert len(children) == 4
    return children


def test_ctrl_c_stops_every_child_and_keeps_the_data(domain_id, tmp_path):
    launcher, out = _launch_recorded(domain_id, tmp_path, 500, "interrupted")
    with _watching(domain_id, launcher) as watch:
        children = _nodes_after_two_episodes(watch, launcher)
        launcher.send_signal(signal.SIGINT)
        try:
            _, stderr = launcher.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            launcher.send_signal(signal.SIGUSR1)  # its stacks, for the failure report
            with contextlib.suppress(subprocess.TimeoutExpired):
                launcher.wait(timeout=1)
            launcher.kill()
            _, stderr = launcher.communicate(timeout=10)
            pytest.fail(f"launcher still running 60 s after SIGINT:\n{stderr[-4000:]}")
    assert launcher.returncode == 130, stderr[-4000:]
    assert "interrupted; every node was stopped" in stderr
    assert not [c for c in children if Path(f"/proc/{c}").exists()]
    assert json.loads((out / "run.json").read_text())["episodes"]
    assert (tmp_path / "bags" / "interrupted" / "metadata.yaml").is_file()
    for i in range(2):
        assert (out / "learners" / f"agent_{i}.npz").is_file()


def _running(pid: int) -> bool:
    """Process ``pid`` exists and is not a zombie (an orphan's new parent may reap it late)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def test_killing_the_launcher_stops_every_child_and_keeps_the_data(domain_id, tmp_path):
    """SIGKILL leaves the launcher no time to stop its children: each node asked Linux for
    SIGTERM when its parent ends (its ``--launcher-pid``), and stops on it as on Ctrl-C."""
    launcher, out = _launch_recorded(domain_id, tmp_path, 500, "orphaned")
    with _watching(domain_id, launcher) as watch:
        children = _nodes_after_two_episodes(watch, launcher)
        killed_wall = time.time()
        launcher.kill()
        launcher.communicate(timeout=10)
        try:
            poll_until(lambda: not any(_running(c) for c in children), 60,
                       "every node to end after the launcher was killed")
        finally:  # none left behind if they did not
            for c in filter(_running, children):
                with contextlib.suppress(ProcessLookupError):
                    os.kill(c, signal.SIGKILL)
    for i in range(2):  # saved on the way out
        assert (out / "learners" / f"agent_{i}.npz").stat().st_mtime >= killed_wall
    assert main(["bag", "info", str(tmp_path / "bags" / "orphaned")]) == 0


_PDEATHSIG_PROBE = """
import argparse, ctypes, sys
from swarm_nf_ros.ros import runtime

def report(factory, argv, label, hard_exit=False):
    signal = ctypes.c_int()
    ctypes.CDLL("libc.so.6").prctl(2, ctypes.byref(signal))  # PR_GET_PDEATHSIG
    print(signal.value)
    return 0

runtime.run_single_node = report
sys.exit(runtime.node_main(argparse.ArgumentParser(), sys.argv, lambda _a: (None, "probe")))
"""


def test_only_a_node_started_by_a_launcher_ends_with_it():
    """``--launcher-pid`` (what swarm-nf run passes) sets the parent-death signal; a node
    started by hand has none and outlives its shell as any program does."""
    def probe(*flags: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run([sys.executable, "-c", _PDEATHSIG_PROBE, *flags],
                              capture_output=True, text=True, timeout=60)

    launched = probe("--launcher-pid", str(os.getpid()))
    assert (launched.returncode, launched.stdout) == (0, f"{int(signal.SIGTERM)}\n"), launched
    by_hand = probe()
    assert (by_hand.returncode, by_hand.stdout) == (0, "0\n"), by_hand


def test_a_node_whose_launcher_has_ended_does_not_start():
    """The launcher died before the node set its parent-death signal: the node's parent is
    another process than the one it was told, so it exits at once."""
    gone = subprocess.run(
        [sys.executable, "-m", "swarm_nf_ros.ros.world_node", "--launcher-pid", "1"],
        capture_output=True, text=True, timeout=60)
    assert gone.returncode == 1, gone
    assert gone.stderr.splitlines() == [
        "ERROR: world: its launcher (pid 1) has ended; not starting"], gone.stderr


@pytest.mark.parametrize(("flags", "error"), [
    (["--bag-name", "../x"], "--bag-name: must be one folder name inside --bag-root (no '/', "
                             "not '.' or '..'), got '../x'"),
    (["--bag-name", "a/b"], "--bag-name: must be one folder name inside --bag-root (no '/', "
                            "not '.' or '..'), got 'a/b'"),
    (["--bag-name", ".."], "--bag-name: must be one folder name inside --bag-root (no '/', "
                           "not '.' or '..'), got '..'"),
    (["--set", "world.width=1000000000", "--set", "world.height=1000000000"],
     "world.width: must be an integer in 2..1000, got 1000000000"),
    (["--set", "world.height=1001"], "world.height: must be an integer in 2..1000, got 1001"),
    (["--set", "world.starts=[" + ",".join(f"[{1 + i % 30},{1 + i // 30}]" for i in range(1001))
      + "]"], "world.starts: 1001 agents; a scenario has at most 1000"),
    (["--action-timeout", "nan"], "--action-timeout: must be a number > 0, got nan"),
    (["--action-timeout", "-1"], "--action-timeout: must be a number > 0, got -1.0"),
    (["--recorder-window", "200"], "--recorder-window: must be 0..99 (below the writers' "
                                   "history of 100 steps), got 200"),
])
def test_run_refuses_input_out_of_bounds_before_any_node_starts(
    flags, error, tmp_path, capsys, monkeypatch
):
    monkeypatch.chdir(tmp_path)
    assert main(["run", "--scenario", "paper-a", "--episodes", "1", "--quiet", "--bag-root",
                 str(tmp_path / "bags"), "--out", str(tmp_path / "out"), *flags]) == 2
    assert capsys.readouterr().err.strip().splitlines() == [f"ERROR: {error}"]
    assert list(tmp_path.iterdir()) == []  # no output folder, no bag: nothing started


def test_the_children_import_the_installed_package_whatever_the_current_folder(
    domain_id, tmp_path, monkeypatch
):
    """Started from a checkout that is not built (here: a package that cannot be imported at
    all), every node imports the installed package, not the one in the current folder."""
    shadow = tmp_path / "checkout" / "swarm_nf_ros"
    shadow.mkdir(parents=True)
    (shadow / "__init__.py").write_text('raise ImportError("the checkout in the current folder")\n')
    monkeypatch.chdir(shadow.parent)
    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain_id))
    out = tmp_path / "out"
    assert main(["run", "--scenario", "paper-a", "--episodes", "2", "--set",
                 "world.max_steps=50", "--quiet", "--no-eval", "--bag-root", str(tmp_path),
                 "--bag-name", "b", "--out", str(out)]) == 0
    record = json.loads((out / "run.json").read_text())
    assert record["exit"] == {"recorder": 0, "world": 0, "agent_0": 0}
    assert len(record["episodes"]) == 2


def test_run_with_bad_input_is_one_line(capsys, monkeypatch, tmp_path):
    assert main(["run", "--scenario", "nope"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "unknown scenario 'nope'" in err[0]
    monkeypatch.setenv("ROS_DOMAIN_ID", "233")
    assert main(["run", "--episodes", "1", "--out", str(tmp_path), "--no-record"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "ROS_DOMAIN_ID: 233 is out of range (0-232" in err[0], err


def _run_with_recorder_stopped(domain_id: int, root: Path) -> tuple[int, str, Path]:
    """A recorded run of 40 trials whose recorder is stopped mid-run for 3 x the writers'
    history, the world not waiting for it; the launcher's exit code, stderr, output folder."""
    launcher, out = _launch_recorded(
        domain_id, root, 40, "behind", "--recorder-window", "0", "--foreground-recorder")
    with _watching(domain_id, launcher) as watch:
        assert spin_until(watch.executor, lambda: watch.kinds.count("end") >= 1, 60)
        history = STEP_QOS.depth
        recorder = _child(launcher.pid, "swarm_nf_ros.ros.recorder")
        # Stopped while the run goes on for three times the steps the writers' history holds
        # (the shared-memory queues hold some more: with a 50-step history a 150-step stop
        # lost nothing, 500-step stops did). A stop during which the run made too few steps
        # (it can pause between episodes) is tried again; on a machine too slow for 300 steps
        # in 0.9 s, the last stop lasts as long as they take.
        for deadline in (0.9, 0.9, 0.9, 30.0):
            ticks = watch.ticks
            os.kill(recorder, signal.SIGSTOP)
            try:
                enough = spin_until(
                    watch.executor, lambda: watch.ticks - ticks >= 3 * history, deadline
                )
            finally:
                os.kill(recorder, signal.SIGCONT)
            if enough:
                break
            resumed_at = time.monotonic()
            spin_until(watch.executor, lambda: time.monotonic() - resumed_at > 1.0, 2)
        assert enough, f"the run made only {watch.ticks - ticks} steps in 30 s"
        _, stderr = launcher.communicate(timeout=120)
    return launcher.returncode, stderr, out


def test_a_recorder_that_falls_behind_reports_what_it_lost(domain_id, tmp_path):
    """With the world not waiting for it (``--recorder-window 0``; at normal priority, so that
    it catches up once resumed), the recorder stopped
    mid-run for far more steps than the writers' history covers: DDS drops what that history no
    longer holds; the recorder counts it per topic, the run fails naming it, and the bag holds
    the rest with the loss in its metadata (tests/ros/test_recorder_cutoff.py stops it for
    longer)."""
    code, stderr, out = _run_with_recorder_stopped(domain_id, tmp_path)
    assert code == 1, stderr[-4000:]
    assert "ERROR: recorder: " in stderr and "message(s) lost (" in stderr, stderr[-4000:]
    record = json.loads((out / "run.json").read_text())
    assert record["end"] == "finished" and len(record["episodes"]) == 40
    bag = tmp_path / "bags" / "behind"
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    lost = json.loads(meta["custom_data"]["swarm_nf.lost_messages"])
    recorded = {t["topic_metadata"]["name"]: t["message_count"]
                for t in meta["topics_with_message_count"]}
    steps = sum(e["steps"] for e in record["episodes"])
    # What was recorded and what DDS reported lost add up to every pose of the run.
    assert lost["/swarm/poses"] > 0
    assert recorded["/swarm/poses"] + lost["/swarm/poses"] == steps + len(record["episodes"])
    log = (out / "logs" / "recorder.log").read_text()
    assert "message(s) lost" in log


def test_a_stalled_recorder_holds_the_world_and_nothing_is_lost(domain_id, tmp_path):
    """The recorder stopped mid-run: the world never runs more than ``recorder_window`` steps
    past what the recorder last reported written, and goes on when the recorder does; the bag
    holds every step."""
    window = 90  # the world's default recorder_window
    launcher, out = _launch_recorded(domain_id, tmp_path, 12, "held")
    with _watching(domain_id, launcher) as watch:
        assert spin_until(watch.executor, lambda: watch.kinds.count("end") >= 1, 60)
        assert spin_until(watch.executor, lambda: watch.recorded >= 0, 10)
        recorder = _child(launcher.pid, "swarm_nf_ros.ros.recorder")
        ticks = watch.ticks
        os.kill(recorder, signal.SIGSTOP)
        try:
            # Stopped: no step for 0.3 s (the world holds; with the shared-memory queue of a
            # stopped reader full, Fast DDS can also stall the writers a while). Under Fast
            # DDS's 1 s shared-memory health check (see the test above).
            stopped = spin_until(
                watch.executor, lambda: time.monotonic() - watch.tick_at > 0.3, 0.85
            )
            during, last_step, recorded = watch.ticks - ticks, watch.step, watch.recorded
        finally:
            os.kill(recorder, signal.SIGCONT)
        _, stderr = launcher.communicate(timeout=120)
    assert stopped, f"the world did not stop: {during} steps while the recorder was stopped"
    # +1: an episode's start takes a step of sim time of its own.
    assert last_step <= recorded + window + 1, (last_step, recorded, during)
    assert launcher.returncode == 0, stderr[-4000:]
    _assert_every_step_recorded(tmp_path / "bags" / "held")


def test_replayed_and_forged_events_leave_run_json_as_an_unattacked_run(
    domain_id, tmp_path, monkeypatch
):
    """run.json is the world's own record (its events file), not what arrives on
    /swarm/episode: a node that replays every event there five times and forges ``finished``
    ones, tolerated (``--allow-foreign-publishers``), leaves the episodes and the end of an
    unattacked run with the same seed; the recorder still ends by itself."""
    from tests.ros.test_guard import EventForger, _wait_until_seen

    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain_id))
    common = ["run", "--scenario", "paper-b-swarm", "--episodes", "4", "--seed", "3", "--set",
              "world.max_steps=150", "--quiet", "--no-eval", "--in-process"]
    assert main([*common, "--no-record", "--out", str(tmp_path / "plain")]) == 0
    forger = EventForger(domain_id, "finished", 4, replay=True)
    try:
        _wait_until_seen(domain_id, "forger")
        code = main([*common, "--allow-foreign-publishers", "--bag-root", str(tmp_path),
                     "--bag-name", "b", "--out", str(tmp_path / "attacked")])
    finally:
        forger.close()
    plain = json.loads((tmp_path / "plain" / "run.json").read_text())
    attacked = json.loads((tmp_path / "attacked" / "run.json").read_text())
    assert code == 0, attacked
    assert forger.sent > 100, forger.sent
    assert attacked["episodes"] == plain["episodes"] and len(plain["episodes"]) == 4
    assert (attacked["end"], attacked["error"]) == (plain["end"], plain["error"]) == (
        "finished", None)
    assert attacked["exit"] == {"world": 0, "agent_0": 0, "agent_1": 0, "recorder": 0}
    assert "/swarm/episode: foreign publisher: node 'forger' in namespace '/' (only /world " \
           "may publish there)" in attacked["foreign_publishers"]


def test_forged_finished_events_after_the_world_aborted_leave_run_json_aborted(
    domain_id, tmp_path
):
    """A node that forges ``finished`` events mid-run, and goes on after the end: the world
    stops the run naming it; run.json says what the world says (aborted, its error, the
    episodes it ran); the recorder closes its bag by itself (exit 0) and names the forger."""
    from tests.ros.test_guard import EventForger
    from swarm_nf_ros.scenarios import resolve
    from swarm_nf_ros.train import make_run, run_episode

    launcher, out = _launch_recorded(domain_id, tmp_path, 200, "forged", "--no-eval")
    with _watching(domain_id, launcher) as watch:
        assert spin_until(watch.executor, lambda: watch.kinds.count("end") >= 1, 90)
        forger = EventForger(domain_id, "finished", 200)
        try:
            _, stderr = launcher.communicate(timeout=120)
        finally:
            forger.close()
    record = json.loads((out / "run.json").read_text())
    assert launcher.returncode == 1, stderr[-3000:]
    assert "recorder failed" not in stderr, stderr[-3000:]
    why = ("/swarm/episode: foreign publisher: node 'forger' in namespace '/' (only /world may "
           "publish there)")
    assert record["end"] == "aborted" and record["error"].startswith(why), record
    assert record["exit"]["recorder"] == 0 and record["exit"]["world"] == 1, record["exit"]
    s = resolve("paper-b-individual", None, ["world.max_steps=400"])
    env, learners = make_run(s, s.experiment.seed)
    steps = [e["steps"] for e in record["episodes"]]
    assert steps == [run_episode(env, learners).steps for _ in steps] and len(steps) >= 1
    meta = yaml.safe_load((tmp_path / "bags" / "forged" / "metadata.yaml").read_text())
    custom = meta["rosbag2_bagfile_information"]["custom_data"]
    assert why in json.loads(custom["swarm_nf.foreign_publishers"])
