"""``crash_critic``: what the learner does on a step the world calls a crash.

A crash leaves the agent where it was. With ``skip`` the critic's weights (Eq. 11) stay and the
actor's (Eq. 12) learn; the learner is told by the world (``update(..., crashed=True)``), so the
rule holds whatever the input holds, the partner's offset included."""

from dataclasses import replace

import numpy as np
import pytest

from swarm_nf_ros.config import LearnerConfig
from swarm_nf_ros.core.actor_critic import FuzzyActorCritic
from swarm_nf_ros.scenarios import get_scenario

TABLE_II = get_scenario("paper-II-individual").learner
MAZE_SWARM = get_scenario("paper-II-swarm").learner


def _stepped(config: LearnerConfig, x0, x1, crashed: bool, reward: float = -10.0):
    """A learner that acted at ``x0`` and is updated with ``reward`` at ``x1``: its critic and
    actor weights before and after the update."""
    learner = FuzzyActorCritic(config, len(x0), np.random.default_rng(3))
    learner.reset(x0)
    learner.act()
    learner.update(reward, x1, False, crashed)  # grows the net for x1 first
    learner.reset(x0)
    learner.act()
    v, w = learner.v.copy(), learner.w.copy()
    learner.update(reward, x1, False, crashed)
    return v, learner.v.copy(), w, learner.w.copy()


@pytest.mark.parametrize(("config", "x0", "x1"), [
    (TABLE_II, (4.0, 4.0), (4.0, 4.0)),  # the position alone: the agent stayed
    (MAZE_SWARM, (4.0, 4.0, 1.0, 0.5), (4.0, 4.0, 1.3, 0.2)),  # the partner moved meanwhile
], ids=["position", "position+neighbour"])
def test_skip_a_crash_leaves_the_critic_and_teaches_the_actor(config, x0, x1):
    assert config.crash_critic == "skip"
    v0, v1, w0, w1 = _stepped(config, x0, x1, crashed=True)
    assert np.array_equal(v0, v1)
    assert not np.array_equal(w0, w1)


@pytest.mark.parametrize(("config", "x0", "x1"), [
    (TABLE_II, (4.0, 4.0), (4.4, 4.0)),
    (MAZE_SWARM, (4.0, 4.0, 1.0, 0.5), (4.4, 4.0, 1.3, 0.2)),
], ids=["position", "position+neighbour"])
def test_skip_a_real_move_changes_the_critic(config, x0, x1):
    v0, v1, w0, w1 = _stepped(config, x0, x1, crashed=False, reward=-0.1)
    assert not np.array_equal(v0, v1)
    assert not np.array_equal(w0, w1)


def test_skip_a_step_with_the_input_unchanged_but_no_crash_changes_the_critic():
    """An action that timed out (the agent stayed, the world calls no crash) is a transition."""
    v0, v1, _, _ = _stepped(TABLE_II, (4.0, 4.0), (4.0, 4.0), crashed=False)
    assert not np.array_equal(v0, v1)


@pytest.mark.parametrize(("x0", "x1"), [
    ((4.0, 4.0), (4.0, 4.0)), ((4.0, 4.0), (4.4, 4.0)),
])
def test_learn_a_crash_changes_the_critic_as_the_paper_does(x0, x1):
    config = replace(TABLE_II, crash_critic="learn")
    v0, v1, _, _ = _stepped(config, x0, x1, crashed=True)
    assert not np.array_equal(v0, v1)


def test_the_earlier_rule_misses_a_crash_while_the_partner_moves():
    """``skip-unchanged-input``, the rule before the world reported crashes: it skips the
    critic only when the whole input is unchanged."""
    config = replace(MAZE_SWARM, crash_critic="skip-unchanged-input")
    v0, v1, _, _ = _stepped(config, (4.0, 4.0, 1.0, 0.5), (4.0, 4.0, 1.3, 0.2), crashed=True)
    assert not np.array_equal(v0, v1)
    v0, v1, _, _ = _stepped(config, (4.0, 4.0, 1.0, 0.5), (4.0, 4.0, 1.0, 0.5), crashed=False)
    assert np.array_equal(v0, v1)


def test_a_terminal_step_always_reaches_the_critic():
    learner = FuzzyActorCritic(TABLE_II, 2, np.random.default_rng(3))
    learner.reset((4.0, 4.0))
    learner.act()
    v = learner.v.copy()
    learner.update(50.0, (4.0, 4.0), True, True)  # td = 50 - V = -50
    assert not np.array_equal(v, learner.v)
