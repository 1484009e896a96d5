"""The learner's input from the published poses (swarm_nf_ros.core.observation)."""

import pytest

from swarm_nf_ros.config import LearnerConfig
from swarm_nf_ros.core.observation import input_size, observe
from swarm_nf_ros.errors import ConfigError


def test_position_is_the_agents_own_pose():
    assert observe("position", 3.0, [(1.0, 2.0), (5.0, 5.0)], 1) == (5.0, 5.0)
    assert input_size("position") == 2


def test_neighbour_offset_is_to_the_nearest_other_agent_and_clipped():
    poses = [(10.0, 10.0), (12.0, 9.0), (10.0, 20.0), (4.0, 10.0)]
    assert observe("position+neighbour", 3.0, poses, 0) == (10.0, 10.0, 2.0, -1.0)
    # Agent 2's nearest is agent 0 or 1 (0 is nearer), 10 up: seen at the clip.
    assert observe("position+neighbour", 3.0, poses, 2) == (10.0, 20.0, 0.0, -3.0)
    assert observe("position+neighbour", 3.0, poses, 3) == (4.0, 10.0, 3.0, 0.0)
    assert input_size("position+neighbour") == 4


def test_ties_go_to_the_lower_index_and_an_agent_alone_sees_nobody_near():
    poses = [(5.0, 5.0), (7.0, 5.0), (3.0, 5.0)]
    assert observe("position+neighbour", 3.0, poses, 0) == (5.0, 5.0, 2.0, 0.0)
    assert observe("position+neighbour", 2.5, [(1.0, 1.0)], 0) == (1.0, 1.0, 2.5, 2.5)


def test_config_validates_the_inputs():
    assert LearnerConfig().inputs == "position"  # the paper
    with pytest.raises(ConfigError, match="inputs"):
        LearnerConfig(inputs="everything")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="neighbour_clip"):
        LearnerConfig(inputs="position+neighbour", neighbour_clip=0.0)
    with pytest.raises(ConfigError, match="neighbour_sigma: must be a finite number > 0 or null"):
        LearnerConfig(inputs="position+neighbour", neighbour_sigma=0.0)
