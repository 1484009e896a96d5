import subprocess
import sys

from swarm_nf_ros.sweep.version import code_version, result_sources

RUN_A_CELL = """
import json, sys
from swarm_nf_ros.config import to_mapping
from swarm_nf_ros.scenarios import resolve
from swarm_nf_ros.sweep.cell import run_cell
from swarm_nf_ros.sweep.version import code_version
for name, sets in (("paper-II-swarm", []), ("paper-d", ["experiment.pretrain_episodes=1"]),
                   ("paper-a", [])):
    scenario = resolve(name, None, ["world.max_steps=30", *sets], episodes=1, seed=0, runs=1)
    run_cell(to_mapping(scenario), code_version().identity())
print(json.dumps(sorted({m.__file__ for n, m in sys.modules.items()
                         if n.startswith("swarm_nf_ros") and getattr(m, "__file__", None)})))
"""


def test_a_cell_imports_only_the_sources_its_code_version_covers():
    import json

    out = subprocess.run([sys.executable, "-c", RUN_A_CELL], capture_output=True, text=True,
                         timeout=120, check=True).stdout
    loaded = json.loads(out.splitlines()[-1])
    covered = {str(p) for p in result_sources()}
    python = [f for f in loaded if f.endswith(".py")]
    not_covered = [f for f in python if f not in covered and not f.endswith(
        ("sweep/version.py", "sweep/__init__.py"))]
    assert python and not not_covered
    compiled = [f for f in loaded if f.endswith(".so")]
    assert len(compiled) == 2  # their source hashes are in the identity instead


def test_the_identity_holds_the_compiled_sources_and_not_the_commit():
    version = code_version()
    identity = version.identity()
    assert set(identity) == {"package", "sources", "compiled", "numpy", "python"}
    assert set(identity["compiled"]) == {"core._learner", "world._physics"}
    assert all(len(h) == 64 for h in identity["compiled"].values())
    assert len(identity["sources"]) == 64
