import json
import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

from swarm_nf_ros.cli import main
from swarm_nf_ros.results import read_results

from .conftest import ROOT, SWARM_NF, cells_done, run_records, sweep, wait_for, write_spec

TWO_BY_TWO = """
scenarios: [paper-a]
variants:
  base: ["world.max_steps=300"]
  fast-critic: ["world.max_steps=300", "learner.beta_v=0.5"]
control: base
seeds: [3, 4]
episodes: 20
"""


@pytest.fixture(scope="module")
def two_by_two(tmp_path_factory):
    """The 2 variants x 2 seeds sweep on the local engine, once for this module's tests."""
    tmp = tmp_path_factory.mktemp("two-by-two")
    spec = write_spec(tmp / "two.yaml", TWO_BY_TWO)
    assert main(["sweep", str(spec), "--out", str(tmp / "out"), "--workers", "2",
                 "--quiet"]) == 0
    return tmp / "out"


def _train(out: Path, variant: str, seed: int, runs: int) -> Path:
    sets = ["--set", "world.max_steps=300"]
    if variant == "fast-critic":
        sets += ["--set", "learner.beta_v=0.5"]
    assert main(["train", "--scenario", "paper-a", *sets, "--runs", str(runs), "--seed",
                 str(seed), "--episodes", "20", "--out", str(out), "--no-plots",
                 "--quiet"]) == 0
    return out / "results.json"


def test_cells_are_bit_identical_to_swarm_nf_train_runs_of_the_same_settings(two_by_two,
                                                                             tmp_path):
    cells = run_records(two_by_two)
    assert sorted(cells) == [("base", 3), ("base", 4), ("fast-critic", 3), ("fast-critic", 4)]
    for (variant, seed), run in cells.items():
        (trained,) = read_results(_train(tmp_path / f"{variant}-{seed}", variant, seed, 1))["runs"]
        trained.pop("wall_s")
        assert run == trained, (variant, seed)
    assert cells[("base", 3)] != cells[("fast-critic", 3)]
    assert cells[("base", 3)]["routes"] != cells[("base", 4)]["routes"]


def test_the_reports_criteria_table_is_report32s_from_train_runs_of_the_same_cells(
        two_by_two, tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(ROOT / "research"))
    import report32

    root = tmp_path / "train"
    for variant in ("base", "fast-critic"):
        _train(root / "seeds-3" / variant, variant, 3, 2)
    theirs = report32.criteria_table(report32.blocks(root), ["base", "fast-critic"], 2)
    assert main(["sweep", "report", str(two_by_two)]) == 0
    report = (two_by_two / "report.md").read_text()
    ours = report.split("### Criteria\n\n", 1)[1].split("\n\n", 1)[0]
    assert ours.splitlines()[2:] == theirs.splitlines()[2:]  # every row; the headers differ
    assert len(ours.splitlines()) == 4  # 2 variants x 1 block of seeds 3-4 each


RESUME = """
scenarios: [paper-a]
variants:
  base: ["world.max_steps=1000"]
  slow-actor: ["world.max_steps=1000", "learner.beta_w=0.1"]
control: base
seeds: {from: 0, count: 6}
episodes: 600
"""


def _children(pid: int) -> list[int]:
    """Every thread's children (Dask starts its processes from its event loop's thread)."""
    found = []
    for task in Path(f"/proc/{pid}/task").glob("*"):
        try:
            found += [int(p) for p in (task / "children").read_text().split()]
        except OSError:
            pass
    return found


def _workers(driver: int) -> list[int]:
    """The local cluster's worker processes: the children of the driver's forkserver."""
    out = []
    for child in _children(driver):
        cmdline = Path(f"/proc/{child}/cmdline").read_bytes()
        if b"forkserver" in cmdline:
            out += _children(child)
    return out


def _snapshot(out: Path) -> dict[str, tuple[int, bytes]]:
    return {p.name: (p.stat().st_mtime_ns, p.read_bytes()) for p in cells_done(out)}


def test_a_sweep_interrupted_midway_resumes_with_only_the_missing_cells(tmp_path, clean_env):
    spec = write_spec(tmp_path / "resume.yaml", RESUME)
    out = tmp_path / "out"
    log = (tmp_path / "first.log").open("w")
    driver = subprocess.Popen([*SWARM_NF, "sweep", str(spec), "--out", str(out), "--workers",
                               "2"], cwd=tmp_path, stdout=log, stderr=subprocess.STDOUT,
                              env=clean_env, start_new_session=True)
    try:
        wait_for(lambda: len(cells_done(out)) >= 1, 120, "first cell", driver)
        workers = wait_for(lambda: _workers(driver.pid), 30, "worker processes", driver)
        assert len(workers) == 2
        os.kill(workers[0], signal.SIGKILL)  # a worker dies mid-cell
        before_kill = len(cells_done(out))
        wait_for(lambda: len(cells_done(out)) >= before_kill + 1, 120,
                 "a cell after the worker was killed", driver)
        os.killpg(driver.pid, signal.SIGINT)  # as Ctrl-C does: the driver and its workers
        assert driver.wait(timeout=60) == 130
    finally:
        if driver.poll() is None:
            driver.kill()
            driver.wait()
        log.close()
    first = (tmp_path / "first.log").read_text()
    assert "interrupted" in first and "Traceback" not in first, first
    done = _snapshot(out)
    assert 2 <= len(done) < 12, first
    manifest = json.loads((out / "specs" / "resume.json").read_text())
    assert sum(c["state"] == "done" for c in manifest["cells"]) == len(done)
    assert not any(c["state"] == "failed" for c in manifest["cells"])

    again = sweep(str(spec), "--out", str(out), "--workers", "2", "--quiet", cwd=tmp_path,
                  env=clean_env)
    assert again.returncode == 0, again.stderr
    assert f"12 cells, {len(done)} done before, {12 - len(done)} to run" in again.stdout
    assert f"{12 - len(done)} cell(s) run, 0 failed; 12 of 12 done" in again.stdout
    after = _snapshot(out)
    assert len(after) == 12
    assert all(after[name] == done[name] for name in done)  # the done cells were not run again

    whole = tmp_path / "whole"
    uninterrupted = sweep(str(spec), "--out", str(whole), "--workers", "2", "--quiet",
                          cwd=tmp_path, env=clean_env)
    assert uninterrupted.returncode == 0, uninterrupted.stderr
    assert run_records(out) == run_records(whole)
    for folder in (out, whole):
        assert main(["sweep", "report", str(folder)]) == 0
    assert (out / "report.md").read_text() == (whole / "report.md").read_text()
    figures = sorted(p.name for p in (whole / "figures").iterdir())
    assert figures and figures == sorted(p.name for p in (out / "figures").iterdir())
    for name in figures:
        assert (out / "figures" / name).read_bytes() == (whole / "figures" / name).read_bytes()


def test_a_changed_spec_entry_runs_only_its_cells_again_and_the_report_says_why(tmp_path,
                                                                                capsys):
    spec = write_spec(tmp_path / "two.yaml", TWO_BY_TWO)
    out = tmp_path / "out"
    assert main(["sweep", str(spec), "--out", str(out), "--workers", "2", "--quiet"]) == 0
    first = run_records(out)
    spec.write_text(TWO_BY_TWO.replace("learner.beta_v=0.5", "learner.beta_v=0.6"))
    capsys.readouterr()
    assert main(["sweep", str(spec), "--out", str(out), "--workers", "2", "--quiet"]) == 0
    said = capsys.readouterr().out
    assert "4 cells, 2 done before, 2 to run (2 because their SPEC entry or the code changed)" \
        in said
    second = run_records(out)
    assert second[("base", 3)] == first[("base", 3)]
    assert second[("fast-critic", 3)] != first[("fast-critic", 3)]
    assert main(["sweep", "report", str(out)]) == 0
    report = (out / "report.md").read_text()
    for seed in (3, 4):
        assert (f"- fast-critic seed {seed}: run again, configuration changed: "
                f"learner.beta_v 0.5 -> 0.6") in report
    assert "base seed 3: run again" not in report


def test_a_cell_whose_worker_always_dies_fails_after_two_retries_and_the_rest_go_on(
        tmp_path, monkeypatch, capsys):
    from swarm_nf_ros.sweep import engine

    attempts = tmp_path / "attempts"
    real = engine._task

    def dies_on_seed_4(config, expected):  # travels by value: a local function
        import os

        if config["experiment"]["seed"] == 4:
            with open(attempts, "a") as fh:
                fh.write("x")
            os._exit(1)
        return real(config, expected)

    monkeypatch.setattr(engine, "_task", dies_on_seed_4)
    spec = write_spec(tmp_path / "two.yaml", TWO_BY_TWO)
    out = tmp_path / "out"
    assert main(["sweep", str(spec), "--out", str(out), "--workers", "2", "--quiet"]) == 1
    said = capsys.readouterr().out
    assert attempts.read_text() == "xxxxxx"  # 3 tries of each of the two cells
    assert "failed: base seed 4: its worker died 3 times" in said
    assert "failed: fast-critic seed 4: its worker died 3 times" in said
    assert "2 cell(s) run, 2 failed; 2 of 4 done" in said
    manifest = json.loads((out / "specs" / "two.json").read_text())
    assert [c["state"] for c in manifest["cells"]] == ["done", "failed", "done", "failed"]
    assert main(["sweep", "report", str(out)]) == 0
    report = (out / "report.md").read_text()
    assert "- base seed 4: failed (its worker died 3 times)" in report
    assert "| base | 3-3 | 1 of 1 |" in report
