import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SWARM_NF = [sys.executable, "-c", "from swarm_nf_ros.cli import script; script()"]


def write_spec(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def cells_done(out: Path) -> list[Path]:
    folder = out / "cells"
    return sorted(folder.glob("*.json")) if folder.is_dir() else []


def wait_for(condition, timeout_s: float, what: str, proc: subprocess.Popen | None = None):
    """Poll ``condition`` until it is true; fail naming ``what`` (and the process's output)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        if proc is not None and proc.poll() is not None:
            pytest.fail(f"the sweep ended (rc {proc.returncode}) before {what}")
        time.sleep(0.1)
    pytest.fail(f"no {what} within {timeout_s} s")


def run_records(out: Path) -> dict[tuple[str, int], dict]:
    """Every done cell's run (without its wall time), by (label, seed), from the manifests."""
    records = {}
    for manifest in sorted((out / "specs").glob("*.json")):
        for entry in json.loads(manifest.read_text())["cells"]:
            if entry["state"] != "done":
                continue
            data = json.loads((out / "cells" / f"{entry['digest']}.json").read_text())
            run = {k: v for k, v in data["run"].items() if k != "wall_s"}
            records[(entry["label"], entry["seed"])] = run
    return records


def sweep(*args: str, cwd: Path, timeout_s: float = 300, env: dict | None = None):
    return subprocess.run([*SWARM_NF, "sweep", *args], cwd=cwd, capture_output=True,
                          text=True, timeout=timeout_s, env=env)


@pytest.fixture
def clean_env():
    env = dict(os.environ)
    env.pop("PYTHONPATH", None)
    return env
