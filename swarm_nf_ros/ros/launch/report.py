"""What a launched run did: its record followed from the world's events file (:class:`RunLog`),
and ``run.json`` (:class:`RunReport`) with the outcome printed and turned into the exit code."""

from __future__ import annotations

import dataclasses
import json
import signal
import sys
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from swarm_nf_ros.errors import describe_os_error
from swarm_nf_ros.progress import Progress, episode_progress
from swarm_nf_ros.ros.events import (
    AgentBack,
    EpisodeEnded,
    EpisodeRecord,
    EpisodeStarted,
    Event,
    EventFileReader,
    RunAborted,
    RunFinished,
)
from swarm_nf_ros.ros.launch.options import LaunchOptions, events_file, report_file

__all__ = [
    "EventsRecord", "RunLog", "RunReport", "describe_exit", "finish", "recorder_failure",
    "write_run_report",
]


class RunLog:
    """What the launcher learns of a run from its episode events: every episode's record, how
    the run ended, and when it started and ended (for the lockstep rate)."""

    def __init__(self, progress: Progress | None = None) -> None:
        self.records: list[EpisodeRecord] = []
        self.final: RunFinished | RunAborted | None = None
        self.first_step_at: float | None = None
        self.final_at: float | None = None
        self.progress = progress
        self.backs: list[AgentBack] = []
        """The world's ``back`` events: new agent processes it went on with (``respawn``)."""

    def on_event(self, event: Event, now: float) -> None:
        if isinstance(event, EpisodeStarted):
            if self.first_step_at is None:
                self.first_step_at = now
        elif isinstance(event, EpisodeEnded):
            self.records.append(event.record)
            if self.progress is not None:
                self.progress.episode_done(event.record.steps)
        elif isinstance(event, (RunFinished, RunAborted)):
            self.final = event
            self.final_at = now
        elif isinstance(event, AgentBack):
            self.backs.append(event)

    def steps_per_s(self) -> float | None:
        """Lockstep steps per wall second, from the first episode start to the end event."""
        if self.first_step_at is None or self.final_at is None:
            return None
        elapsed = self.final_at - self.first_step_at
        return round(sum(r.steps for r in self.records) / elapsed, 1) if elapsed > 0 else None

    def close(self) -> None:
        if self.progress is not None:
            self.progress.close()


class EventsRecord:
    """Follows the world's ``events_file`` into a :class:`RunLog` (the run's record)."""

    def __init__(self, opts: LaunchOptions) -> None:
        exp = opts.scenario.experiment
        self.reader = EventFileReader(events_file(opts))
        self.log = RunLog(episode_progress(exp.episodes, opts.scenario.name)
                          if opts.progress else None)

    def follow(self) -> bool:
        """Take what the world has written since; False (a predicate that spins on)."""
        for t, _ns, event in self.reader.read():
            self.log.on_event(event, t)
        return False

    def close(self) -> RunLog:
        self.follow()
        self.log.close()
        if self.reader.bad:
            print(f"{self.reader.path}: {self.reader.bad} line(s) that are not episode events "
                  "skipped", file=sys.stderr)
        return self.log


@dataclass(frozen=True)
class RunReport:
    """``run.json``: how a launched run went."""

    scenario: str
    mode: Literal["processes", "in-process"]
    domain_id: int
    episodes: tuple[EpisodeRecord, ...]
    end: str
    """``finished``, ``aborted``, or ``none`` when the world announced neither."""
    error: str | None
    """Why the world aborted the run (or why the launcher stopped it: its recorder died)."""
    startup_s: float | None
    """From the launch to the first episode's start."""
    wall_s: float
    steps_per_s: float | None
    """Lockstep steps per wall second, from the first start to the end."""
    exit: Mapping[str, int | None]
    """Each node's exit status (negative: killed by that signal; None: never ended)."""
    bag: str | None
    foreign_publishers: tuple[str, ...] = ()
    """Every foreign publisher a node saw (with ``--allow-foreign-publishers`` the run went on)."""
    refused: Mapping[str, Mapping[str, int]] = field(default_factory=dict)
    """Per node, the messages it refused per topic (content checks at the boundary)."""
    restarts: tuple[Mapping[str, Any], ...] = ()
    """With ``--respawn``: each new agent process (swarm_nf_ros.ros.respawn.Restart)."""

    def as_json(self) -> dict[str, Any]:
        episodes = [{"episode": r.episode, "steps": r.steps, "capped": r.capped,
                     "timeouts": r.timeouts} for r in self.episodes]
        return {**{f.name: getattr(self, f.name) for f in dataclasses.fields(self)},
                "episodes": episodes, "exit": dict(self.exit),
                "foreign_publishers": list(self.foreign_publishers),
                "refused": {k: dict(v) for k, v in self.refused.items()}}


def write_run_report(path: Path, report: RunReport) -> None:
    """Write ``run.json``."""
    path.write_text(json.dumps(report.as_json(), indent=1))


def _guard_reports(
    opts: LaunchOptions, nodes: Mapping[str, int | None]
) -> tuple[tuple[str, ...], dict[str, dict[str, int]]]:
    """What every node's publisher guard reported (``logs/<node>.guard.json``): the foreign
    publishers, each once, and the refused messages per node and topic."""
    foreign: dict[str, None] = {}
    refused: dict[str, dict[str, int]] = {}
    for node in nodes:
        try:
            data = json.loads(report_file(opts, node).read_text())
        except (OSError, ValueError):
            continue
        for line in data.get("foreign_publishers", []):
            foreign[str(line)] = None
        counts = {str(k): int(v) for k, v in data.get("refused", {}).items() if v}
        if counts:
            refused[node] = counts
    return tuple(foreign), refused


def describe_exit(code: int | None) -> str:
    if code is None:
        return "still running"
    if code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit {code}"


def _recorder_said(log: Path, code: int | None) -> str:
    """Why the recorder failed: the one line it printed (messages lost, a full disk), else
    its exit status."""
    try:
        lines = log.read_text(errors="replace").splitlines()
    except OSError:
        lines = []
    said = [line.removeprefix("ERROR: ") for line in lines if line.startswith("ERROR: recorder: ")]
    return said[-1] if said else f"recorder failed ({describe_exit(code)}); log: {log}"


def recorder_failure(log: Path, code: int | None) -> str:
    """Why the recorder ended mid-run."""
    return f"{_recorder_said(log, code)}; the run was stopped"


def finish(
    opts: LaunchOptions,
    log: RunLog,
    codes: Mapping[str, int | None],
    domain_id: int,
    t0: float,
    interrupted: bool,
    failure: str | None = None,
    restarts: tuple[Mapping[str, Any], ...] = (),
) -> int:
    """Write run.json and print the outcome; ``failure``: why the launcher stopped the run.
    Returns the launch's exit code."""
    wall_s = round(time.monotonic() - t0, 3)
    foreign, refused = _guard_reports(opts, codes)
    final = log.final
    report = RunReport(
        scenario=opts.scenario.name,
        mode="in-process" if opts.in_process else "processes",
        domain_id=domain_id,
        episodes=tuple(log.records),
        end="none" if final is None else final.kind.value,
        error=final.error if isinstance(final, RunAborted) else failure,
        startup_s=None if log.first_step_at is None else round(log.first_step_at - t0, 3),
        wall_s=wall_s,
        steps_per_s=log.steps_per_s(),
        exit=dict(codes),
        bag=None if opts.bag_root is None else str(opts.bag_root / opts.bag_name),
        foreign_publishers=foreign,
        refused=refused,
        restarts=restarts,
    )
    try:
        write_run_report(opts.out_dir / "run.json", report)
    except OSError as exc:
        print(f"ERROR: cannot write {opts.out_dir / 'run.json'}: {describe_os_error(exc)}",
              file=sys.stderr)
        return 1
    failed = {n: c for n, c in codes.items() if c != 0}
    steps = [r.steps for r in report.episodes]
    print(f"{len(steps)} episode(s) in {wall_s:.1f} s; last steps: {steps[-5:]}")
    print(f"wrote {opts.out_dir / 'run.json'}" + (f"; bag {report.bag}" if report.bag else ""))
    if foreign and opts.allow_foreign_publishers:
        print(f"tolerated {len(foreign)} foreign publisher(s) (--allow-foreign-publishers): "
              f"{foreign[0]}" + (" ..." if len(foreign) > 1 else ""))
    if interrupted:
        print("ERROR: interrupted; every node was stopped", file=sys.stderr)
        return 130
    if failure is not None:  # the nodes stopped for it are in run.json's exit
        print(f"ERROR: {failure}", file=sys.stderr)
        return 1
    if report.error:
        print(f"ERROR: world: {report.error}", file=sys.stderr)
    for name, code in failed.items():
        node_log = opts.out_dir / "logs" / (name + ".log")
        print("ERROR: " + (_recorder_said(node_log, code) if name == "recorder" else
                           f"{name} failed ({describe_exit(code)}); log: {node_log}"),
              file=sys.stderr)
    return 1 if failed or report.error else 0
