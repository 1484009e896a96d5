"""Lockstep rate across hosts: the world, two agents and a monitor, each in a network namespace of
its own (swarm_nf_ros.ros.netns), over UDP only, against added round-trip latency.

Rows, all measured in this run, each as a ratio to the first:

* **one host**: the four processes in the machine's own namespace, shared memory allowed (as
  ``swarm-nf run`` runs them);
* **namespaces, bridge**: each in its own namespace, veth pairs on a kernel bridge, UDP only;
* **+R ms round trip**: every packet from a host delayed by R/2 ms, so a step's round trip
  (world to agent and back) gains R ms. With ``tc netem`` where the kernel has it; where it has
  not (sch_netem is a module some kernels lack), the namespaces are joined instead by a hub in
  this process that forwards every Ethernet frame between their TAP interfaces after R/2 ms
  (its own cost shows in its "+0 ms" row).

No recorder runs (it would add its own waits); the run is ``paper-b-individual`` (two agents),
the same seed and episodes in every row, so every row takes the same steps. Needs root.

    python benchmarks/bench_netns.py [--episodes 3] [--rtt 0,1,5,20]
"""

from __future__ import annotations

import argparse
import contextlib
import ctypes
import fcntl
import heapq
import itertools
import json
import os
import select
import struct
import subprocess
import sys
import threading
import time
from collections.abc import Iterator, Sequence
from pathlib import Path

from swarm_nf_ros.ros import netns
from swarm_nf_ros.ros.runtime import DISCOVERY_PROFILE
from swarm_nf_ros.ros.testing import stop_processes

SCENARIO = ["scenario:=paper-b-individual", "overrides:=[world.max_steps=400]", "seed:=0"]
NODES = ("monitor", "world", "agent_0", "agent_1")
REPEAT = 3


def _monitor(domain_id: int, episodes: int) -> int:
    """In a process of its own: follow the run's events; print its steps and steps/s."""
    from swarm_nf_ros.ros.launch import _Monitor

    monitor = _Monitor(domain_id, episodes, False, "bench")
    deadline = time.monotonic() + 600
    while monitor.log.final is None and time.monotonic() < deadline:
        monitor.spin_once(0.1)
    steps = sum(r.steps for r in monitor.log.records)
    print(json.dumps({"steps": steps, "steps_per_s": monitor.log.steps_per_s()}), flush=True)
    return 0


def _commands(domain_id: int, episodes: int) -> dict[str, list[str]]:
    ros = ["--ros-args", *[a for kv in SCENARIO for a in ("-p", kv)], "-p", f"episodes:={episodes}"]
    py = [sys.executable]
    return {
        "monitor": [*py, str(Path(__file__).resolve()), "--monitor", str(domain_id),
                    "--episodes", str(episodes)],
        "world": [*py, "-m", "swarm_nf_ros.ros.world_node", *ros],
        **{f"agent_{i}": [*py, "-m", "swarm_nf_ros.ros.agent_node", "--index", str(i), *ros]
           for i in range(2)},
    }


def _run(commands: dict[str, list[str]], env: dict[str, str],
         hosts: Sequence[netns.Host] | None) -> dict[str, float | None]:
    """The median of ``REPEAT`` runs' steps/s."""
    runs = [_run_once(commands, env, hosts) for _ in range(REPEAT)]
    rates = sorted(r["steps_per_s"] or 0.0 for r in runs)
    return {"steps": runs[0]["steps"], "steps_per_s": rates[len(rates) // 2],
            "spread": f"{rates[0]:.0f}-{rates[-1]:.0f}"}  # type: ignore[dict-item]


def _run_once(commands: dict[str, list[str]], env: dict[str, str],
              hosts: Sequence[netns.Host] | None) -> dict[str, float | None]:
    procs: dict[str, subprocess.Popen[str]] = {}
    try:
        for k, (name, cmd) in enumerate(commands.items()):
            argv = cmd if hosts is None else hosts[k].command(cmd)
            procs[name] = subprocess.Popen(argv, env=env, text=True, stdout=subprocess.PIPE,
                                           stderr=subprocess.DEVNULL)
        out, _ = procs["monitor"].communicate(timeout=900)
        for p in procs.values():
            p.wait(timeout=60)
    finally:
        stop_processes(procs)
    return dict(json.loads(out.strip().splitlines()[-1]))


# --- a hub that delays frames between TAP interfaces (where tc netem is missing) ----------------

_CLONE_NEWNET = 0x40000000
_TUNSETIFF = 0x400454CA
_IFF_TAP, _IFF_NO_PI = 0x0002, 0x1000


def _open_tap(ns: str, libc: ctypes.CDLL) -> int:
    """A TAP device ``eth0`` inside namespace ``ns``, as a file descriptor of this process."""
    own = os.open("/proc/self/ns/net", os.O_RDONLY)
    target = os.open(f"/run/netns/{ns}", os.O_RDONLY)
    try:
        if libc.setns(target, _CLONE_NEWNET) != 0:
            raise OSError(ctypes.get_errno(), f"setns {ns}")
        fd = os.open("/dev/net/tun", os.O_RDWR)
        fcntl.ioctl(fd, _TUNSETIFF, struct.pack("16sH22x", b"eth0", _IFF_TAP | _IFF_NO_PI))
        return fd
    finally:
        libc.setns(own, _CLONE_NEWNET)
        os.close(own)
        os.close(target)


class DelayHub:
    """Forwards every frame from one TAP to all the others ``delay_s`` later (a hub: each host
    drops what is not for it)."""

    def __init__(self, fds: Sequence[int]) -> None:
        self.fds = list(fds)
        self.delay_s = 0.0
        self._stop = False
        self._thread = threading.Thread(target=self._loop, daemon=True)
        self._thread.start()

    def _loop(self) -> None:
        due: list[tuple[float, int, int, bytes]] = []
        seq = itertools.count()
        while not self._stop:
            timeout = 0.05 if not due else max(0.0, due[0][0] - time.monotonic())
            ready, _, _ = select.select(self.fds, [], [], timeout)
            now = time.monotonic()
            for fd in ready:
                frame = os.read(fd, 65536)
                for other in self.fds:
                    if other != fd:
                        heapq.heappush(due, (now + self.delay_s, next(seq), other, frame))
            while due and due[0][0] <= time.monotonic():
                _, _, fd, frame = heapq.heappop(due)
                with contextlib.suppress(OSError):
                    os.write(fd, frame)

    def close(self) -> None:
        self._stop = True
        self._thread.join()


@contextlib.contextmanager
def _hub_hosts(
    names: Sequence[str], subnet: str = "10.231.9"
) -> Iterator[tuple[list[netns.Host], DelayHub]]:
    libc = ctypes.CDLL("libc.so.6", use_errno=True)
    made: list[str] = []
    fds: list[int] = []
    hub = None
    try:
        hosts = []
        for k, name in enumerate(names):
            ns = f"swnfhub{os.getpid()}-{name}"
            subprocess.run(["ip", "netns", "add", ns], check=True)
            made.append(ns)
            fds.append(_open_tap(ns, libc))
            address = f"{subnet}.{k + 1}"
            for args in (["addr", "add", f"{address}/24", "dev", "eth0"],
                         ["link", "set", "eth0", "up"], ["link", "set", "lo", "up"],
                         ["route", "add", "224.0.0.0/4", "dev", "eth0"]):
                subprocess.run(["ip", "-n", ns, *args], check=True)
            hosts.append(netns.Host(ns, address))
        hub = DelayHub(fds)
        yield hosts, hub
    finally:
        if hub is not None:
            hub.close()
        for fd in fds:
            os.close(fd)
        for ns in made:
            subprocess.run(["ip", "netns", "del", ns], capture_output=True)


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=(__doc__ or "").split("\n\n")[0])
    p.add_argument("--episodes", type=int, default=3)
    p.add_argument("--rtt", default="0,1,5,20", help="added round trips, ms")
    p.add_argument("--repeat", type=int, default=3, help="runs per row (the median is shown)")
    p.add_argument("--domain", type=int, default=229)
    p.add_argument("--monitor", type=int, metavar="DOMAIN", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.monitor is not None:
        return _monitor(args.monitor, args.episodes)
    reason = netns.unavailable()
    if reason:
        print(f"ERROR: {reason}", file=sys.stderr)
        return 1
    global REPEAT
    REPEAT = args.repeat
    rtts = [float(x) for x in args.rtt.split(",")]
    commands = _commands(args.domain, args.episodes)
    base_env = dict(os.environ, ROS_DOMAIN_ID=str(args.domain))
    rows: list[tuple[str, dict[str, float | None]]] = []
    rows.append(("one host (shared memory)", _run(commands, dict(
        base_env, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
        FASTRTPS_DEFAULT_PROFILES_FILE=str(DISCOVERY_PROFILE)), None)))
    udp_env = dict(base_env, ROS_AUTOMATIC_DISCOVERY_RANGE="SUBNET",
                   FASTRTPS_DEFAULT_PROFILES_FILE=str(netns.UDP_PROFILE))
    no_netem = netns.netem_unavailable()
    with netns.hosts(NODES) as hosts:
        rows.append(("namespaces, bridge, UDP", _run(commands, udp_env, hosts)))
        if no_netem is None:
            for rtt in rtts:
                for h in hosts:
                    h.set_delay(rtt / 2)
                rows.append((f"+{rtt:g} ms round trip (netem)", _run(commands, udp_env, hosts)))
    if no_netem is not None:
        print(f"no tc netem here ({no_netem}): delaying through a hub of TAP interfaces")
        with _hub_hosts(NODES) as (hosts, hub):
            for rtt in rtts:
                hub.delay_s = rtt / 2 / 1000
                rows.append((f"+{rtt:g} ms round trip (hub)", _run(commands, udp_env, hosts)))
    base = rows[0][1]["steps_per_s"] or float("nan")
    print(f"\n{args.episodes} episodes of paper-b-individual, {rows[0][1]['steps']:.0f} steps, "
          f"median of {REPEAT} runs per row")
    print("| setting | lockstep steps/s | range | ratio to one host |")
    print("|---|---|---|---|")
    for label, r in rows:
        rate = r["steps_per_s"] or float("nan")
        print(f"| {label} | {rate:.0f} | {r['spread']} | {rate / base:.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
