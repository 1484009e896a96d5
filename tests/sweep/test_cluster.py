"""A real multi-process Dask cluster on this host, started with Dask's own commands as
docs/sweeps.md gives them: a scheduler and two workers on localhost ports, plus a third worker
whose swarm_nf_ros differs (a copy with one edited source), which the sweep must refuse."""

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
from pathlib import Path

import pytest

from .conftest import ROOT, run_records, sweep, wait_for, write_spec

distributed = pytest.importorskip("distributed")

DASK = str(Path(sys.executable).with_name("dask"))
SPEC = """
scenarios: [paper-a]
variants:
  base: ["world.max_steps=300"]
  fast-critic: ["world.max_steps=300", "learner.beta_v=0.5"]
control: base
seeds: [0, 1, 2]
episodes: 40
"""


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _other_version(tmp_path: Path) -> Path:
    """A copy of the package with one source changed: another code version."""
    copy = tmp_path / "other" / "swarm_nf_ros"
    shutil.copytree(ROOT / "swarm_nf_ros", copy,
                    ignore=shutil.ignore_patterns("__pycache__", "*.c"))
    with (copy / "stats.py").open("a") as fh:
        fh.write("\n# another version of the package\n")
    return copy.parent


@pytest.fixture
def cluster(tmp_path, clean_env):
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    procs: list[subprocess.Popen] = []
    logs = tmp_path / "logs"
    logs.mkdir()

    def start(name: str, argv: list[str], env: dict) -> None:
        log = (logs / f"{name}.log").open("w")
        procs.append(subprocess.Popen(argv, cwd=tmp_path, stdout=log, stderr=subprocess.STDOUT,
                                      env=env, start_new_session=True))

    try:
        start("scheduler", [DASK, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                            "--no-dashboard"], clean_env)
        for name in ("worker-a", "worker-b"):
            start(name, [DASK, "worker", address, "--nthreads", "1", "--host", "127.0.0.1",
                         "--no-dashboard", "--name", name], clean_env)
        other = dict(clean_env, PYTHONPATH=str(_other_version(tmp_path)))
        start("worker-other", [DASK, "worker", address, "--nthreads", "1", "--host",
                               "127.0.0.1", "--no-dashboard", "--name", "worker-other"], other)
        with distributed.Client(address, timeout=60) as client:
            wait_for(lambda: len(client.scheduler_info()["workers"]) == 3, 120,
                     "three workers at the scheduler")
            names = {w["name"]: a for a, w in client.scheduler_info()["workers"].items()}
        yield address, names
    finally:
        for proc in reversed(procs):
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGTERM)
        for proc in procs:
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()


def test_cells_run_on_both_workers_of_a_cluster_and_equal_the_local_engines(
        tmp_path, cluster, clean_env):
    address, names = cluster
    spec = write_spec(tmp_path / "spread.yaml", SPEC)
    out = tmp_path / "on-cluster"
    result = sweep(str(spec), "--out", str(out), "--address", address, "--quiet",
                   cwd=tmp_path, env=clean_env)
    assert result.returncode == 0, result.stdout + result.stderr
    refusals = [line for line in result.stdout.splitlines() if line.startswith("refused")]
    assert len(refusals) == 1, result.stdout
    assert refusals[0].startswith(f"refused worker {names['worker-other']}: its swarm_nf_ros "
                                  "differs from the driver's: sources ")
    assert f"on {address}, 2 worker(s)" in result.stdout
    workers = {json.loads(p.read_text())["worker"]["address"]
               for p in (out / "cells").glob("*.json")}
    assert workers == {names["worker-a"], names["worker-b"]}

    local = tmp_path / "local"
    alone = sweep(str(spec), "--out", str(local), "--workers", "2", "--quiet", cwd=tmp_path,
                  env=clean_env)
    assert alone.returncode == 0, alone.stderr
    assert len(run_records(out)) == 6 and run_records(out) == run_records(local)


def test_an_address_with_no_scheduler_is_one_line(tmp_path, clean_env):
    spec = write_spec(tmp_path / "spread.yaml", SPEC)
    result = sweep(str(spec), "--out", str(tmp_path / "out"), "--address",
                   f"tcp://127.0.0.1:{_free_port()}", cwd=tmp_path, env=clean_env,
                   timeout_s=120)
    assert result.returncode == 2
    assert result.stderr.count("\n") == 1 and "no Dask scheduler answers there" in result.stderr
