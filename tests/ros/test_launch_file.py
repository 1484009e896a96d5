"""launch/swarm.launch.py, without launch or launch_ros (not installable here): stand-ins for
the four names it imports record what it asks for, and that must be swarm-nf run's plan."""

import importlib.util
import sys
import types
from pathlib import Path

import pytest

from swarm_nf_ros.ros.launch.options import LaunchOptions
from swarm_nf_ros.ros.launch.plan import node_commands, parameter_plan
from swarm_nf_ros.scenarios import resolve

LAUNCH_FILE = Path(__file__).resolve().parents[2] / "launch" / "swarm.launch.py"


class _Recorded:
    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


class _Configuration:
    def __init__(self, name):
        self.name = name

    def perform(self, context):
        return context[self.name]


@pytest.fixture
def launch_file(monkeypatch):
    stand_ins = {
        "launch": {"LaunchDescription": _Recorded},
        "launch.actions": {"DeclareLaunchArgument": _Recorded, "OpaqueFunction": _Recorded},
        "launch.substitutions": {"LaunchConfiguration": _Configuration},
        "launch_ros": {},
        "launch_ros.actions": {"Node": _Recorded},
    }
    for name, attrs in stand_ins.items():
        module = types.ModuleType(name)
        module.__dict__.update(attrs)
        monkeypatch.setitem(sys.modules, name, module)
    spec = importlib.util.spec_from_file_location("swarm_launch", LAUNCH_FILE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _nodes(launch_file, **values):
    description = launch_file.generate_launch_description()
    entities = description.args[0]
    declared = {e.args[0]: e.kwargs["default_value"] for e in entities
                if "default_value" in e.kwargs}
    (opaque,) = [e for e in entities if "function" in e.kwargs]
    return opaque.kwargs["function"]({**declared, **values})


@pytest.mark.parametrize("bag_root", ["bags", "none"])
def test_the_launch_files_nodes_are_swarm_nf_runs_plan(launch_file, tmp_path, bag_root):
    out = tmp_path / "out"
    nodes = _nodes(launch_file, scenario="paper-b-swarm", episodes="5", seed="3", out=str(out),
                   bag_root=str(tmp_path / bag_root) if bag_root != "none" else "none")
    # What swarm-nf run --scenario paper-b-swarm --episodes 5 --seed 3 --out OUT gives.
    opts = LaunchOptions(scenario=resolve("paper-b-swarm", None, episodes=5, seed=3),
                         scenario_name="paper-b-swarm", config=None, overrides=(), out_dir=out,
                         bag_root=None if bag_root == "none" else tmp_path / bag_root)
    plan = parameter_plan(opts)
    params_file = plan.params_file()
    shared = params_file["/**"]["ros__parameters"]
    commands = node_commands(tmp_path / "params.yaml", 2, recorder=bag_root != "none")
    assert [n.kwargs["name"] for n in nodes] == list(commands)
    for node in nodes:
        kw = node.kwargs
        assert kw["package"] == "swarm_nf_ros"
        key = f"{kw['namespace'].rstrip('/')}/{kw['name']}"
        own = params_file.get(key, {"ros__parameters": {}})["ros__parameters"]
        assert kw["parameters"] == [{**shared, **own}], key
        module = commands[kw["name"]][commands[kw["name"]].index("-m") + 1]
        assert module.endswith({"world_node": "world_node", "agent_node": "agent_node",
                                "recorder": "recorder"}[kw["executable"]])
    agents = [n.kwargs for n in nodes if n.kwargs["executable"] == "agent_node"]
    assert [a["arguments"] for a in agents] == [["--index", "0"], ["--index", "1"]]
    assert [a["namespace"] for a in agents] == ["/agent_0", "/agent_1"]
    assert (out / "logs").is_dir() and (out / "learners").is_dir()
