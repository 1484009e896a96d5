"""``ros2 launch swarm_nf_ros swarm.launch.py scenario:=paper-b-swarm episodes:=300``

The world, one agent node per agent and the recorder, with the parameters ``swarm-nf run``
gives them: the node list comes from swarm_nf_ros.ros.launch.plan.launch_nodes, built from the
same parameter plan as ``swarm-nf run``'s params file. Arguments: ``scenario`` (a preset) or
``config`` (a scenario file), ``episodes``, ``seed``, ``out`` (learners and reports; default
out/launch-<scenario>), ``bag_root`` (default msg_bags; ``none`` records nothing). What only
``swarm-nf run`` adds (run.json, the guard's report, respawn, the progress bar) is in
docs/ros.md.
"""

from pathlib import Path

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from swarm_nf_ros.ros.launch.options import LaunchOptions
from swarm_nf_ros.ros.launch.plan import launch_nodes, parameter_plan
from swarm_nf_ros.scenarios import resolve

ARGUMENTS = {
    "scenario": ("paper-b-swarm", "a preset (swarm-nf scenarios)"),
    "config": ("", "a scenario YAML file instead of a preset"),
    "episodes": ("", "episodes (default: the scenario's)"),
    "seed": ("", "the master seed (default: the scenario's)"),
    "out": ("", "the folder of the learners and reports (default: out/launch-<scenario>)"),
    "bag_root": ("msg_bags", "where the bag goes; none: no recording"),
}


def options(values: dict[str, str]) -> LaunchOptions:
    """The launch arguments as ``swarm-nf run``'s options."""
    config = values["config"] or None
    scenario = resolve(None if config else values["scenario"], config,
                       episodes=int(values["episodes"]) if values["episodes"] else None,
                       seed=int(values["seed"]) if values["seed"] else None)
    out = Path(values["out"] or f"out/launch-{scenario.name}")
    bag_root = None if values["bag_root"] == "none" else Path(values["bag_root"])
    return LaunchOptions(scenario=scenario, scenario_name=None if config else values["scenario"],
                         config=config, overrides=(), out_dir=out, bag_root=bag_root)


def _nodes(context, *_args, **_kwargs):
    values = {name: LaunchConfiguration(name).perform(context) for name in ARGUMENTS}
    opts = options(values)
    for folder in ("logs", "learners"):  # the nodes write their reports and learners there
        (opts.out_dir / folder).mkdir(parents=True, exist_ok=True)
    return [
        Node(package="swarm_nf_ros", executable=node.executable, name=node.name,
             namespace=node.namespace, parameters=[node.parameters],
             arguments=list(node.arguments), output="screen")
        for node in launch_nodes(parameter_plan(opts))
    ]


def generate_launch_description() -> LaunchDescription:
    return LaunchDescription([
        *(DeclareLaunchArgument(name, default_value=default, description=text)
          for name, (default, text) in ARGUMENTS.items()),
        OpaqueFunction(function=_nodes),
    ])
