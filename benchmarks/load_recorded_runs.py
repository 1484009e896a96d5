"""Does a recorded run of ``make run``'s scenario lose messages when load arrives mid-run?

Each run is ``swarm-nf run --scenario paper-b-swarm --set world.max_steps=400 --episodes E``
(as processes, recorded, ``--no-eval``) on a ROS domain of its own, started once the machine is
idle (under ``--idle`` of its CPU busy over 2 s; it waits up to ``--idle-wait`` s, and says so
if it never is). At a time drawn between ``--load-from`` and ``--load-to`` seconds after the start
(seeded, printed), busy loops start and run until the run has ended: ``2@10`` is two loops at
nice 10, ``4@0`` four at nice 0. Every kind of ``--kinds`` is run ``--runs`` times, the kinds
alternating.

Per run it prints the exit status, the messages the recorder says it lost (the bag's
``swarm_nf.lost_messages``), the messages missing from the bag counted against what the run
sent (per topic, from run.json and the bag's episode events: a pose and a /clock per state, a
reward per state an agent travels, an action and a diagnostics per move, the arena and the
frames of /swarm/markers every 10 steps and at each episode's end, the episode events), the
duration and the machine's load average at the end; then a summary per kind. The exit code is 1
if any run failed or missed a message. docs/bags.md quotes its figures.

    python benchmarks/load_recorded_runs.py                       # 5 + 5 runs of 300 trials
    python benchmarks/load_recorded_runs.py --runs 1 --episodes 40 --load-from 5 --load-to 10
"""

from __future__ import annotations

import argparse
import json
import os
import random
import subprocess
import sys
import tempfile
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

from swarm_nf_ros.bag.commands import episodes as bag_episodes
from swarm_nf_ros.bag.reader import BagReader
from swarm_nf_ros.ros.launch import cpu_ticks
from swarm_nf_ros.ros.names import (
    CLOCK,
    EPISODE,
    MARKERS,
    POSES,
    action_topic,
    diagnostics_topic,
    reward_topic,
)

MARKER_EVERY = 10
"""The world's default marker_every (the script does not change it)."""


@dataclass(frozen=True)
class Kind:
    loops: int
    nice: int

    @property
    def name(self) -> str:
        return f"{self.loops}@{self.nice}"


def _kinds(text: str) -> list[Kind]:
    kinds = []
    for part in text.split(","):
        loops, _, nice = part.partition("@")
        try:
            kinds.append(Kind(int(loops), int(nice or 0)))
        except ValueError:
            raise SystemExit(f"ERROR: --kinds: {part!r} is not LOOPS@NICE") from None
    return kinds


def _busy(seconds: float) -> float | None:
    before = cpu_ticks()
    time.sleep(seconds)
    after = cpu_ticks()
    if before is None or after is None or sum(after) <= sum(before):
        return None
    idle = after[3] + after[4] - before[3] - before[4]
    return 1.0 - idle / (sum(after) - sum(before))


def _wait_idle(limit: float, wait_s: float) -> str:
    """Until less than ``limit`` of the CPU is busy over 2 s (at most ``wait_s``)."""
    end = time.monotonic() + wait_s
    while True:
        busy = _busy(2.0)
        if busy is None:
            return "busy unknown"
        if busy < limit:
            return f"{busy:.0%} busy"
        if time.monotonic() > end:
            return f"{busy:.0%} busy (NOT IDLE)"


def expected_counts(run: dict[str, object], bag: Path, n_agents: int) -> Counter[str]:
    """What the run sent, per topic: from run.json's episodes and the arrivals the bag's
    episode events name."""
    rows = {r.episode: r for r in bag_episodes(bag)[0]}
    want: Counter[str] = Counter()
    episodes = run["episodes"]
    assert isinstance(episodes, list)
    for e in episodes:
        steps, timeouts = int(e["steps"]), int(e["timeouts"])
        row = rows.get(int(e["episode"]))
        arrivals = list(row.arrivals) if row is not None else [None] * n_agents
        want[POSES] += steps + 1
        want[CLOCK] += steps + 1
        want[MARKERS] += 1 + steps // MARKER_EVERY + 1 + (1 if steps % MARKER_EVERY else 0)
        want[EPISODE] += 2 + sum(a is not None for a in arrivals)
        for i in range(n_agents):
            moves = arrivals[i] if arrivals[i] is not None else steps
            want[reward_topic(i)] += moves + 1
            want[action_topic(i)] += moves
            want[diagnostics_topic(i)] += moves
        want["timeouts"] += timeouts  # actions counted as stay: never sent
    want[EPISODE] += 1  # the run's end
    return want


def _measure(bag: Path, out: Path, n_agents: int) -> tuple[int, dict[str, int], dict[str, int]]:
    """(messages lost as the recorder counted them, its counts per topic, missing per topic)."""
    lost: dict[str, int] = {}
    meta_file = bag / "metadata.yaml"
    if meta_file.is_file():
        import yaml

        meta = yaml.safe_load(meta_file.read_text())["rosbag2_bagfile_information"]
        lost = json.loads(meta.get("custom_data", {}).get("swarm_nf.lost_messages", "{}"))
    run = json.loads((out / "run.json").read_text())
    got: Counter[str] = Counter(msg.topic for msg in BagReader(bag).messages())
    want = expected_counts(run, bag, n_agents)
    timeouts = want.pop("timeouts")
    missing = {t: want[t] - got.get(t, 0) for t in want if want[t] != got.get(t, 0)}
    if timeouts:  # an action that timed out was never sent, nor its diagnostics
        for i in range(n_agents):
            for topic in (action_topic(i), diagnostics_topic(i)):
                if missing.get(topic, 0) > 0:
                    missing[topic] = max(0, missing[topic] - timeouts)
        missing = {t: k for t, k in missing.items() if k}
    return sum(lost.values()), lost, missing


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5, help="runs of each kind")
    parser.add_argument("--episodes", type=int, default=300)
    parser.add_argument("--kinds", default="2@10,4@0", help="LOOPS@NICE,...")
    parser.add_argument("--load-from", type=float, default=15.0, help="seconds after the start")
    parser.add_argument("--load-to", type=float, default=60.0)
    parser.add_argument("--seed", type=int, default=0, help="of the load's start times")
    parser.add_argument("--idle", type=float, default=0.25,
                        help="the share of the CPU busy under which the machine counts as idle")
    parser.add_argument("--idle-wait", type=float, default=300.0)
    parser.add_argument("--domain", type=int, default=80, help="first ROS domain id")
    parser.add_argument("--keep", type=Path, help="keep the runs and bags here")
    args = parser.parse_args(argv)
    kinds = _kinds(args.kinds)
    rng = random.Random(args.seed)
    n_agents = 2  # paper-b-swarm
    print(f"{args.runs} run(s) of each of {', '.join(k.name for k in kinds)}: paper-b-swarm, "
          f"{args.episodes} trials, cap 400, load from {args.load_from:g}-{args.load_to:g} s, "
          f"{os.cpu_count()} cores", flush=True)
    results: dict[str, list[tuple[int, int, int, float]]] = {k.name: [] for k in kinds}
    with tempfile.TemporaryDirectory() as tmp_name:
        root = args.keep or Path(tmp_name)
        root.mkdir(parents=True, exist_ok=True)
        for k in range(args.runs * len(kinds)):
            kind = kinds[k % len(kinds)]
            at = rng.uniform(args.load_from, args.load_to)
            name = f"r{k}-{kind.name.replace('@', 'at')}"
            state = _wait_idle(args.idle, args.idle_wait)
            env = dict(os.environ, ROS_DOMAIN_ID=str(args.domain + k % 20))
            out, bags = root / name, root / "bags"
            t0 = time.monotonic()
            run = subprocess.Popen(
                [sys.executable, "-m", "swarm_nf_ros.cli", "run", "--scenario", "paper-b-swarm",
                 "--episodes", str(args.episodes), "--set", "world.max_steps=400",
                 "--bag-root", str(bags), "--bag-name", name, "--quiet", "--no-eval",
                 "--out", str(out)],
                env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
            loops: list[subprocess.Popen[bytes]] = []
            try:
                while run.poll() is None:
                    if not loops and time.monotonic() - t0 >= at:
                        loops = [subprocess.Popen(
                            [sys.executable, "-c", "while True: pass"],
                            preexec_fn=lambda nice=kind.nice: os.nice(nice))  # type: ignore
                            for _ in range(kind.loops)]
                    time.sleep(0.1)
                _, stderr = run.communicate()
            finally:
                for loop in loops:
                    loop.kill()
                    loop.wait()
                if run.poll() is None:
                    run.kill()
                    run.wait()
            duration = time.monotonic() - t0
            load = os.getloadavg()[0]
            started = "load at {:.0f} s".format(at) if loops else "ended before the load"
            try:
                lost, per_topic, missing = _measure(bags / name, out, n_agents)
            except (OSError, ValueError, KeyError) as exc:
                lost, per_topic, missing = -1, {}, {"(unreadable)": 1}
                stderr += f"\n{exc}"
            results[kind.name].append((run.returncode, lost, sum(missing.values()), duration))
            why = [line for line in stderr.splitlines() if line.startswith("ERROR")]
            print(f"{name}: {state} at the start, {started}; exit {run.returncode}, lost {lost}"
                  + (f" {per_topic}" if per_topic else "")
                  + f", missing {sum(missing.values())}" + (f" {missing}" if missing else "")
                  + f", {duration:.0f} s, load average {load:.1f} at the end"
                  + (f"; {why[-1]}" if why else ""), flush=True)
    bad = 0
    for name, rows in results.items():
        codes = Counter(code for code, _, _, _ in rows)
        durations = sorted(d for _, _, _, d in rows)
        lost = sum(max(0, x) for _, x, _, _ in rows)
        missing = sum(m for _, _, m, _ in rows)
        failed = sum(1 for code, x, m, _ in rows if code != 0 or x != 0 or m != 0)
        bad += failed
        print(f"{name}: {len(rows)} run(s), exit {dict(codes)}, {lost} lost, {missing} missing, "
              f"{failed} failed; duration {durations[0]:.0f}-{durations[-1]:.0f} s")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
