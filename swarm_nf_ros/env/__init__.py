"""The worlds as PettingZoo environments. No rclpy; the world classes stay the implementation.

>>> from swarm_nf_ros.env import parallel_env
>>> env = parallel_env(scenario="paper-b-swarm")
>>> obs, infos = env.reset(seed=0)
"""

from __future__ import annotations

from swarm_nf_ros.env.parallel import STAY, EnvError, SwarmParallelEnv, parallel_env

__all__ = ["STAY", "EnvError", "SwarmParallelEnv", "parallel_env"]
