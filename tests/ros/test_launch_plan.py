"""`swarm-nf run`'s parameter plan and node command lines: one plan for both modes."""

import dataclasses
import sys

import pytest
import yaml

from swarm_nf_ros.ros import system
from swarm_nf_ros.ros.launch import LaunchOptions, parameter_plan
from swarm_nf_ros.ros.launch.in_process import launch_in_process
from swarm_nf_ros.ros.launch.plan import node_commands
from swarm_nf_ros.ros.launch.processes import launch_processes
from swarm_nf_ros.ros.runtime import StopFlag
from swarm_nf_ros.scenarios import resolve


def _options(tmp_path, **changes):
    scenario = resolve("paper-b-swarm", None, ["world.max_steps=300"])
    opts = LaunchOptions(
        scenario, "paper-b-swarm", None, ("world.max_steps=300",), tmp_path / "out",
        world_params={"action_timeout": 0.5, "marker_every": 4},
        agent_params={"diagnostics_every": 3}, bag_root=tmp_path / "bags", bag_name="b",
        allow_foreign_publishers=True, recorder_params={"bag_compression": "none"},
    )
    return dataclasses.replace(opts, **changes)


class _Built(Exception):
    """Raised by the stand-in for run_in_process once it has the nodes' parameters."""


def _stopped() -> StopFlag:
    stop = StopFlag()
    stop.requested = True  # as if Ctrl-C came before the first node: nothing starts
    return stop


def _in_process_params(opts, monkeypatch) -> dict:
    """What launch_in_process gives each node, by node name as in a params file."""
    got = {}

    def build(params, *, domain_id, agent_params, world_params, recorder_params, **_kw):
        def values(ps):
            return {p.name: p.value for p in ps}

        got["/**"] = values(params)
        got["/world"] = values(world_params)
        got.update({f"/agent_{i}/agent_{i}": values(p) for i, p in agent_params.items()})
        if recorder_params is not None:
            got["/recorder"] = values(recorder_params)
        raise _Built

    monkeypatch.setattr(system, "run_in_process", build)
    with pytest.raises(_Built):
        launch_in_process(opts, 7, _stopped())
    return got


@pytest.mark.parametrize("changes", [{}, {"bag_root": None}, {"config": "scenario.yaml",
                                                                "scenario_name": None}])
def test_in_process_and_processes_give_every_node_the_same_parameters(
    changes, tmp_path, monkeypatch
):
    """The params file the processes read and the overrides of the nodes in one process are the
    same, but for the recorder's mode (background priority, or a writer process)."""
    opts = _options(tmp_path, **changes)
    assert launch_processes(opts, {}, 7, _stopped()) == 130  # nothing started
    from_file = {k: v["ros__parameters"]
                 for k, v in yaml.safe_load((opts.out_dir / "params.yaml").read_text()).items()}
    in_process = _in_process_params(dataclasses.replace(opts, in_process=True), monkeypatch)
    recorded = opts.bag_root is not None
    if recorded:
        assert from_file["/recorder"].pop("background") is True
        assert in_process["/recorder"].pop("writer_process") is True
    assert from_file == in_process
    assert list(from_file) == (["/**"] + ["/recorder"] * recorded
                               + ["/world", "/agent_0/agent_0", "/agent_1/agent_1"])
    assert from_file["/**"].get("recorder", False) is recorded  # the others wait for it
    agent = from_file["/agent_1/agent_1"]
    assert agent == {"checkpoint": str((opts.out_dir / "learners/agent_1.npz").resolve()),
                     "report_file": str((opts.out_dir / "logs/agent_1.guard.json").resolve()),
                     "diagnostics_every": 3}


def test_the_plan_says_what_each_option_adds(tmp_path):
    plain = parameter_plan(_options(tmp_path, bag_root=None, world_params={}, agent_params={},
                                    allow_foreign_publishers=False, overrides=()))
    assert plain.shared == {"episodes": 2000, "seed": 0, "scenario": "paper-b-swarm"}
    assert plain.recorder is None and plain.foxglove is None
    assert set(plain.world) == {"report_file", "events_file"}
    full = parameter_plan(_options(tmp_path, respawn=2, background_recorder=False,
                                   foxglove={"port": 8765}))
    assert full.shared["overrides"] == ["world.max_steps=300"]
    assert full.shared["allow_foreign_publishers"] is True
    assert full.world["respawn"] is True and full.world["respawn_file"].endswith(
        "respawned.jsonl")
    assert full.world["action_timeout"] == 0.5
    assert full.recorder is not None and full.recorder["background"] is False
    # The recorder counts frames and diagnostics with the world's and the agents' periods.
    assert (full.recorder["marker_every"], full.recorder["diagnostics_every"]) == (4, 3)
    assert full.recorder["bag_compression"] == "none"
    assert full.params_file()["/swarm_foxglove_bridge"] == {"ros__parameters": {"port": 8765}}
    assert "/swarm_foxglove_bridge" not in dataclasses.replace(full, foxglove={}).params_file()


def test_launched_nodes_name_their_launcher_and_nodes_started_by_hand_do_not(tmp_path):
    params = tmp_path / "params.yaml"
    by_hand = node_commands(params, 2)
    launched = node_commands(params, 2, foxglove=True, launcher_pid=4321)
    assert list(by_hand) == ["recorder", "world", "agent_0", "agent_1"]
    assert list(launched) == ["recorder", "foxglove_bridge", "world", "agent_0", "agent_1"]
    assert by_hand["agent_1"] == [sys.executable, "-P", "-m", "swarm_nf_ros.ros.agent_node",
                                  "--index", "1", "--ros-args", "--params-file", str(params)]
    for name, command in launched.items():
        ros = command.index("--ros-args")
        assert command[4:6] == ["--launcher-pid", "4321"] and ros > 5, name
        assert command[ros:] == ["--ros-args", "--params-file", str(params)], name
        assert "--launcher-pid" not in by_hand.get(name, []), name
    assert list(node_commands(params, 1, recorder=False)) == ["world", "agent_0"]
