"""The learning core: the fuzzy net (Eq. 1-3) and the actor-critic (Eq. 4-12). Pure numpy."""

from swarm_nf_ros.core.actor_critic import FuzzyActorCritic
from swarm_nf_ros.core.fuzzy import Activation, FuzzyNet

__all__ = ["Activation", "FuzzyActorCritic", "FuzzyNet"]
