"""Lockstep rate of the ROS 2 system against bare rclpy with the same message pattern.

For N = 1, 2, 4, 8, 16, 32 agents, in one process and as separate processes, it measures world
steps per second of

* **system**: ``swarm-nf run`` (world node + N learning agent nodes), and
* **bare**: the same topics, types, QoS and lockstep (the world publishes N rewards, the poses
  and /clock; each agent answers with an action and a diagnostics message; the world steps when
  all N actions are in), with no learning, no world rules and no message conversion,

both measured in this run, and prints system / bare; then, as processes, the same system run
beside a "reader" (the recorder node in its own process with its MCAP writes made no-ops: it
subscribes, takes and orders every message, so its cost is DDS delivery to one more process and
rclpy's take, without the bag), and the same run recorded to a bag (the recorder node), with the
rate each costs; as processes ``swarm-nf run`` records in the background (the recorder in
SCHED_IDLE once matched, at normal priority while it lags), and "+bag fg" is the same run with
``--foreground-recorder``. It also
prints the start-up time to the first step of ``swarm-nf run``, and per row the share of the
machine's CPU time its hypervisor took meanwhile ("steal", from /proc/stat): on this virtual
machine it ranged from a few per cent to half, and every rate falls with it.

With ``--against REV`` the system and +bag runs are also made with REV's code (a ``git
worktree`` of it, built in place, imported through PYTHONPATH), interleaved with the others, and
each row adds REV's system rate, +bag rate and bag cost: what a change costs or saves in
recording, measured in one invocation.

With ``--system-only`` it measures only the system: steps/s, the start-up time to the first
step and each process's peak memory (VmHWM, polled from /proc while the run lasts).

    python benchmarks/bench_ros.py [--steps 3000] [--agents 1,2,4,8,16,32] [--repeat 3]
    python benchmarks/bench_ros.py --repeat 5 --agents 1,2,4 --steps 1500 --against def0395
    python benchmarks/bench_ros.py --system-only --steps 1000 --repeat 1
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from typing import Any
from pathlib import Path

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

import rclpy  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue  # noqa: E402
from geometry_msgs.msg import Pose, PoseArray, TwistStamped, Vector3Stamped  # noqa: E402
from rclpy.context import Context  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402

from swarm_nf_ros.ros.launch import cpu_ticks  # noqa: E402
from swarm_nf_ros.ros.runtime import (  # noqa: E402
    make_executor,
    remove_stale_shm,
    spin_until,
    use_fast_discovery,
)
from swarm_nf_ros.ros.topics import STEP_QOS  # noqa: E402

HERE = Path(__file__).resolve()
sys.path.insert(0, str(HERE.parent))
from bench_core import _worktree  # noqa: E402


class BareWorld(Node):
    def __init__(self, n: int, steps: int, context: Context) -> None:
        super().__init__("bare_world", context=context)
        self.n, self.steps, self.t = n, steps, 0
        self.clock = self.create_publisher(Clock, "/clock", STEP_QOS)
        self.poses = self.create_publisher(PoseArray, "/swarm/poses", STEP_QOS)
        self.rewards = [
            self.create_publisher(Vector3Stamped, f"/agent_{i}/reward", STEP_QOS) for i in range(n)
        ]
        self.got: set[int] = set()
        for i in range(n):
            self.create_subscription(
                TwistStamped, f"/agent_{i}/action", lambda m, i=i: self.on_action(i, m), STEP_QOS
            )
        self.t0 = 0.0
        self.t_end = 0.0

    def matched(self) -> bool:
        return all(p.get_subscription_count() for p in self.rewards) and all(
            self.count_publishers(f"/agent_{i}/action") for i in range(self.n)
        )

    def publish_step(self) -> None:
        stamp = rclpy.time.Time(nanoseconds=self.t * 100_000_000).to_msg()
        for pub in self.rewards:
            r = Vector3Stamped()
            r.header.stamp = stamp
            r.vector.x = 0.0
            pub.publish(r)
        msg = PoseArray()
        msg.header.stamp = stamp
        msg.poses = [Pose() for _ in range(self.n)]
        self.poses.publish(msg)
        self.clock.publish(Clock(clock=stamp))

    def on_action(self, i: int, _msg: TwistStamped) -> None:
        self.got.add(i)
        if len(self.got) == self.n:
            self.got.clear()
            self.t += 1
            if self.t >= self.steps:
                self.t_end = time.perf_counter()
            else:
                self.publish_step()


class BareAgent(Node):
    def __init__(self, i: int, context: Context) -> None:
        super().__init__(f"agent_{i}", namespace=f"/agent_{i}", context=context)
        self.i = i
        self.action = self.create_publisher(TwistStamped, "action", STEP_QOS)
        self.diag = self.create_publisher(DiagnosticArray, "diagnostics", STEP_QOS)
        self.pending: dict[tuple[int, int], int] = {}
        self.create_subscription(PoseArray, "/swarm/poses", self.on_any, STEP_QOS)
        self.create_subscription(Vector3Stamped, "reward", self.on_any, STEP_QOS)

    def on_any(self, msg: PoseArray | Vector3Stamped) -> None:
        key = (msg.header.stamp.sec, msg.header.stamp.nanosec)
        self.pending[key] = self.pending.get(key, 0) + 1
        if self.pending[key] == 2:  # pose and reward of the same stamp
            del self.pending[key]
            out = TwistStamped()
            out.header.stamp = msg.header.stamp
            out.twist.linear.x = 1.0
            self.action.publish(out)
            d = DiagnosticArray()
            d.header.stamp = msg.header.stamp
            st = DiagnosticStatus(name=f"agent_{self.i}/learner")
            st.values = [KeyValue(key="td_error", value="0.0"), KeyValue(key="value", value="0.0"),
                         KeyValue(key="mfs", value="36,36"), KeyValue(key="rules", value="1296")]
            d.status = [st]
            self.diag.publish(d)


def _run_bare_world(n: int, steps: int, domain_id: int, agents_in_process: bool) -> float:
    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    world = BareWorld(n, steps, context)
    executor = make_executor(context)
    executor.add_node(world)
    agents: list[Node] = []
    procs: list[subprocess.Popen[bytes]] = []
    if agents_in_process:
        agents = [BareAgent(i, context) for i in range(n)]
        for a in agents:
            executor.add_node(a)
    else:
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id))
        procs = [
            subprocess.Popen([sys.executable, str(HERE), "--bare-agent", str(i)], env=env)
            for i in range(n)
        ]
    try:
        if not spin_until(executor, world.matched, 30):
            raise RuntimeError("bare agents did not match within 30 s")
        world.t0 = time.perf_counter()
        world.publish_step()
        if not spin_until(executor, lambda: world.t_end > 0, 300):
            raise RuntimeError("bare run did not finish")
        return steps / (world.t_end - world.t0)
    finally:
        # Destroy the writers before leaving: a bare world left to the garbage collector kept its
        # transient-local poses alive in this process, and a later run in the same domain id
        # received them (agents holding a 1-pose PoseArray stamped 299.9 s).
        executor.shutdown()
        for node in (world, *agents):
            node.destroy_node()
        for p in procs:
            p.kill()
            p.wait()
        rclpy.try_shutdown(context=context)


def _bare_agent_main(i: int) -> None:
    use_fast_discovery()
    context = Context()
    rclpy.init(context=context, domain_id=int(os.environ["ROS_DOMAIN_ID"]))
    executor = make_executor(context)
    executor.add_node(BareAgent(i, context))
    try:
        while True:
            executor.spin_once(timeout_sec=0.1)
    finally:
        os._exit(0)


def _reader_main(config: str, bag_root: str) -> None:
    """The recorder node with its MCAP writes replaced by no-ops: it subscribes, takes and sorts
    every message as the recorder does, and ends with the run."""
    from rclpy.parameter import Parameter

    from swarm_nf_ros.ros.recorder import RecorderNode

    use_fast_discovery()
    context = Context()
    rclpy.init(context=context, domain_id=int(os.environ["ROS_DOMAIN_ID"]))
    node = RecorderNode(context=context, parameter_overrides=[
        Parameter("config", value=config),  # type: ignore[no-untyped-call]
        Parameter("bag_root", value=bag_root),  # type: ignore[no-untyped-call]
    ])
    node.writer.write = lambda *_args: None  # type: ignore[method-assign]
    executor = make_executor(context)
    executor.add_node(node)
    print("ready", flush=True)
    spin_until(executor, node.done.done, 600)
    os._exit(0)


def _scenario_file(n: int, steps_per_episode: int, tmp: Path) -> Path:
    starts = [[1 + 2 * (i % 16), 1 + 2 * (i // 16)] for i in range(n)]  # rows of 16
    path = tmp / f"bench_{n}.yaml"
    path.write_text(json.dumps({
        "name": f"bench-{n}-agents",
        "world": {"starts": starts, "goals": [{"x": [36, 36], "y": [36, 36]}],
                  "max_steps": steps_per_episode},
        "rewards": {"swarm": n > 1},
    }))
    return path


def _run_system(
    n: int, steps: int, domain_id: int, in_process: bool, tmp: Path, record: bool,
    reader: bool = False, foreground: bool = False, extra: Sequence[str] = (),
    extra_env: dict[str, str] | None = None, source: Path | None = None,
) -> dict[str, float]:
    """One ``swarm-nf run``; ``source``: import swarm_nf_ros from that tree instead (run from
    it, so that ``-m`` finds it before the installed package, and on PYTHONPATH)."""
    per_episode = 500
    episodes = max(1, steps // per_episode)
    kind = ("bag_fg" if foreground else "bag") if record else "reader" if reader else "nobag"
    side = "" if source is None else f"_{source.name}"
    out = tmp / (f"run_{n}_{'inproc' if in_process else 'procs'}_{kind}{len(extra)}{extra_env}"
                 f"{side}")
    shutil.rmtree(out, ignore_errors=True)
    bag = ["--bag-root", str(tmp / "bags")] if record else ["--no-record"]
    scenario = str(_scenario_file(n, per_episode, tmp))
    cmd = [sys.executable, "-m", "swarm_nf_ros.cli", "run", "--config", scenario,
           "--episodes", str(episodes),
           "--out", str(out), "--quiet", *bag, *(["--in-process"] if in_process else []),
           *(["--foreground-recorder"] if foreground else []), *extra]
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), **(extra_env or {}))
    if source is not None:
        env.update(PYTHONPATH=str(source), PYTHONDONTWRITEBYTECODE="1")
    proc = None
    if reader:
        proc = subprocess.Popen(
            [sys.executable, str(HERE), "--reader", scenario, str(tmp / "reader_bags")],
            env=env, stdout=subprocess.PIPE)
        assert proc.stdout is not None
        if proc.stdout.readline().strip() != b"ready":
            raise RuntimeError("the reader did not start")
    try:
        launcher = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, cwd=source)
        memory = _peak_memory(launcher)
        code = launcher.returncode
    finally:
        if proc is not None:
            try:
                proc.wait(30)  # it ends with the run
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
    if code != 0:
        kept = Path(tempfile.mkdtemp(prefix="bench_ros_failed_"))
        shutil.copytree(out, kept / out.name)
        raise RuntimeError(f"run failed (N = {n}, domain {domain_id}); its logs: {kept}")
    result = json.loads((out / "run.json").read_text())
    # From the first episode's start event to the finished event, as the launcher saw them.
    return {"rate": result["steps_per_s"], "startup": result["startup_s"], **memory}


def _vm_hwm_mib(pid: int) -> float | None:
    """A process's peak resident memory so far (VmHWM), MiB; None once it is gone."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024
    except OSError:
        return None
    return None


def _peak_memory(launcher: subprocess.Popen[bytes]) -> dict[str, float]:
    """Until ``launcher`` exits: the peak resident memory of it and of each of its children, MiB
    (``launcher``, ``world``, ``agent`` (the largest agent process), ``recorder``)."""
    peaks: dict[str, float] = {}
    while launcher.poll() is None:
        pids = [launcher.pid]
        try:
            for task in Path(f"/proc/{launcher.pid}/task").iterdir():
                pids += [int(c) for c in (task / "children").read_text().split()]
        except OSError:
            pass
        for pid in pids:
            try:
                cmdline = Path(f"/proc/{pid}/cmdline").read_bytes()
            except OSError:
                continue
            name = ("launcher" if pid == launcher.pid else "agent" if b"agent_node" in cmdline
                    else "world" if b"world_node" in cmdline
                    else "recorder" if b"recorder" in cmdline else "other")
            hwm = _vm_hwm_mib(pid)
            if hwm is not None:
                peaks[name] = max(peaks.get(name, 0.0), hwm)
        time.sleep(0.25)
    return peaks


def _cpu_times() -> tuple[int, int] | None:
    """(steal, total) jiffies of the whole machine; None where there is no /proc/stat."""
    ticks = cpu_ticks()
    return None if ticks is None else (ticks[7], sum(ticks))


def _steal(before: tuple[int, int] | None) -> str:
    """The share of CPU time the hypervisor took from this machine since ``before``."""
    after = _cpu_times()
    if before is None or after is None or after[1] == before[1]:
        return "-"
    return f"{(after[0] - before[0]) / (after[1] - before[1]):.0%}"


def _system_only(args: argparse.Namespace, base_domain: int) -> int:
    """``--system-only``: per N and mode, the system's steps/s, start-up to the first step and
    each process's peak memory, as ratios to N = 1 of the same mode."""
    k_diag = args.diagnostics_every
    print(f"{'N':>3} {'mode':>11} {'steps/s':>8} {'vs N=1':>7} {'start-up s':>11} "
          f"{'launcher MiB':>13} {'world MiB':>10} {'agent MiB':>10} {'total MiB':>10} "
          f"{'steal':>6}" + (f" {f'diag/{k_diag}':>8} {'ratio':>6}" if k_diag else "")
          + (f" {'obj poses':>9} {'x':>5}" if args.pose_baseline else ""))
    rows = []
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        k = 0
        first: dict[bool, float] = {}
        for n in (int(x) for x in args.agents.split(",")):
            for in_process in (True, False):
                runs, fewer, objects = [], [], []
                times = _cpu_times()
                for _ in range(args.repeat):
                    k += 1
                    runs.append(_run_system(n, args.steps, base_domain + k % 100, in_process,
                                            tmp, False))
                    if k_diag:  # the same run, diagnostics after every k_diag-th update only
                        k += 1
                        fewer.append(_run_system(
                            n, args.steps, base_domain + k % 100, in_process, tmp, False,
                            extra=["--diagnostics-every", str(k_diag)])["rate"])
                    if args.pose_baseline:  # the same run, poses deserialized by rclpy
                        k += 1
                        objects.append(_run_system(
                            n, args.steps, base_domain + k % 100, in_process, tmp, False,
                            extra_env={"SWARM_NF_POSES": "messages"})["rate"])
                rate = statistics.median(r["rate"] for r in runs)
                first.setdefault(in_process, rate)
                mem = {key: max(r.get(key, 0.0) for r in runs)
                       for key in ("launcher", "world", "agent")}
                total = mem["launcher"] + (0 if in_process else mem["world"] + n * mem["agent"])
                mode = "one process" if in_process else "processes"
                row = (f"{n:>3} {mode:>11} {rate:>8.0f} {rate / first[in_process]:>7.2f} "
                       f"{statistics.median(r['startup'] for r in runs):>11.2f} "
                       f"{mem['launcher']:>13.0f} "
                       + (f"{'-':>10} {'-':>10}" if in_process
                          else f"{mem['world']:>10.0f} {mem['agent']:>10.0f}")
                       + f" {total:>10.0f} {_steal(times):>6}"
                       + (f" {statistics.median(fewer):>8.0f} "
                          f"{statistics.median(fewer) / rate:>6.2f}" if fewer else "")
                       + (f" {statistics.median(objects):>9.0f} "
                          f"{rate / statistics.median(objects):>5.2f}" if objects else ""))
                rows.append(row)
                print(row, flush=True)
    print("obj poses: the same runs with the agents' poses deserialized into rclpy messages "
          "(SWARM_NF_POSES=messages), the way before the agents read them from the bytes; "
          "x: steps/s / obj poses")
    print("diag/K: the same runs with --diagnostics-every K (ratio: its rate / steps/s)")
    print("steps/s: median of the runs; memory: peak resident (VmHWM) of each process, the "
          "largest over the runs (agent: the largest agent process); total: launcher + world + "
          "N x agent (in one process: the launcher holds every node)")
    remove_stale_shm()
    return 0


def _table(args: argparse.Namespace, tmp: Path, base_domain: int, tree: Path | None,
           short: str) -> None:
    """The main table (and, with ``tree``, REV's system and +bag columns)."""
    print(f"lockstep world steps/s, {args.steps} steps each, median of {args.repeat} interleaved "
          f"runs, {os.cpu_count()} cores, executor {os.environ.get('SWARM_NF_EXECUTOR', 'events')}"
          + (f"; REV = {short} ({args.against})" if tree is not None else ""))
    print(f"{'N':>3} {'mode':>11} {'bare':>7} {'system':>7} {'sys/bare':>9} {'+reader':>8} "
          f"{'cost':>5} {'+bag':>7} {'bag cost':>9} {'cost range':>11} {'+bag fg':>7} {'cost':>5} "
          f"{'start-up s':>11} {'steal':>6}"
          + (f" {'REV sys':>8} {'REV +bag':>9} {'REV cost':>9}" if tree is not None else ""))
    k = 0

    def one(n: int, in_process: bool, record: bool, **kind: Any) -> dict[str, float]:
        """One system run on a domain of its own."""
        nonlocal k
        k += 1
        return _run_system(n, args.steps, base_domain + k % 100, in_process, tmp, record, **kind)

    for n in (int(x) for x in args.agents.split(",")):
        for in_process in (True, False):
            bare, system, read, bagged, fg, startup = [], [], [], [], [], []
            rev_system, rev_bagged = [], []
            times = _cpu_times()
            for _ in range(args.repeat):
                k += 1
                bare.append(_run_bare_world(n, args.steps, base_domain + k % 100, in_process))
                run = one(n, in_process, False)
                system.append(run["rate"])
                startup.append(run["startup"])
                if tree is not None:
                    rev_system.append(one(n, in_process, False, source=tree)["rate"])
                if not in_process:
                    read.append(one(n, in_process, False, reader=True)["rate"])
                bagged.append(one(n, in_process, True)["rate"])
                if tree is not None:
                    rev_bagged.append(one(n, in_process, True, source=tree)["rate"])
                if not in_process:
                    fg.append(one(n, in_process, True, foreground=True)["rate"])
            costs = [1 - b / s for b, s in zip(bagged, system)]  # pairs measured back to back
            mode = "one process" if in_process else "processes"
            sys_rate, bag_rate = statistics.median(system), statistics.median(bagged)
            reader_cols = (f"{statistics.median(read):>8.0f} "
                           f"{1 - statistics.median(read) / sys_rate:>5.0%}" if read else
                           f"{'-':>8} {'-':>5}")
            fg_rate = statistics.median(fg) if fg else None
            fg_cols = (f"{fg_rate:>7.0f} {1 - fg_rate / sys_rate:>5.0%}"
                       if fg_rate is not None else f"{'-':>7} {'-':>5}")
            rev_cols = ""
            if tree is not None:
                rev_sys, rev_bag = statistics.median(rev_system), statistics.median(rev_bagged)
                rev_cols = f" {rev_sys:>8.0f} {rev_bag:>9.0f} {1 - rev_bag / rev_sys:>9.0%}"
            print(f"{n:>3} {mode:>11} {statistics.median(bare):>7.0f} {sys_rate:>7.0f} "
                  f"{sys_rate / statistics.median(bare):>9.2f} {reader_cols} {bag_rate:>7.0f} "
                  f"{1 - bag_rate / sys_rate:>8.0%} {min(costs):>5.0%}..{max(costs):<4.0%} "
                  f"{fg_cols} {statistics.median(startup):>11.2f} {_steal(times):>6}{rev_cols}",
                  flush=True)
    print("system: world + agents, no bag; +reader (processes): the same beside the recorder "
          "node with its MCAP writes made no-ops, in its own process (cost: 1 - median(+reader) "
          "/ median(system)); +bag: the same run recorded by the recorder node;")
    print("bag cost: 1 - median(+bag) / median(system); cost range: over the back-to-back pairs;")
    print("(as processes the recorder runs in SCHED_IDLE once matched while it keeps up, and the "
          "world waits for it when it falls 90 steps behind); +bag fg: the same with "
          "--foreground-recorder (normal priority), its cost against median(system)")
    if tree is not None:
        print(f"REV sys, REV +bag: the system and +bag runs with {short}'s code, interleaved with "
              "the others; REV cost: 1 - median(REV +bag) / median(REV sys)")
    print("steal: the share of the machine's CPU time its hypervisor took during the row "
          "(/proc/stat); rates fall with it")
    print("targets: system/bare >= 0.60; bag cost <= 20%; start-up to the first step <= 3 s "
          "with 8 agent processes")


def _check_source(tree: Path) -> None:
    """Refuse to go on unless PYTHONPATH=tree imports swarm_nf_ros from the tree."""
    out = subprocess.run(
        [sys.executable, "-c", "import swarm_nf_ros; print(swarm_nf_ros.__file__)"],
        env=dict(os.environ, PYTHONPATH=str(tree), PYTHONDONTWRITEBYTECODE="1"),
        capture_output=True, text=True, check=False, cwd=tree)
    where = Path(out.stdout.strip() or "?").resolve()
    if out.returncode != 0 or not where.is_relative_to(tree.resolve()):
        raise SystemExit(f"ERROR: --against: imported swarm_nf_ros from {where}, not {tree}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=3000, help="lockstep steps per measurement")
    parser.add_argument("--agents", default="1,2,4,8,16,32", help="agent counts")
    parser.add_argument("--system-only", action="store_true",
                        help="only the system's rate, start-up and memory (no bare, reader or "
                        "bag runs)")
    parser.add_argument("--repeat", type=int, default=3,
                        help="measurements of each kind, interleaved; the medians are printed")
    parser.add_argument("--diagnostics-every", type=int, metavar="K",
                        help="with --system-only: also each run with --diagnostics-every K, "
                        "and its rate against the run with diagnostics after every update")
    parser.add_argument("--pose-baseline", action="store_true",
                        help="with --system-only: also each run with the poses deserialized by "
                        "rclpy (SWARM_NF_POSES=messages), and the rate against it")
    parser.add_argument("--against", metavar="REV",
                        help="also the system and +bag runs with REV's code, interleaved")
    parser.add_argument("--bare-agent", type=int, help=argparse.SUPPRESS)
    parser.add_argument("--reader", nargs=2, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.bare_agent is not None:
        _bare_agent_main(args.bare_agent)
        return 0
    if args.reader is not None:
        _reader_main(*args.reader)
        return 0
    use_fast_discovery()
    base_domain = 110 + os.getpid() % 20
    if args.system_only:
        return _system_only(args, base_domain)
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        tree: Path | None = None
        short = ""
        if args.against:
            tree, short = _worktree(args.against, tmp)
        try:
            if tree is not None:
                _check_source(tree)
            _table(args, tmp, base_domain, tree, short)
        finally:
            if tree is not None:
                subprocess.run(["git", "-C", str(HERE.parents[1]), "worktree", "remove",
                                "--force", str(tree)], check=False)
    remove_stale_shm()  # the bare agents' segments (they end with os._exit)
    return 0


if __name__ == "__main__":
    code = main()
    sys.stdout.flush()
    os._exit(code)  # no DDS teardown while peers vanish (see swarm_nf_ros.ros.runtime)
