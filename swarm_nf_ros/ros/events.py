"""The episode events of ``/swarm/episode`` as typed records, and their one codec. No rclpy.

On the wire an event is a ``diagnostic_msgs/DiagnosticArray`` whose first status has the event's
kind as its message and the details as string key-values (the topic table in README.md). The world
sends them, the agents, the recorder and the launcher's monitor follow them, and the bag tools
read them back from a recording; all of them go through :func:`encode_event` and
:func:`decode_event` (:mod:`swarm_nf_ros.ros.convert` wraps them for rclpy messages), so a key or
a spelling lives in one place.

The world also writes every event it sends into its ``events_file``, one JSON line each with its
time (:func:`event_line`). That file is the run's record: ``swarm-nf run`` builds run.json from it
(:class:`EventFileReader`), never from what arrives on the topic, where any node may publish.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from enum import StrEnum
from typing import ClassVar

from swarm_nf_ros.errors import SwarmNfError

__all__ = [
    "AgentArrived",
    "AgentBack",
    "AgentMissing",
    "EpisodeEnded",
    "EpisodeRecord",
    "EpisodeStarted",
    "Event",
    "EventError",
    "EventFileReader",
    "EventKind",
    "RunAborted",
    "RunFinished",
    "decode_event",
    "encode_event",
    "event_line",
    "shown",
]


class EventError(SwarmNfError, ValueError):
    """An episode event that is not one this project sends (unknown kind, missing or bad key)."""


class EventKind(StrEnum):
    """The status message of an episode event."""

    START = "start"
    ARRIVAL = "arrival"
    END = "end"
    FINISHED = "finished"
    ABORTED = "aborted"
    MISSING = "missing"
    BACK = "back"


@dataclass(frozen=True)
class EpisodeRecord:
    """What the world reports of one episode."""

    episode: int
    """1-based episode number."""
    steps: int
    """Steps the episode took (the step cap if ``capped``)."""
    capped: bool
    """Some agent had not arrived when the episode was cut at ``world.max_steps``."""
    arrivals: tuple[int | None, ...]
    """Per agent, the step on which it arrived; None if it never did."""
    timeouts: int
    """Actions that did not come within ``action_timeout`` and counted as stay."""


@dataclass(frozen=True)
class EpisodeStarted:
    kind: ClassVar[EventKind] = EventKind.START
    episode: int
    step: int = 0


@dataclass(frozen=True)
class AgentArrived:
    kind: ClassVar[EventKind] = EventKind.ARRIVAL
    episode: int
    agent: int
    step: int


@dataclass(frozen=True)
class EpisodeEnded:
    kind: ClassVar[EventKind] = EventKind.END
    record: EpisodeRecord


@dataclass(frozen=True)
class RunFinished:
    kind: ClassVar[EventKind] = EventKind.FINISHED
    episodes: int
    steps: int
    """The world's global step counter at the end (sim time / step period)."""


@dataclass(frozen=True)
class RunAborted:
    kind: ClassVar[EventKind] = EventKind.ABORTED
    error: str
    episode: int


@dataclass(frozen=True)
class AgentMissing:
    """Under ``respawn``: the agent's process is gone (its action writer lost its liveliness);
    the world holds the lockstep at ``step`` until it is back."""

    kind: ClassVar[EventKind] = EventKind.MISSING
    episode: int
    agent: int
    step: int
    wait_s: float = 0.0
    """How long the world waits for it at most (its ``start_timeout``): the world is silent
    meanwhile, and the other nodes' ``world_timeout`` counts from the end of that wait."""


@dataclass(frozen=True)
class AgentBack:
    """Under ``respawn``: a new process of the agent has joined (its ``returns``-th); the world
    goes on from ``step``, stamped ``ns``. ``acting``: the world waits for its action on that
    step (else its next step is the next reward it gets)."""

    kind: ClassVar[EventKind] = EventKind.BACK
    episode: int
    agent: int
    step: int
    ns: int
    returns: int
    acting: bool
    held_s: float
    """Wall seconds the lockstep had stood at ``step`` when the new process joined."""


Event = (EpisodeStarted | AgentArrived | EpisodeEnded | RunFinished | RunAborted | AgentMissing
         | AgentBack)
"""Every event the world announces; ``RunFinished`` and ``RunAborted`` end the run."""


def _arrivals_text(arrivals: tuple[int | None, ...]) -> str:
    return ",".join("" if a is None else str(a) for a in arrivals)


def encode_event(event: Event) -> tuple[EventKind, dict[str, str]]:
    """The event's kind and its key-values as the wire carries them."""
    values: dict[str, object]
    match event:
        case EpisodeStarted(episode=episode, step=step):
            values = {"episode": episode, "step": step}
        case AgentArrived(episode=episode, agent=agent, step=step):
            values = {"episode": episode, "agent": agent, "step": step}
        case EpisodeEnded(record=r):
            values = {"episode": r.episode, "steps": r.steps, "capped": r.capped,
                      "arrivals": _arrivals_text(r.arrivals), "timeouts": r.timeouts}
        case RunFinished(episodes=episodes, steps=steps):
            values = {"episodes": episodes, "steps": steps}
        case RunAborted(error=error, episode=episode):
            values = {"error": error, "episode": episode}
        case AgentMissing(episode=episode, agent=agent, step=step, wait_s=wait_s):
            values = {"episode": episode, "agent": agent, "step": step, "wait_s": f"{wait_s:g}"}
        case AgentBack():
            values = {"episode": event.episode, "agent": event.agent, "step": event.step,
                      "ns": event.ns, "returns": event.returns, "acting": event.acting,
                      "held_s": f"{event.held_s:.3f}"}
    return event.kind, {k: str(v) for k, v in values.items()}


def shown(text: str, limit: int = 40) -> str:
    """A value from a message, for an error: quoted, and cut (with its length) when long, so that
    a foreign message is never logged whole."""
    if len(text) <= limit:
        return repr(text)
    return f"{text[:limit]!r}... ({len(text)} characters)"


class _Values:
    """Typed reads of an event's key-values; each failure names the event and the key."""

    def __init__(self, kind: str, values: Mapping[str, str]) -> None:
        self._kind = kind
        self._values = values

    def text(self, key: str) -> str:
        try:
            return self._values[key]
        except KeyError:
            raise EventError(f"{self._kind} event: no key {key!r}") from None

    def integer(self, key: str) -> int:
        value = self.text(key)
        try:
            return int(value)
        except ValueError:
            raise EventError(
                f"{self._kind} event: {key} is not an integer: {shown(value)}") from None

    def number(self, key: str) -> float:
        value = self.text(key)
        try:
            return float(value)
        except ValueError:
            raise EventError(
                f"{self._kind} event: {key} is not a number: {shown(value)}") from None

    def flag(self, key: str) -> bool:
        value = self.text(key)
        if value not in ("True", "False"):
            raise EventError(f"{self._kind} event: {key} is not True or False: {shown(value)}")
        return value == "True"

    def arrivals(self, key: str) -> tuple[int | None, ...]:
        value = self.text(key)
        try:
            return tuple(int(a) if a else None for a in value.split(","))
        except ValueError:
            raise EventError(
                f"{self._kind} event: {key} is not a list of steps: {shown(value)}") from None


_KEYS: dict[str, frozenset[str]] = {
    EventKind.START: frozenset({"episode", "step"}),
    EventKind.ARRIVAL: frozenset({"episode", "agent", "step"}),
    EventKind.END: frozenset({"episode", "steps", "capped", "arrivals", "timeouts"}),
    EventKind.FINISHED: frozenset({"episodes", "steps"}),
    EventKind.ABORTED: frozenset({"error", "episode"}),
}


def decode_event(kind: str, values: Mapping[str, str]) -> Event:
    """The event a status message ``kind`` with ``values`` describes; raises
    :class:`EventError` for anything else (an unknown kind, a key too many or too few)."""
    extra = set(values) - _KEYS.get(kind, set(values))
    if extra:
        keys = ", ".join(map(shown, sorted(extra)[:5]))
        raise EventError(f"{kind} event: unknown key(s) {keys}"
                         + (f" and {len(extra) - 5} more" if len(extra) > 5 else ""))
    if len(kind) > 40:
        raise EventError(f"not an episode event: {shown(kind)}")
    v = _Values(kind, values)
    if kind == EventKind.START:
        return EpisodeStarted(v.integer("episode"), v.integer("step"))
    if kind == EventKind.ARRIVAL:
        return AgentArrived(v.integer("episode"), v.integer("agent"), v.integer("step"))
    if kind == EventKind.END:
        return EpisodeEnded(EpisodeRecord(
            episode=v.integer("episode"), steps=v.integer("steps"), capped=v.flag("capped"),
            arrivals=v.arrivals("arrivals"), timeouts=v.integer("timeouts"),
        ))
    if kind == EventKind.FINISHED:
        return RunFinished(v.integer("episodes"), v.integer("steps"))
    if kind == EventKind.ABORTED:
        return RunAborted(v.text("error"), v.integer("episode"))
    if kind == EventKind.MISSING:
        return AgentMissing(v.integer("episode"), v.integer("agent"), v.integer("step"),
                            v.number("wait_s"))
    if kind == EventKind.BACK:
        return AgentBack(v.integer("episode"), v.integer("agent"), v.integer("step"),
                         v.integer("ns"), v.integer("returns"), v.flag("acting"),
                         v.number("held_s"))
    raise EventError(f"not an episode event: {shown(kind)}")


def event_line(event: Event, ns: int, t: float) -> str:
    """One line of the world's ``events_file``: the event as the wire carries it, its stamp and
    ``t`` (``time.monotonic()``, which every process of the machine shares)."""
    kind, values = encode_event(event)
    return json.dumps({"t": t, "ns": ns, "kind": kind.value, "values": values}) + "\n"


class EventFileReader:
    """Follows a world's ``events_file`` while the world appends to it: each :meth:`read`
    returns the events of the lines completed since, as (t, stamp, event). A line that is not
    one (the file of another program) is counted in :attr:`bad` and skipped."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.bad = 0
        self._offset = 0
        self._partial = b""

    def read(self) -> list[tuple[float, int, Event]]:
        try:
            with open(self.path, "rb") as fh:
                fh.seek(self._offset)
                data = fh.read()
        except FileNotFoundError:
            return []
        self._offset += len(data)
        *lines, self._partial = (self._partial + data).split(b"\n")
        out: list[tuple[float, int, Event]] = []
        for line in lines:
            try:
                row = json.loads(line)
                values = {str(k): str(v) for k, v in row["values"].items()}
                out.append((float(row["t"]), int(row["ns"]),
                            decode_event(str(row["kind"]), values)))
            except (ValueError, TypeError, KeyError, AttributeError):  # EventError among them
                self.bad += 1
        return out
