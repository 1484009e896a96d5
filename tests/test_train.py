import json
import math

import numpy as np
import pytest

from swarm_nf_ros.scenarios import resolve
from swarm_nf_ros.train import train

SHORT = ["experiment.runs=2", "experiment.episodes=12", "world.max_steps=3000"]


def _strip_timing(runs):
    return [{k: v for k, v in r.items() if k != "wall_s"} for r in runs]


def test_same_seed_same_runs_whatever_the_workers():
    scenario = resolve("paper-b-swarm", None, SHORT)
    one = train(scenario, workers=1)
    two = train(scenario, workers=2)
    assert _strip_timing(one["runs"]) == _strip_timing(two["runs"])
    assert [r["seed"] for r in one["runs"]] == [0, 1]


def test_run_r_depends_on_its_seed_only():
    both = train(resolve("paper-a", None, [*SHORT, "experiment.seed=5"]), workers=1)
    alone = train(resolve("paper-a", None, [*SHORT, "experiment.seed=6", "experiment.runs=1"]))
    assert _strip_timing(both["runs"])[1] == _strip_timing(alone["runs"])[0]
    assert both["runs"][0]["episode_steps"] != both["runs"][1]["episode_steps"]


def test_results_fields():
    res = train(resolve("paper-b-individual", None, SHORT), workers=1)
    assert res["scenario"] == "paper-b-individual"
    for run in res["runs"]:
        assert len(run["episode_steps"]) == 12 and all(isinstance(s, int) for s in run["episode_steps"])
        assert run["capped"] == sum(s >= 3000 for s in run["episode_steps"])
        assert len(run["greedy_steps"]) == 2
        for fuzzy in run["fuzzy"]:
            assert fuzzy["rules"] == fuzzy["mfs"][0] * fuzzy["mfs"][1]
        assert run["routes"].keys() == {"1", "12"}
    summary = res["summary"]
    assert len(summary["mean_episode_steps"]) == 12
    assert summary["shortest_steps"] == [57, 58]


def test_the_printed_eq5_denominator_runs():
    res = train(resolve("paper-a", None, [*SHORT, "learner.actor_normalization=weights"]))
    assert len(res["runs"][0]["episode_steps"]) == 12


def test_paper_d_trains_paper_b_swarm_then_learns_on_from_the_new_starts(tmp_path):
    default = resolve("paper-d", None, [])
    assert default.experiment.learning and default.experiment.episodes == 2000
    scenario = resolve(
        "paper-d", None,
        ["experiment.runs=1", "experiment.episodes=2", "experiment.pretrain_episodes=10",
         "world.max_steps=2000"],
    )
    train(scenario, tmp_path, workers=1)
    from swarm_nf_ros.core.actor_critic import FuzzyActorCritic

    before = FuzzyActorCritic.load(tmp_path / "pretrain" / "learners" / "run_0" / "agent_0.npz")
    after = FuzzyActorCritic.load(tmp_path / "learners" / "run_0" / "agent_0.npz")
    assert not np.array_equal(after.v[: len(before.v)], before.v)  # it learned from (1,22)


def test_paper_d_with_learning_off_evaluates_the_saved_learners(tmp_path):
    scenario = resolve(
        "paper-d", None,
        ["experiment.runs=1", "experiment.episodes=2", "experiment.pretrain_episodes=10",
         "world.max_steps=2000", "experiment.learning=false"],
    )
    res = train(scenario, tmp_path, workers=1)
    run = res["runs"][0]
    assert run["pretrain"]["scenario"] == "paper-b-swarm"
    assert len(run["pretrain"]["episode_steps"]) == 10
    assert (tmp_path / "pretrain" / "learners" / "run_0" / "agent_1.npz").is_file()
    assert run["routes"]["1"][0][0] == [1.0, 22.0] or run["routes"]["1"][0][0] == (1.0, 22.0)
    # Evaluation does not learn: the learners saved after it equal the pretrained ones.
    from swarm_nf_ros.core.actor_critic import FuzzyActorCritic

    before = FuzzyActorCritic.load(tmp_path / "pretrain" / "learners" / "run_0" / "agent_0.npz")
    after = FuzzyActorCritic.load(tmp_path / "learners" / "run_0" / "agent_0.npz")
    assert np.array_equal(after.v[: len(before.v)], before.v)
    json.dumps(res)  # results are plain JSON


def test_init_from_saved_learners(tmp_path):
    first = tmp_path / "first"
    train(resolve("paper-a", None, SHORT), first, workers=1)
    resumed = resolve(
        "paper-a", None, [*SHORT, f"experiment.init_from={first / 'learners'}"]
    )
    res = train(resumed, workers=1)
    fresh = train(resolve("paper-a", None, SHORT), workers=1)
    # Starting from trained learners, the first episodes are far shorter than from scratch.
    assert res["runs"][0]["episode_steps"][0] < fresh["runs"][0]["episode_steps"][0]


def test_missing_init_from_is_a_clear_error(tmp_path):
    from swarm_nf_ros.errors import CheckpointError

    scenario = resolve("paper-a", None, [*SHORT, f"experiment.init_from={tmp_path}"])
    with pytest.raises(CheckpointError, match="no such learner file"):
        train(scenario, workers=1)


def test_workers_end_when_the_trainer_is_killed(tmp_path):
    """SIGTERM to `swarm-nf train` (not to its process group) must not leave the pool's workers
    computing on as orphans."""
    import signal
    import subprocess
    import sys
    import threading
    import time
    from pathlib import Path

    def children(pid):
        try:
            return [int(c) for t in Path(f"/proc/{pid}/task").iterdir()
                    for c in (t / "children").read_text().split()]
        except FileNotFoundError:
            return []

    trainer = subprocess.Popen(
        [sys.executable, "-m", "swarm_nf_ros.cli", "train", "--scenario", "paper-a", "--runs", "2",
         "--episodes", "2000", "--workers", "2", "--quiet", "--no-plots", "--out", str(tmp_path)],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )
    def wait_until(predicate, timeout_s):
        deadline = time.monotonic() + timeout_s
        tick = threading.Event()
        while not predicate() and time.monotonic() < deadline:
            tick.wait(0.1)
        return predicate()

    def pool_workers():
        return [w for c in children(trainer.pid) for w in children(c)]

    assert wait_until(lambda: len(pool_workers()) >= 2, 60), "the pool's workers never started"
    workers = pool_workers()
    trainer.send_signal(signal.SIGTERM)
    trainer.wait(timeout=30)

    def gone(pid):
        try:  # not our children: a worker that ended may linger as a zombie of the forkserver
            return "State:\tZ" in Path(f"/proc/{pid}/status").read_text()
        except FileNotFoundError:
            return True

    wait_until(lambda: all(gone(w) for w in workers), 15)
    alive = [w for w in workers if not gone(w)]
    assert not alive, f"workers {alive} outlived the trainer"
    assert not (tmp_path / "results.json").exists()


def _band_from_routes(routes, lo=1.5, hi=3.0):
    """Per step with two or more agents travelling: each travelling agent in band or not."""
    steps = []
    for t in range(1, max(len(r) for r in routes)):
        active = [i for i, r in enumerate(routes) if len(r) - 1 >= t]
        if len(active) < 2:
            continue
        steps.append([
            lo <= min(math.dist(routes[i][t], routes[j][t]) for j in active if j != i) <= hi
            for i in active
        ])
    return steps


def test_greedy_meeting_and_per_agent_band_agree_with_the_route():
    res = train(resolve("paper-c3", None, SHORT), workers=1)
    for run in res["runs"]:
        steps = _band_from_routes(run["greedy_route"])
        every = [all(s) for s in steps]
        assert run["greedy_in_band"] == pytest.approx(sum(every) / len(every))
        first = every.index(True) if True in every else None
        if first is None:
            assert run["greedy_meet_step"] is None
            assert run["greedy_in_band_after_meeting"] is None
        else:
            assert run["greedy_meet_step"] == first + 1  # steps count from 1
            rest = every[first:]
            assert run["greedy_in_band_after_meeting"] == pytest.approx(sum(rest) / len(rest))
        agents = [x for s in steps for x in s]
        assert run["greedy_agent_in_band"] == pytest.approx(sum(agents) / len(agents))
    summary = res["summary"]
    met = [r["greedy_meet_step"] for r in res["runs"] if r["greedy_meet_step"] is not None]
    assert summary["runs_greedy_never_met"] == len(res["runs"]) - len(met)
