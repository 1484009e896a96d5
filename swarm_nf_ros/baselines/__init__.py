"""Standard baselines on the same environments: independent tabular Q-learning and
SARSA(lambda) over the grid cells, run through :func:`swarm_nf_ros.env.parallel_env`. No rclpy.
"""

from __future__ import annotations

from swarm_nf_ros.baselines.tabular import QLearning, SarsaLambda, TabularLearner, make_tabular

__all__ = ["QLearning", "SarsaLambda", "TabularLearner", "make_tabular"]
