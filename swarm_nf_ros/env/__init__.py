"""The worlds as PettingZoo environments. No rclpy; the world classes stay the implementation.

>>> from swarm_nf_ros.env import parallel_env
>>> env = parallel_env(scenario="paper-b-swarm")
>>> obs, infos = env.reset(seed=0)

``env()`` and ``raw_env()`` give the same world as an ``AECEnv``, the agents acting in turn.
"""

from __future__ import annotations

from swarm_nf_ros.env.aec import env, raw_env
from swarm_nf_ros.env.parallel import STAY, EnvError, SwarmParallelEnv, parallel_env

__all__ = ["STAY", "EnvError", "SwarmParallelEnv", "env", "parallel_env", "raw_env"]
