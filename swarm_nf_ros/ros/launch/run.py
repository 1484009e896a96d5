"""``launch``: the checks before a run, its domain id, then the nodes in either mode, with
SIGINT and SIGTERM stopping the run (every node stopped, run.json written)."""

from __future__ import annotations

import dataclasses
import os

from swarm_nf_ros.errors import SwarmNfError
from swarm_nf_ros.ros.launch.in_process import launch_in_process
from swarm_nf_ros.ros.launch.options import LaunchOptions, check_bag_name
from swarm_nf_ros.ros.launch.plan import remove_old_files
from swarm_nf_ros.ros.launch.probes import check_capacity, choose_domain, memory_available_mib
from swarm_nf_ros.ros.launch.processes import launch_processes

__all__ = ["launch"]


def launch(opts: LaunchOptions) -> int:
    """Run the nodes; 0 when every node finished cleanly."""
    from swarm_nf_ros.ros.runtime import StopFlag, remove_stale_shm, use_fast_discovery

    check_capacity(opts.scenario.world.n_agents, opts.in_process, memory_available_mib())
    remove_stale_shm()  # what earlier runs' processes left in /dev/shm (their port files too)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    use_fast_discovery()
    env = dict(os.environ)
    domain_id = choose_domain(env)
    env["ROS_DOMAIN_ID"] = str(domain_id)
    opts.out_dir.mkdir(parents=True, exist_ok=True)
    if opts.bag_root is not None:
        from swarm_nf_ros.ros.recorder import default_bag_name

        name = check_bag_name(opts.bag_name or default_bag_name(opts.scenario.name))
        if (opts.bag_root / name).exists():
            raise SwarmNfError(f"{opts.bag_root / name} exists already, not overwriting")
        opts = dataclasses.replace(opts, bag_name=name)
    exp = opts.scenario.experiment
    print(
        f"{opts.scenario.name}: world + {opts.scenario.world.n_agents} agent node(s) "
        f"{'in one process' if opts.in_process else 'as processes'}, {exp.episodes} episodes, "
        f"seed {exp.seed}, ROS_DOMAIN_ID={domain_id}"
    )
    if opts.foxglove is not None and opts.in_process:
        raise SwarmNfError("--foxglove starts the bridge as a process of its own: it runs "
                           "without --in-process")
    remove_old_files(opts)
    with StopFlag() as stop:
        if opts.in_process:
            return launch_in_process(opts, domain_id, stop)
        return launch_processes(opts, env, domain_id, stop)
