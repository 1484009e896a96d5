"""What the launcher asks of the host before a run: memory and CPU, and who else is on a ROS
domain."""

from __future__ import annotations

import random
import time
from collections.abc import Callable, Mapping

from swarm_nf_ros.errors import SwarmNfError

__all__ = [
    "IN_PROCESS_NODE_MIB", "MAX_AGENTS", "MAX_DOMAIN_ID", "NODE_MIB", "check_capacity",
    "choose_domain", "cpu_ticks", "memory_available_mib", "other_world", "pick_free_domain",
]

MAX_AGENTS = 64
"""The most agents one ``swarm-nf run`` starts: a node process each (see :data:`NODE_MIB`)."""
NODE_MIB = 85
"""Memory one node process takes (measured: 80-83 MiB resident for a world, an agent or the
recorder at the start of a paper-b-swarm run, plus a few shared-memory segments); a learner's
rules add to it as it learns."""
IN_PROCESS_NODE_MIB = 10
"""What one more node on the shared executor of ``--in-process`` adds (an estimate)."""
MAX_DOMAIN_ID = 232
"""The highest domain id whose DDS ports fit below 65536 (Fast DDS refuses higher ones)."""
_PROBE_NODE = "swarm_nf_domain_probe"


def memory_available_mib() -> float | None:
    """Memory this process may still use, in MiB: the smaller of the machine's available memory
    and the room left under the cgroup's limit (v2 or v1); None where neither can be read."""
    values: list[float] = []
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    values.append(int(line.split()[1]) / 1024)
    except (OSError, ValueError, IndexError):
        pass
    try:
        with open("/proc/self/cgroup") as fh:
            lines = fh.read().splitlines()
    except OSError:
        lines = []
    for line in lines:
        _, controllers, path = line.split(":", 2)
        if controllers == "":  # v2
            base = f"/sys/fs/cgroup{path}"
            limit, usage = f"{base}/memory.max", f"{base}/memory.current"
        elif "memory" in controllers.split(","):  # v1
            base = f"/sys/fs/cgroup/memory{path}"
            limit, usage = f"{base}/memory.limit_in_bytes", f"{base}/memory.usage_in_bytes"
        else:
            continue
        try:
            with open(limit) as fl, open(usage) as fu:
                text = fl.read().strip()
                if text != "max" and int(text) < 1 << 60:
                    values.append((int(text) - int(fu.read().strip())) / 2**20)
        except (OSError, ValueError):
            continue
    return min(values) if values else None


def check_capacity(n_agents: int, in_process: bool, available_mib: float | None) -> None:
    """Refuse (one line) a run of more than :data:`MAX_AGENTS` agents, or one whose nodes would
    not fit into ``available_mib``, before anything starts."""
    if n_agents > MAX_AGENTS:
        raise SwarmNfError(
            f"world.starts: {n_agents} agents; swarm-nf run starts at most {MAX_AGENTS} (a node "
            f"process each, about {NODE_MIB} MiB); train headless for more")
    nodes = n_agents + 2  # the world and the recorder
    need = NODE_MIB + nodes * IN_PROCESS_NODE_MIB if in_process else nodes * NODE_MIB
    if available_mib is not None and need > available_mib:
        raise SwarmNfError(
            f"{n_agents} agents need about {need} MiB ({nodes} nodes"
            + (" in one process" if in_process else f" x {NODE_MIB} MiB")
            + f"), only {available_mib:.0f} MiB are available")


def cpu_ticks() -> list[int] | None:
    """The machine's CPU time so far in jiffies, from the first line of Linux's /proc/stat:
    user, nice, system, idle, iowait, irq, softirq, steal; None where there is none."""
    try:
        with open("/proc/stat") as fh:
            ticks = [int(x) for x in fh.readline().split()[1:9]]
    except (OSError, ValueError):
        return None
    return ticks if len(ticks) == 8 else None


def _first_node(domain_id: int, wait_s: float, wanted: Callable[[str], bool]) -> str | None:
    """The fully qualified name of the first node on ``domain_id`` (seen from this machine)
    whose name is ``wanted``, other probes aside; None if none shows within ``wait_s``."""
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node

    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    try:
        node = Node(_PROBE_NODE, context=context)
        try:
            deadline = time.monotonic() + wait_s
            while time.monotonic() < deadline:
                time.sleep(0.05)  # discovery runs in rmw's own threads; nothing to spin here
                for name, namespace in node.get_node_names_and_namespaces():
                    if name != _PROBE_NODE and wanted(name):
                        return f"{namespace.rstrip('/')}/{name}"
            return None
        finally:
            node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


def other_world(domain_id: int, wait_s: float = 0.6) -> str | None:
    """A node named ``world`` already on ``domain_id`` (seen from this machine), by its fully
    qualified name; None if none shows within ``wait_s``."""
    return _first_node(domain_id, wait_s, lambda name: name == "world")


def pick_free_domain(rng: random.Random | None = None, wait_s: float = 0.3) -> int:
    """A domain id in 1..100 on which no node is seen."""
    rng = rng or random.Random()
    for domain_id in rng.sample(range(1, 101), 8):
        if _first_node(domain_id, wait_s, lambda _name: True) is None:
            return domain_id
    raise SwarmNfError("no free ROS domain id found in 8 tries; set ROS_DOMAIN_ID")


def choose_domain(env: Mapping[str, str]) -> int:
    """``ROS_DOMAIN_ID`` when set (checked, and refused when another run's world is on it),
    else a free domain id."""
    if not env.get("ROS_DOMAIN_ID"):
        return pick_free_domain()
    try:
        domain_id = int(env["ROS_DOMAIN_ID"])
    except ValueError:
        raise SwarmNfError(f"ROS_DOMAIN_ID: not an integer: {env['ROS_DOMAIN_ID']!r}") from None
    if not 0 <= domain_id <= MAX_DOMAIN_ID:
        raise SwarmNfError(
            f"ROS_DOMAIN_ID: {domain_id} is out of range (0-{MAX_DOMAIN_ID}: DDS derives its "
            "ports from it)"
        )
    world = other_world(domain_id)
    if world is not None:
        raise SwarmNfError(
            f"ROS_DOMAIN_ID={domain_id}: another run's world ({world}) is already on this "
            "domain; give this run another ROS_DOMAIN_ID")
    return domain_id
