"""The shape of results.json (``swarm-nf train``), written and read by one function each.

A results file holds the scenario it ran (``config``), one :class:`RunRecord` per run and a
:class:`Summary` over the runs; docs/usage.md describes every field.
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NotRequired, TypedDict

from swarm_nf_ros.errors import SwarmNfError
from swarm_nf_ros.world import Position

__all__ = ["FuzzySize", "ResultsError", "Results", "RunRecord", "Summary", "read_results",
           "write_results"]

Route = list[Sequence[float]]
"""One agent's positions, start first."""


class ResultsError(SwarmNfError):
    """A results.json that cannot be read or is not one."""


class FuzzySize(TypedDict):
    mfs: list[int]
    """Membership functions per input dimension."""
    rules: int


class RunRecord(TypedDict):
    """One run: its learning curve, and the greedy episode after training."""

    seed: int
    episode_steps: list[int]
    capped: int
    episode_in_band: list[float | None]
    greedy_steps: list[int | None]
    """Per agent, the greedy episode's arrival step (None: did not arrive)."""
    greedy_in_band: float | None
    greedy_meet_step: int | None
    greedy_in_band_after_meeting: float | None
    greedy_agent_in_band: float | None
    greedy_route: list[Route] | None
    fuzzy: list[FuzzySize]
    growth: list[list[list[int]]]
    """Per agent and episode: [total steps so far, MFs per dimension..., rules]."""
    routes: dict[str, list[Route]]
    """Per recorded episode (1-based, as a string), every agent's route."""
    wall_s: float
    agent_steps: NotRequired[int]
    """Travelling agents' steps summed over the training episodes (not the greedy one)."""
    pretrain: NotRequired[PretrainRecord]


class PretrainRecord(RunRecord):
    scenario: str


class Summary(TypedDict):
    """Figures over the runs."""

    mean_episode_steps: list[float]
    first_episode_mean_below_100: int | None
    """The first trial whose mean over the runs is below 100 steps (the paper's Fig. 6 and 7)."""
    first_episode_mean_below_twice_shortest: int | None
    """The same below twice the longest of the agents' shortest routes (any arena)."""
    shortest_steps: list[int]
    greedy_last_arrival: list[int | None]
    runs_greedy_shortest: int
    runs_greedy_arrived: int
    capped_episodes: int
    mean_greedy_in_band: float | None
    mean_greedy_agent_in_band: float | None
    median_greedy_meet_step: float | None
    runs_greedy_never_met: int
    mean_greedy_in_band_after_meeting: float | None
    agent_steps_per_s: NotRequired[float | None]
    """The runs' training agent-steps over their wall time (each run in one process)."""


class Results(TypedDict):
    scenario: str
    config: dict[str, Any]
    runs: list[RunRecord]
    summary: Summary
    wall_s: float
    workers: int
    learner: NotRequired[str]
    """``fuzzy`` (the paper's learner), ``qlearning`` or ``sarsa`` (swarm_nf_ros.baselines)."""
    baseline: NotRequired[dict[str, Any]]
    """A baseline's :class:`swarm_nf_ros.config.BaselineConfig`."""


def write_results(path: Path, results: Results) -> None:
    """Write ``results`` as JSON atomically (a reader never sees half a file)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".results.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            json.dump(results, fh, separators=(",", ":"))
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def read_results(path: Path) -> Results:
    """A results.json, checked to hold runs with learning curves of equal length;
    :class:`ResultsError` otherwise."""
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except OSError as exc:
        raise ResultsError(f"{path}: cannot read ({exc.strerror or exc})") from None
    except (json.JSONDecodeError, UnicodeDecodeError):
        raise ResultsError(f"{path}: not a results.json (invalid JSON)") from None
    runs = data.get("runs") if isinstance(data, dict) else None
    if not runs or not all(isinstance(r, dict) and r.get("episode_steps") for r in runs):
        raise ResultsError(f"{path}: not a results.json (no runs with episode_steps)")
    if len({len(r["episode_steps"]) for r in runs}) != 1:
        raise ResultsError(f"{path}: runs have different numbers of episodes")
    results: Results = data  # what the readers need of it is checked above: the runs' curves

    return results


# --- one episode, in memory ------------------------------------------------------------------

ProgressFn = Callable[[int], None]
"""Called after every episode with its step count."""


@dataclass
class EpisodeResult:
    steps: int
    """Steps until every agent arrived, or the cap."""
    capped: bool
    arrivals: list[int | None]
    """Per agent, the step on which it arrived (None if it did not)."""
    together_steps: int
    """Steps on which two or more agents were travelling."""
    in_band_steps: int
    """Of those, steps after which every travelling agent's nearest neighbour was in band."""
    rewards: list[float]
    """Per agent, the sum of its rewards."""
    route: list[list[Position]] | None = None
    """Per agent, its positions from the start to its last step (when recorded)."""
    meet_step: int | None = None
    """The first step after which every travelling agent's nearest neighbour was in band."""
    together_after_meeting: int = 0
    """Steps with two or more agents travelling, from ``meet_step`` on."""
    in_band_after_steps: int = 0
    """Of those, the steps in band (as ``in_band_steps``)."""
    agent_steps: int = 0
    """Steps of travelling agents summed over agents, on steps with two or more travelling."""
    agent_in_band_steps: int = 0
    """Of those, the agent-steps after which that agent's nearest neighbour was in band."""

    @property
    def travelling_agent_steps(self) -> int:
        """Every agent's steps until it arrived or the episode ended, summed."""
        return sum(self.steps if a is None else a for a in self.arrivals)

    @property
    def in_band_fraction(self) -> float | None:
        return self.in_band_steps / self.together_steps if self.together_steps else None

    @property
    def in_band_after_meeting(self) -> float | None:
        """Of the steps from the first in-band step on, the fraction in band."""
        if self.meet_step is None or not self.together_after_meeting:
            return None
        return self.in_band_after_steps / self.together_after_meeting

    @property
    def agent_in_band_fraction(self) -> float | None:
        """The fraction of agent-steps with the agent's own nearest neighbour in band."""
        return self.agent_in_band_steps / self.agent_steps if self.agent_steps else None


def run_record(
    seed: int,
    episode_steps: list[int],
    capped: int,
    episode_in_band: list[float | None],
    greedy: EpisodeResult,
    fuzzy: list[FuzzySize],
    growth: list[list[list[int]]],
    routes: dict[str, list[Route]],
    wall_s: float,
    agent_steps: int,
) -> RunRecord:
    """One run's record, the greedy episode's fields taken from ``greedy``."""
    return RunRecord(
        seed=seed,
        episode_steps=episode_steps,
        capped=capped,
        episode_in_band=episode_in_band,
        greedy_steps=greedy.arrivals,
        greedy_in_band=greedy.in_band_fraction,
        greedy_meet_step=greedy.meet_step,
        greedy_in_band_after_meeting=greedy.in_band_after_meeting,
        greedy_agent_in_band=greedy.agent_in_band_fraction,
        greedy_route=[list(r) for r in greedy.route] if greedy.route is not None else None,
        fuzzy=fuzzy,
        growth=growth,
        routes=routes,
        wall_s=wall_s,
        agent_steps=agent_steps,
    )
