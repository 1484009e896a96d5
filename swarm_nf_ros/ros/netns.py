"""Several "hosts" on one Linux machine: a network namespace per node, joined by veth pairs on a
bridge, for the multi-host test and the latency benchmark (docs/multihost.md). No rclpy.

Each host gets an interface ``eth0`` with an address on a private /24, its own loopback and a
multicast route (DDS discovers by multicast), and nothing else: nodes in two namespaces can only
reach each other through the bridge, over UDP. Shared memory does not follow namespaces, so the
runs these hosts serve use :data:`UDP_PROFILE`, which leaves Fast DDS no transport but UDPv4.
Creating namespaces needs root (CAP_SYS_ADMIN and CAP_NET_ADMIN); :func:`unavailable` says why
it cannot be done where it cannot.
"""

from __future__ import annotations

import contextlib
import itertools
import json
import os
import subprocess
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

from swarm_nf_ros.errors import SwarmNfError

__all__ = ["UDP_PROFILE", "Host", "NetnsError", "hosts", "netem_unavailable", "unavailable"]

UDP_PROFILE = Path(__file__).parent / "data" / "fastdds_udp.xml"
"""The discovery profile of every run (fastdds_discovery.xml) with UDPv4 as the only transport."""


class NetnsError(SwarmNfError):
    """A namespace, link or queueing discipline could not be set up."""


_sets = itertools.count()


def _ip(*args: str) -> str:
    done = subprocess.run(["ip", *args], capture_output=True, text=True)
    if done.returncode != 0:
        raise NetnsError(f"ip {' '.join(args)}: {done.stderr.strip() or done.returncode}")
    return done.stdout


@dataclass(frozen=True)
class Host:
    """One namespace: its name, its address on the bridge."""

    netns: str
    address: str

    def command(self, argv: Sequence[str]) -> list[str]:
        """``argv`` run inside this host's namespace."""
        return ["ip", "netns", "exec", self.netns, *argv]

    def set_delay(self, delay_ms: float) -> None:
        """Delay every packet leaving this host by ``delay_ms`` (tc netem; 0 removes it)."""
        subprocess.run(["tc", "-n", self.netns, "qdisc", "del", "dev", "eth0", "root"],
                       capture_output=True)
        if delay_ms > 0:
            done = subprocess.run(
                ["tc", "-n", self.netns, "qdisc", "add", "dev", "eth0", "root", "netem",
                 "delay", f"{delay_ms}ms"], capture_output=True, text=True)
            if done.returncode != 0:
                raise NetnsError(f"tc netem delay {delay_ms} ms: {done.stderr.strip()}")

    def traffic(self) -> tuple[int, int]:
        """Bytes received and sent on ``eth0`` so far."""
        link = json.loads(_ip("-n", self.netns, "-s", "-j", "link", "show", "eth0"))[0]
        stats = link["stats64"]
        return int(stats["rx"]["bytes"]), int(stats["tx"]["bytes"])


def unavailable() -> str | None:
    """Why network namespaces cannot be made here, or None if they can."""
    if not hasattr(os, "geteuid") or os.geteuid() != 0:
        return "network namespaces need root"
    name = f"swnf-probe-{os.getpid()}"
    try:
        _ip("netns", "add", name)
    except (NetnsError, FileNotFoundError) as exc:
        return f"cannot create a network namespace: {exc}"
    try:
        _ip("-n", name, "link", "add", "name", "va", "type", "veth", "peer", "name", "vb")
    except NetnsError as exc:
        return f"cannot create a veth pair: {exc}"
    finally:
        subprocess.run(["ip", "netns", "del", name], capture_output=True)
    return None


def netem_unavailable() -> str | None:
    """Why ``tc netem`` cannot delay packets here (a kernel without sch_netem), or None."""
    with hosts(["probe"], subnet="10.231.254") as (probe,):
        try:
            probe.set_delay(1.0)
        except NetnsError as exc:
            return str(exc)
    return None


@contextlib.contextmanager
def hosts(names: Sequence[str], subnet: str = "10.231.0") -> Iterator[list[Host]]:
    """One namespace per name, each with ``eth0`` at ``<subnet>.<k+1>/24`` on one bridge (in a
    namespace of its own, so the machine's own network is not touched); all removed on leaving.
    """
    prefix = f"swnf{os.getpid()}-{next(_sets)}"
    bridge = f"{prefix}-br"
    made: list[str] = []
    try:
        _ip("netns", "add", bridge)
        made.append(bridge)
        _ip("-n", bridge, "link", "add", "name", "br0", "type", "bridge")
        _ip("-n", bridge, "link", "set", "br0", "up")
        out = []
        for k, name in enumerate(names):
            ns = f"{prefix}-{name}"
            _ip("netns", "add", ns)
            made.append(ns)
            port = f"p{k}"
            _ip("-n", bridge, "link", "add", "name", port, "type", "veth", "peer", "name", "eth0",
                "netns", ns)
            _ip("-n", bridge, "link", "set", port, "master", "br0", "up")
            address = f"{subnet}.{k + 1}"
            _ip("-n", ns, "addr", "add", f"{address}/24", "dev", "eth0")
            _ip("-n", ns, "link", "set", "eth0", "up")
            _ip("-n", ns, "link", "set", "lo", "up")
            _ip("-n", ns, "route", "add", "224.0.0.0/4", "dev", "eth0")  # DDS discovery
            out.append(Host(ns, address))
        yield out
    finally:
        for ns in reversed(made):  # a namespace takes its links with it
            subprocess.run(["ip", "netns", "del", ns], capture_output=True)
