"""The worlds as PettingZoo ``AECEnv``s: ``raw_env()`` and ``env()``, the constructors PettingZoo's
own environments offer beside ``parallel_env()``.

The agents act in turn, in ``possible_agents`` order; the world moves once the last live agent
has acted, all agents at once, as in the parallel env. The conversion is PettingZoo's own
(``parallel_to_aec_wrapper``), so ``pettingzoo.utils.aec_to_parallel(env())`` gives back the
:class:`~swarm_nf_ros.env.parallel.SwarmParallelEnv` inside.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from pettingzoo import AECEnv
from pettingzoo.utils.conversions import parallel_to_aec_wrapper
from pettingzoo.utils.wrappers import OrderEnforcingWrapper

from swarm_nf_ros.env.parallel import parallel_env

__all__ = ["env", "raw_env"]


def raw_env(
    scenario: str | None = None,
    config: str | Path | None = None,
    overrides: Sequence[str | Mapping[str, Any]] = (),
    render_mode: str | None = None,
) -> AECEnv:
    """The scenario (as :func:`~swarm_nf_ros.env.parallel.parallel_env` takes it) as an
    ``AECEnv``, with no wrapper."""
    aec: AECEnv = parallel_to_aec_wrapper(
        parallel_env(scenario, config, overrides, render_mode))
    return aec


def env(
    scenario: str | None = None,
    config: str | Path | None = None,
    overrides: Sequence[str | Mapping[str, Any]] = (),
    render_mode: str | None = None,
) -> AECEnv:
    """:func:`raw_env` in PettingZoo's ``OrderEnforcingWrapper``, which names a call made out of
    order (a step before reset, say). No out-of-bounds wrapper: the env itself refuses an action
    outside the agent's space with an ``EnvError`` naming the agent and the action, on the grid
    and in continuous space alike."""
    wrapped: AECEnv = OrderEnforcingWrapper(
        raw_env(scenario, config, overrides, render_mode))
    return wrapped
