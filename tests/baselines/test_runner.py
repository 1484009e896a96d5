import json

import pytest

from swarm_nf_ros.cli import main
from swarm_nf_ros.config import BaselineConfig
from swarm_nf_ros.errors import ConfigError
from swarm_nf_ros.results import read_results
from swarm_nf_ros.scenarios import resolve
from swarm_nf_ros.train import train

SHORT = ["experiment.runs=2", "experiment.episodes=8", "world.max_steps=1500"]
SMALL = ["world.width=6", "world.height=5", "world.starts=[[1, 1]]",
         "world.goals=[{x: [6, 6], y: [5, 5]}]", "world.max_steps=500"]


def _strip_timing(runs):
    return [{k: v for k, v in r.items() if k != "wall_s"} for r in runs]


@pytest.mark.parametrize("algorithm", ["qlearning", "sarsa"])
def test_same_seed_same_baseline_runs_whatever_the_workers(algorithm):
    scenario = resolve("paper-b-swarm", None, SHORT)
    baseline = BaselineConfig(algorithm, alpha=0.5)
    one = train(scenario, workers=1, baseline=baseline)
    two = train(scenario, workers=2, baseline=baseline)
    assert _strip_timing(one["runs"]) == _strip_timing(two["runs"])
    assert one["runs"][0]["routes"] != one["runs"][1]["routes"]  # seeds 0 and 1
    assert one["learner"] == algorithm and one["baseline"]["alpha"] == 0.5


def test_baseline_results_have_the_fuzzy_learners_fields():
    res = train(resolve("paper-b-individual", None, SHORT), workers=1,
                baseline=BaselineConfig("sarsa", alpha=0.3))
    fuzzy = train(resolve("paper-b-individual", None, SHORT), workers=1)
    assert fuzzy["learner"] == "fuzzy" and "baseline" not in fuzzy
    assert res["runs"][0].keys() == fuzzy["runs"][0].keys()
    assert res["summary"].keys() == fuzzy["summary"].keys()
    for run in res["runs"]:
        assert run["fuzzy"] == [] and run["growth"] == [[], []]
        assert run["routes"].keys() == {"1", "8"} and len(run["greedy_steps"]) == 2
        assert run["capped"] == sum(s >= 1500 for s in run["episode_steps"])
        steps = sum(run["episode_steps"])
        assert steps <= run["agent_steps"] <= 2 * steps
    assert res["summary"]["agent_steps_per_s"] > 0
    assert res["summary"]["shortest_steps"] == [57, 58]


@pytest.mark.parametrize("algorithm", ["qlearning", "sarsa"])
def test_a_baseline_learns_the_shortest_route_on_a_small_grid(algorithm):
    res = train(resolve("paper-a", None, [*SMALL, "experiment.runs=1", "experiment.episodes=150"]),
                baseline=BaselineConfig(algorithm, alpha=0.5, q_init=0.0))
    run = res["runs"][0]
    assert run["greedy_steps"] == [9]  # (1, 1) to (6, 5): 5 + 4 moves
    assert sum(run["episode_steps"][-20:]) < sum(run["episode_steps"][:20])


@pytest.mark.parametrize(
    ("name", "overrides", "message"),
    [("paper-I-swarm", [], "need world.space: grid"),
     ("paper-b-swarm", ["learner.inputs=position+neighbour"], "need learner.inputs: position"),
     ("paper-d", [], "starts from fresh tables")],
)
def test_what_a_tabular_baseline_cannot_run_is_a_config_error(name, overrides, message):
    with pytest.raises(ConfigError, match=message):
        train(resolve(name, None, overrides), baseline=BaselineConfig("qlearning"))


def test_cli_trains_a_baseline_and_compare_draws_it_beside_the_fuzzy_learner(tmp_path, capsys):
    common = ["--scenario", "paper-b-swarm", "--runs", "2", "--episodes", "6",
              "--set", "world.max_steps=1000", "--quiet"]
    assert main(["train", *common, "--learner", "sarsa", "--alpha", "0.3",
                 "--trace-decay", "0.7", "--out", str(tmp_path / "sarsa")]) == 0
    assert "sarsa (alpha 0.3, lambda 0.7, Q init 100.0)" in capsys.readouterr().out
    data = json.loads((tmp_path / "sarsa" / "results.json").read_text())
    assert data["learner"] == "sarsa"
    assert data["baseline"] == {"algorithm": "sarsa", "alpha": 0.3, "trace_decay": 0.7,
                                "q_init": None}
    assert (tmp_path / "sarsa" / "learning_curve.png").is_file()
    assert not (tmp_path / "sarsa" / "fuzzy_growth.png").exists()
    assert main(["train", *common, "--no-plots", "--out", str(tmp_path / "fuzzy")]) == 0
    read_results(tmp_path / "fuzzy" / "results.json")
    capsys.readouterr()
    assert main(["compare", str(tmp_path / "fuzzy" / "results.json"),
                 str(tmp_path / "sarsa" / "results.json"), "--label", "fuzzy", "--label",
                 "sarsa", "--out", str(tmp_path / "curves.png")]) == 0
    assert (tmp_path / "curves.png").read_bytes()[:4] == b"\x89PNG"
    out = capsys.readouterr().out
    assert "fuzzy: trials to converge" in out and "sarsa: trials to converge" in out


@pytest.mark.parametrize(
    ("argv", "message"),
    [(["--alpha", "0.3"], "--alpha: only for --learner qlearning or sarsa"),
     (["--learner", "qlearning", "--alpha", "0"], "--alpha: must be a number in (0, 1]"),
     (["--learner", "sarsa", "--trace-decay", "2"], "--trace-decay: must be a number in [0, 1]"),
     (["--learner", "sarsa", "--scenario", "paper-II-swarm"], "need world.space: grid")],
)
def test_bad_baseline_options_are_one_error_line(argv, message, tmp_path, capsys):
    assert main(["train", *argv, "--out", str(tmp_path / "x"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("ERROR: ") and message in err[0]
    assert not (tmp_path / "x").exists()
