import json

import pytest

from swarm_nf_ros.cli import main


def test_train_end_to_end_writes_results_and_pictures(tmp_path, capsys):
    out = tmp_path / "run"
    code = main([
        "train", "--scenario", "paper-b-swarm", "--runs", "2", "--episodes", "6",
        "--seed", "3", "--set", "world.max_steps=2000", "--out", str(out), "--quiet",
    ])
    assert code == 0
    results = json.loads((out / "results.json").read_text())
    assert results["scenario"] == "paper-b-swarm"
    assert [r["seed"] for r in results["runs"]] == [3, 4]
    for name in ("learning_curve.png", "routes_ep1.png", "routes_ep6.png",
                 "routes_greedy.png", "fuzzy_growth.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (out / "learners" / "run_1" / "agent_1.npz").is_file()
    assert "greedy last arrival" in capsys.readouterr().out


def test_train_refuses_to_overwrite(tmp_path, capsys):
    (tmp_path / "results.json").write_text("{}")
    assert main(["train", "--scenario", "paper-a", "--out", str(tmp_path), "--quiet"]) == 2
    assert "exists already" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["train", "--scenario", "nope"], "unknown scenario 'nope'"),
        (["train", "--set", "learner.gamma=7"], "learner.gamma: must be in [0, 1]"),
        (["train", "--episodes", "0"], "experiment.episodes: must be >= 1"),
        (["train", "--config", "/nonexistent/x.yaml"], "cannot read"),
    ],
)
def test_bad_input_is_one_error_line_and_exit_2(argv, message, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("ERROR: ") and message in err[0]




def test_output_that_is_a_file(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert main(["train", "--scenario", "paper-a", "--out", str(blocker / "x"), "--quiet"]) == 2
    assert "not writable" in capsys.readouterr().err


def test_scenarios_lists_every_preset(capsys):
    assert main(["scenarios"]) == 0
    out = capsys.readouterr().out
    for name in ("paper-a", "paper-b-individual", "paper-b-swarm", "paper-c3", "paper-c4", "paper-d"):
        assert name in out


def test_help_exits_0(capsys):
    assert main(["train", "--help"]) == 0
    assert "--scenario" in capsys.readouterr().out


def test_unknown_option_exits_2(capsys):
    assert main(["train", "--bogus"]) == 2


def _results(path, scenario, curves):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({
        "scenario": scenario, "runs": [{"episode_steps": c} for c in curves],
    }))
    return str(path)


def test_compare_draws_two_results_in_one_png(tmp_path, capsys, monkeypatch):
    import swarm_nf_ros.plots as plots

    seen = {}
    real = plots.plot_learning_curve

    def spy(curves, path, title):
        seen.update(curves=curves, title=title)
        return real(curves, path, title)

    monkeypatch.setattr(plots, "plot_learning_curve", spy)
    a = _results(tmp_path / "a" / "results.json", "paper-b-individual", [[900, 120, 60], [800, 90, 61]])
    b = _results(tmp_path / "b" / "results.json", "paper-b-swarm", [[700, 80, 59]])
    out = tmp_path / "fig.png"
    assert main(["compare", a, b, "--out", str(out), "--title", "Fig. 7"]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert seen["curves"] == {
        "paper-b-individual": [[900, 120, 60], [800, 90, 61]], "paper-b-swarm": [[700, 80, 59]],
    }
    assert seen["title"] == "Fig. 7" and "wrote" in capsys.readouterr().out
    assert main(["compare", a, b, "--out", str(out), "--window", "2", "--threshold", "85"]) == 0
    printed = capsys.readouterr().out
    # 2-trial means, ending at trials 2 and 3: a [510, 90] and [445, 75.5]; b [390, 69.5].
    assert "paper-b-individual: trials to converge per run [- 3], median 3.5" in printed
    assert "paper-b-swarm: trials to converge per run [3], median 3" in printed
    assert "permutation p" in printed


def test_compare_labels_and_bad_input(tmp_path, capsys):
    a = _results(tmp_path / "a.json", "x", [[5, 4]])
    out = str(tmp_path / "f.png")
    assert main(["compare", a, a, "--out", out, "--label", "one"]) == 2
    assert "--label: give one per results file" in capsys.readouterr().err
    (tmp_path / "bad.json").write_text("{")
    assert main(["compare", str(tmp_path / "bad.json"), "--out", out]) == 2
    assert "not a results.json" in capsys.readouterr().err
    assert main(["compare", str(tmp_path / "none.json"), "--out", out]) == 2
    assert "cannot read" in capsys.readouterr().err
    assert main(["compare", a, "--out", str(tmp_path / "no" / "f.png")]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert main(["compare", a, "--out", out, "--routes", out, "--run", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--run 1: " in err[0] and "holds runs 0-0" in err[0], err


def test_arena_draws_the_maze_and_names_its_shortest_routes(tmp_path, capsys):
    out = tmp_path / "maze.png"
    assert main(["arena", "--scenario", "paper-II-swarm", "--out", str(out)]) == 0
    assert out.stat().st_size > 10_000
    assert "3 obstacle(s)" in capsys.readouterr().out


def test_arena_with_a_bad_file_is_one_line_and_exit_2(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("scenario: paper-II-swarm\nworld: {obstacles: [{x: [0, 3], y: [0, 3]}]}\n")
    assert main(["arena", "--config", str(bad), "--out", str(tmp_path / "a.png")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "starts[0]: lies in obstacles[0]" in err[0]


def test_continuous_training_end_to_end_with_routes_side_by_side(tmp_path, capsys):
    outs = []
    for name in ("paper-II-individual", "paper-II-swarm"):
        out = tmp_path / name
        assert main(["train", "--scenario", name, "--runs", "1", "--episodes", "3", "--quiet",
                     "--set", "world.max_steps=60", "--out", str(out)]) == 0
        data = json.loads((out / "results.json").read_text())
        route = data["runs"][0]["greedy_route"]
        assert len(route) == 2 and all(len(p) == 2 for p in route[0])
        # Real-valued positions, every move 1.0 long or a crash (0).
        (x0, y0), (x1, y1) = route[0][0], route[0][1]
        assert round(((x1 - x0) ** 2 + (y1 - y0) ** 2) ** 0.5, 9) in (0.0, 1.0)
        assert data["summary"]["shortest_steps"] == [85, 85]
        outs.append(str(out / "results.json"))
    fig, routes = tmp_path / "fig15.png", tmp_path / "fig14.png"
    assert main(["compare", *outs, "--out", str(fig), "--routes", str(routes)]) == 0
    assert routes.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "trials to converge per run" in capsys.readouterr().out
