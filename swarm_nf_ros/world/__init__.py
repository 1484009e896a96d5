"""The worlds the agents live in. Pure numpy; never imports rclpy."""

from swarm_nf_ros.world.grid import MOVES, GridWorld, StepInfo

__all__ = ["MOVES", "GridWorld", "StepInfo"]
