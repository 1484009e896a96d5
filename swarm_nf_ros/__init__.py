"""swarm_nf_ros: Kuremoto et al.'s neuro-fuzzy actor-critic swarm learning as ROS 2 nodes.

The learning core (:mod:`swarm_nf_ros.core`) and the worlds (:mod:`swarm_nf_ros.world`) are plain
numpy and never import rclpy.
"""

__version__ = "0.1.0"
