"""What a bag says about the run it holds: the ``swarm_nf.*`` custom data the recorder writes.

The recorder writes it twice: into an MCAP metadata record named ``swarm_nf`` before the first
message (so a bag cut short still says what it is) and, at close, into ``metadata.yaml``'s
``custom_data`` together with the messages it lost. The bag tools read it back with
:meth:`RunDescription.from_custom`; a bag written by someone else may lack any of it.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from swarm_nf_ros.bag.writer import BagError
from swarm_nf_ros.config import ScenarioConfig, WorldConfig, from_mapping, to_mapping
from swarm_nf_ros.errors import ConfigError

__all__ = ["FOREIGN_LOST_MESSAGES", "LOST_MESSAGES", "RunDescription"]

_PREFIX = "swarm_nf."
LOST_MESSAGES = f"{_PREFIX}lost_messages"
"""The custom-data key of the messages DDS reported lost to the recorder (JSON: topic -> n)."""
FOREIGN_LOST_MESSAGES = f"{_PREFIX}foreign_lost_messages"
"""As :data:`LOST_MESSAGES`, for losses on a topic with a foreign publisher that the world's
own record shows were none of the world's messages (JSON: topic -> n)."""


@dataclass(frozen=True)
class RunDescription:
    """The recorded run's scenario; None where the bag does not say."""

    scenario: str | None = None
    agents: int | None = None
    episodes: int | None = None
    """Episodes the run was to have (a bag cut short holds fewer)."""
    seed: int | None = None
    min_dis: float | None = None
    """The swarm band [min_dis, max_dis] of Eq. 14: a nearest neighbour at a distance in it is
    "in band"."""
    max_dis: float | None = None
    world: Mapping[str, Any] | None = field(default=None, compare=False)
    """The scenario's ``world`` section (arena, obstacles, goals, starts), as in its YAML."""
    lost_messages: Mapping[str, int] = field(default_factory=dict)
    foreign_lost: Mapping[str, int] = field(default_factory=dict)
    """Messages of foreign publishers the recorder did not get (:data:`FOREIGN_LOST_MESSAGES`)."""

    @classmethod
    def of_scenario(cls, scenario: ScenarioConfig) -> RunDescription:
        return cls(
            scenario=scenario.name,
            agents=scenario.world.n_agents,
            episodes=scenario.experiment.episodes,
            seed=scenario.experiment.seed,
            min_dis=scenario.rewards.min_dis,
            max_dis=scenario.rewards.max_dis,
            world=to_mapping(scenario.world),
        )

    @property
    def band(self) -> tuple[float, float] | None:
        """(min_dis, max_dis), or None if the bag does not record them."""
        if self.min_dis is None or self.max_dis is None:
            return None
        return self.min_dis, self.max_dis

    def custom_data(self) -> dict[str, str]:
        """As the bag stores it: strings, floats in repr so they read back exactly."""
        out: dict[str, str] = {}
        if self.scenario is not None:
            out[f"{_PREFIX}scenario"] = self.scenario
        for key in ("agents", "episodes", "seed"):
            value = getattr(self, key)
            if value is not None:
                out[f"{_PREFIX}{key}"] = str(value)
        for key in ("min_dis", "max_dis"):
            value = getattr(self, key)
            if value is not None:
                out[f"{_PREFIX}{key}"] = repr(value)
        if self.world is not None:
            out[f"{_PREFIX}world"] = json.dumps(self.world)
        if self.lost_messages:
            out[LOST_MESSAGES] = json.dumps(dict(self.lost_messages))
        if self.foreign_lost:
            out[FOREIGN_LOST_MESSAGES] = json.dumps(dict(self.foreign_lost))
        return out

    @classmethod
    def from_custom(cls, custom: Mapping[str, str]) -> RunDescription:
        """Read back :meth:`custom_data`; a value that does not parse raises :class:`BagError`
        naming the key."""
        run, problems = cls.read(custom)
        if problems:
            raise BagError(problems[0])
        return run

    @classmethod
    def read(cls, custom: Mapping[str, str]) -> tuple[RunDescription, list[str]]:
        """As :meth:`from_custom`, but a value that does not parse is left out (None) and named
        in the problems instead, so that a bag with a damaged description is still read."""
        problems: list[str] = []

        def parsed(key: str, convert: Any, check: Any = None) -> Any:
            text = custom.get(f"{_PREFIX}{key}")
            if text is None:
                return None
            try:
                value = convert(text)
            except (ValueError, RecursionError):
                value = None
            if value is not None and (check is None or check(value)):
                return value
            shown = text if len(text) <= 60 else f"{text[:60]}..."
            problems.append(f"custom data {_PREFIX}{key}: cannot read {shown!r}")
            return None

        def count_map(value: Any) -> bool:
            return isinstance(value, dict) and all(
                isinstance(n, int) and not isinstance(n, bool) and n >= 0 for n in value.values())

        run = cls(
            scenario=custom.get(f"{_PREFIX}scenario"),
            agents=parsed("agents", int, lambda n: n >= 0),
            episodes=parsed("episodes", int, lambda n: n >= 0),
            seed=parsed("seed", int),
            min_dis=parsed("min_dis", float, math.isfinite),
            max_dis=parsed("max_dis", float, math.isfinite),
            world=parsed("world", json.loads, _is_world),
            lost_messages={str(t): n for t, n in (
                parsed("lost_messages", json.loads, count_map) or {}).items()},
            foreign_lost={str(t): n for t, n in (
                parsed("foreign_lost_messages", json.loads, count_map) or {}).items()},
        )
        return run, problems


def _is_world(value: Any) -> bool:
    """A ``world`` section the scenario config accepts (the plots draw from it)."""
    try:
        from_mapping(WorldConfig, value, "world")
    except (ConfigError, RecursionError):
        return False
    return True
