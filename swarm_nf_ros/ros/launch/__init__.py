"""``swarm-nf run``: the world and N agent nodes, as separate processes or on one executor.

There is no ``ros2 launch`` in the PyPI wheels, so this is the launcher: it writes one
``--params-file`` with the shared ``/**`` keys, starts ``world_node``, every ``agent_node`` and
the recorder, follows the world's own record of its episode events (its ``events_file``: the
progress, and the run's record; any node may publish on /swarm/episode), stops every child
cleanly on Ctrl-C and reports each node's exit status in ``run.json`` (:class:`RunReport`).

One module per job: :mod:`.options` (what is asked, where the files go), :mod:`.plan` (every
node's parameters and command line, for both modes), :mod:`.probes` (memory, CPU, the ROS
domain), :mod:`.processes` (supervision, respawn), :mod:`.in_process`, :mod:`.report`
(run.json) and :mod:`.run` (:func:`launch`).
"""

from swarm_nf_ros.ros.launch.monitor import EventMonitor
from swarm_nf_ros.ros.launch.options import LaunchOptions, check_bag_name
from swarm_nf_ros.ros.launch.plan import ParameterPlan, parameter_plan, recorder_params
from swarm_nf_ros.ros.launch.probes import (
    IN_PROCESS_NODE_MIB,
    MAX_AGENTS,
    MAX_DOMAIN_ID,
    NODE_MIB,
    check_capacity,
    cpu_ticks,
    memory_available_mib,
    other_world,
    pick_free_domain,
)
from swarm_nf_ros.ros.launch.report import RunLog, RunReport, write_run_report
from swarm_nf_ros.ros.launch.run import launch

# The names benchmarks/bench_netns.py and tests/ros/test_recorder_progress.py import.
_Monitor = EventMonitor
_recorder_params = recorder_params

__all__ = [
    "IN_PROCESS_NODE_MIB", "MAX_AGENTS", "MAX_DOMAIN_ID", "NODE_MIB", "EventMonitor",
    "LaunchOptions", "ParameterPlan", "RunLog", "RunReport", "check_bag_name", "check_capacity",
    "cpu_ticks", "launch", "memory_available_mib", "other_world", "parameter_plan",
    "pick_free_domain", "recorder_params", "write_run_report",
]
