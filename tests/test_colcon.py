"""The package as a ROS user builds it: ``colcon build`` in a workspace of its own, the install
tree ROS tools expect, and a short run from that tree (install/setup.bash sourced), started from
a folder outside the source."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
EXECUTABLES = {"swarm-nf", "world_node", "agent_node", "recorder", "foxglove_bridge"}
# setup.py's install_requires without a rosdep key, so not in package.xml: docs/ros.md names
# them in its pip line.
NO_ROSDEP_KEY = {"zstandard", "lz4", "mcap", "pettingzoo", "foxglove-websocket"}
ROSDEP_KEY = {"numpy": "python3-numpy", "pyyaml": "python3-yaml",
              "matplotlib": "python3-matplotlib", "tqdm": "python3-tqdm",
              "mcap-ros2-support": "mcap-ros2-support", "gymnasium": "python3-gymnasium-pip",
              "websockets": "python3-websockets"}


def _source_files() -> list[str]:
    out = subprocess.run(["git", "ls-files", "-co", "--exclude-standard"], cwd=ROOT,
                         capture_output=True, text=True, check=True).stdout.splitlines()
    return [f for f in out if (ROOT / f).is_file()]


@pytest.fixture(scope="module")
def workspace(tmp_path_factory):
    """A colcon workspace holding a copy of the package's files (as a clone has them), built."""
    ws = tmp_path_factory.mktemp("ws")
    src = ws / "src" / "swarm_nf_ros"
    for name in _source_files():
        (src / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / name, src / name)
    colcon = Path(sys.executable).with_name("colcon")
    assert colcon.is_file(), "colcon is in setup.py's test extra: pip install -e '.[test]'"
    build = subprocess.run([str(colcon), "build", "--event-handlers", "console_direct-"],
                           cwd=ws, capture_output=True, text=True, timeout=900)
    assert build.returncode == 0, (build.stdout + build.stderr)[-3000:]
    return ws


def test_colcon_installs_the_executables_package_xml_launch_config_and_the_index(workspace):
    prefix = workspace / "install" / "swarm_nf_ros"
    lib = prefix / "lib" / "swarm_nf_ros"
    assert {p.name for p in lib.iterdir()} == EXECUTABLES
    assert all(os.access(lib / name, os.X_OK) for name in EXECUTABLES)
    share = prefix / "share" / "swarm_nf_ros"
    assert (share / "package.xml").read_bytes() == (ROOT / "package.xml").read_bytes()
    config = sorted(p.name for p in (ROOT / "config").iterdir()
                    if p.suffix in (".yaml", ".json"))
    assert "foxglove_layout.json" in config and "example.yaml" in config
    assert sorted(p.name for p in (share / "config").iterdir()) == config
    for name in config:
        assert (share / "config" / name).read_bytes() == (ROOT / "config" / name).read_bytes()
    assert (share / "launch").is_dir()
    assert sorted(p.name for p in (share / "launch").iterdir()) == sorted(
        p.name for p in (ROOT / "launch").glob("*.py"))
    marker = prefix / "share" / "ament_index" / "resource_index" / "packages" / "swarm_nf_ros"
    assert marker.is_file()
    site = prefix / "lib" / f"python{sys.version_info.major}.{sys.version_info.minor}" / \
        "site-packages" / "swarm_nf_ros"
    assert list((site / "core").glob("_learner*.so")) and list((site / "world").glob("_physics*.so"))
    assert (workspace / "install" / "setup.bash").is_file()


def test_a_short_run_from_the_installed_tree_outside_the_source(workspace, tmp_path):
    from swarm_nf_ros.ros.testing import next_domain_id

    install = workspace / "install"
    share = install / "swarm_nf_ros" / "share" / "swarm_nf_ros"
    swarm_nf = install / "swarm_nf_ros" / "lib" / "swarm_nf_ros" / "swarm-nf"
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    script = (
        f"source {install / 'setup.bash'} && "
        f"{sys.executable} -c 'import swarm_nf_ros.core._learner as m; print(m.__file__)' && "
        f"{swarm_nf} run --in-process --config {share / 'config' / 'example.yaml'} "
        "--episodes 3 --set world.max_steps=60 --out run --bag-root bags --bag-name b "
        "--quiet --no-eval"
    )
    env = {"HOME": str(tmp_path), "PATH": "/usr/bin:/bin", "LANG": "C.UTF-8",
           "ROS_DOMAIN_ID": str(next_domain_id()), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    done = subprocess.run(["bash", "-c", script], cwd=elsewhere, env=env, capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    module = Path(done.stdout.splitlines()[0])
    assert module.is_relative_to(install) and not module.is_relative_to(ROOT)  # not the source
    report = json.loads((elsewhere / "run" / "run.json").read_text())
    assert report["end"] == "finished" and report["scenario"] == "example-wide-band"
    assert len(report["episodes"]) == 3
    assert all(e["steps"] <= 60 for e in report["episodes"])
    assert (elsewhere / "bags" / "b" / "metadata.yaml").is_file()


def test_package_xml_declares_setup_pys_dependencies_by_their_rosdep_keys():
    import re

    text = (ROOT / "setup.py").read_text()
    block = text[text.index("install_requires=["):text.index("],", text.index("install_requires"))]
    required = {re.split(r"[<>=\[ ]", r)[0].lower() for r in re.findall(r'"([^"]+)"', block)}
    assert required == ROSDEP_KEY.keys() | NO_ROSDEP_KEY
    from catkin_pkg.package import parse_package  # colcon-ros reads package.xml with it

    package = parse_package(ROOT / "package.xml", warnings := [])
    package.validate(warnings)
    assert package.package_format == 3 and warnings == []
    run = {d.name for d in package.exec_depends}
    build = {d.name for d in package.build_depends + package.buildtool_depends}
    assert set(ROSDEP_KEY.values()) <= run
    assert {"python3-numpy", "cython3", "python3-setuptools"} <= build
    assert {"rclpy", "geometry_msgs", "diagnostic_msgs", "visualization_msgs"} <= run
    ros_md = (ROOT / "docs" / "ros.md").read_text()
    pip_line = next(line for line in ros_md.splitlines() if line.startswith("python3 -m pip install"))
    assert {name for name in NO_ROSDEP_KEY if f'"{name}' in pip_line} == NO_ROSDEP_KEY, pip_line
