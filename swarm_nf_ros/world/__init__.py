"""The worlds the agents live in. Pure numpy; never imports rclpy."""

from __future__ import annotations

from swarm_nf_ros.config import RewardConfig, WorldConfig
from swarm_nf_ros.world.base import Action, Position, StepInfo, SwarmWorld
from swarm_nf_ros.world.continuous import ContinuousWorld
from swarm_nf_ros.world.grid import MOVES, GridWorld

__all__ = [
    "MOVES",
    "Action",
    "ContinuousWorld",
    "GridWorld",
    "Position",
    "StepInfo",
    "SwarmWorld",
    "make_world",
]


def make_world(world: WorldConfig, rewards: RewardConfig, gamma: float | None = None) -> SwarmWorld:
    """The arena ``world.space`` names."""
    if world.space == "continuous":
        return ContinuousWorld(world, rewards, gamma)
    return GridWorld(world, rewards, gamma)
