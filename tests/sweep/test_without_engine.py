"""The engine is an optional extra: without Dask, `sweep` is one line and the rest works."""

import subprocess
import sys

from .conftest import write_spec

HIDE_DASK = (
    "import sys\n"
    "for name in ('distributed', 'dask'):\n"
    "    sys.modules[name] = None  # as if not installed: importing it raises ImportError\n"
    "from swarm_nf_ros.cli import main\n"
    "code = main(sys.argv[1:])\n"
    "assert 'distributed' not in [m for m in sys.modules if sys.modules[m] is not None]\n"
    "sys.exit(code)\n"
)


def _cli(*args, cwd):
    return subprocess.run([sys.executable, "-c", HIDE_DASK, *args], cwd=cwd,
                          capture_output=True, text=True, timeout=120)


def test_sweep_without_dask_is_one_line_naming_the_extra(tmp_path):
    spec = write_spec(tmp_path / "s.yaml", "scenarios: [paper-a]\nvariants: {a: []}\n"
                                          "seeds: [0]\nepisodes: 2\n")
    result = _cli("sweep", str(spec), "--out", str(tmp_path / "out"), cwd=tmp_path)
    assert result.returncode == 2
    assert result.stderr.count("\n") == 1
    assert result.stderr.startswith("ERROR: swarm-nf sweep runs its cells on Dask distributed")
    assert "pip install 'swarm_nf_ros[sweep]'" in result.stderr


def test_train_and_sweep_report_work_without_dask(tmp_path):
    out = tmp_path / "train"
    result = _cli("train", "--scenario", "paper-a", "--runs", "2", "--episodes", "3",
                  "--set", "world.max_steps=50", "--out", str(out), "--no-plots", "--quiet",
                  cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert (out / "results.json").is_file()
    assert _cli("scenarios", cwd=tmp_path).returncode == 0
    missing = _cli("sweep", "report", str(tmp_path / "nothing"), cwd=tmp_path)
    assert missing.returncode == 2 and "not a sweep folder" in missing.stderr
