"""Eq. 7-9: combined moves from the two dominant orthogonal directions, and Eq. 12 for them."""

import math

import numpy as np
import pytest

from swarm_nf_ros.config import LearnerConfig
from swarm_nf_ros.core.actor_critic import FuzzyActorCritic

UP, DOWN, LEFT, RIGHT = 0, 1, 2, 3


def _one_rule(values, **config):
    """One rule at the origin: phi = 1 there, so A_j (Eq. 5) is w_0j exactly."""
    learner = FuzzyActorCritic(
        LearnerConfig(actions="combined", **config), 2, np.random.default_rng(0)
    )
    learner.reset([0.0, 0.0])
    learner.set_weights(w=[list(values)])
    return learner


def test_eq8_combines_the_best_direction_with_the_better_orthogonal_one():
    learner = _one_rule([0.5, 0.1, 0.2, 0.4])
    move = learner.act(greedy=True)
    # a_1 = up (0.5); orthogonal to it: left 0.2, right 0.4 -> a_2 = right. k = (0.5, 0.4).
    norm = math.hypot(0.5, 0.4)
    assert move == pytest.approx((0.4 / norm, 0.5 / norm), abs=1e-15)
    assert math.hypot(*move) == pytest.approx(1.0, abs=1e-15)
    assert learner.last_action_value == pytest.approx(norm, abs=1e-15)  # Eq. 9, z = 2
    # Eq. 7: P(up) + P(right) of the Boltzmann distribution at T = 0.1.
    e = [math.exp((v - 0.5) / 0.1) for v in (0.5, 0.1, 0.2, 0.4)]
    assert learner.last_action_probability == pytest.approx((e[0] + e[3]) / sum(e), abs=1e-15)


def test_eq12_credits_both_directions_by_their_part_of_the_move():
    learner = _one_rule([0.5, 0.1, 0.2, 0.4])
    learner.act(greedy=True)
    norm = math.hypot(0.5, 0.4)
    # V(x) = 1.0 (v_init), terminal: TD = r - V = 1.0.
    td = learner.update(2.0, [0.0, 0.0], terminal=True)
    assert td == pytest.approx(1.0, abs=1e-15)
    w = learner.w[0]
    assert w[UP] == pytest.approx(0.5 + 0.3 * 0.5 / norm, abs=1e-15)
    assert w[RIGHT] == pytest.approx(0.4 + 0.3 * 0.4 / norm, abs=1e-15)
    assert (w[DOWN], w[LEFT]) == (0.1, 0.2)
    assert learner.w_sums == pytest.approx(w, abs=1e-15)


def test_eq12_policy_gradient_scales_each_direction_by_one_minus_its_p():
    values = [0.5, 0.1, 0.2, 0.4]
    learner = _one_rule(values, actor_update="policy_gradient")
    learner.act(greedy=True)
    e = [math.exp((a - 0.5) / 0.1) for a in values]
    p = [x / sum(e) for x in e]
    norm = math.hypot(0.5, 0.4)
    learner.update(2.0, [0.0, 0.0], terminal=True)  # TD = 1.0, as above
    w = learner.w[0]
    assert w[UP] == pytest.approx(0.5 + 0.3 * 0.5 / norm * (1 - p[UP]), abs=1e-15)
    assert w[RIGHT] == pytest.approx(0.4 + 0.3 * 0.4 / norm * (1 - p[RIGHT]), abs=1e-15)
    assert (w[DOWN], w[LEFT]) == (0.1, 0.2)


def test_a_direction_of_negative_value_adds_nothing_to_the_move():
    learner = _one_rule([0.5, 0.1, -0.2, -0.4])
    assert learner.act(greedy=True) == pytest.approx((0.0, 1.0), abs=1e-15)
    learner.update(2.0, [0.0, 0.0], terminal=True)
    assert learner.w[0][LEFT] == -0.2  # k_2 = 0: no credit


def test_no_positive_value_moves_along_the_drawn_direction():
    learner = _one_rule([-0.1, -0.2, -0.3, -0.4])
    assert learner.act(greedy=True) == (0.0, 1.0)
    assert learner.last_action_value == 0.0
    learner.update(2.0, [0.0, 0.0], terminal=True)
    assert learner.w[0][UP] == pytest.approx(-0.1 + 0.3, abs=1e-15)


def test_a_tie_between_the_orthogonal_directions_is_broken_at_random():
    learner = _one_rule([0.5, 0.1, 0.3, 0.3])
    seen = set()
    for _ in range(50):
        learner.reset([0.0, 0.0])
        move = learner.act(greedy=True)
        seen.add(round(move[0], 12))
    assert seen == {round(-0.3 / math.hypot(0.5, 0.3), 12), round(0.3 / math.hypot(0.5, 0.3), 12)}


def test_the_drawn_direction_follows_eq6():
    learner = _one_rule([0.3, 0.0, 0.0, 0.0])
    ups = 0
    n = 4000
    for _ in range(n):
        learner.reset([0.0, 0.0])
        learner.act()
        ups += learner.last_action_index == UP  # the direction drawn by Eq. 6
    p_up = math.exp(3.0) / (math.exp(3.0) + 3.0)
    assert abs(ups / n - p_up) < 4 * math.sqrt(p_up * (1 - p_up) / n)


def test_actor_bound_keeps_every_weight_within_it():
    learner = FuzzyActorCritic(LearnerConfig(actor_bound=0.4), 2, np.random.default_rng(0))
    learner.reset([0.0, 0.0])
    for _ in range(20):
        a = learner.act(greedy=True)
        learner.update(100.0, [0.0, 0.0], terminal=True)
        learner.reset([0.0, 0.0])
    assert max(max(row) for row in learner.w) == 0.4
    assert learner.w[0][a] == 0.4 and learner.w_sums == pytest.approx(learner.w[0])


def test_net_coefficients_combine_the_net_preferences_of_two_axes():
    # Every value negative: max(A, 0) leaves only the drawn direction; the net preferences
    # (up over down, right over left) still give a direction.
    values = [-0.5, -1.0, -3.0, -2.0]
    positive = _one_rule(values)
    assert positive.act(greedy=True) == (0.0, 1.0)
    net = _one_rule(values, coefficients="net")
    move = net.act(greedy=True)
    k_up, k_right = -0.5 - -1.0, -2.0 - -3.0
    norm = math.hypot(k_up, k_right)
    assert move == pytest.approx((k_right / norm, k_up / norm), abs=1e-15)
    assert net.last_action_value == pytest.approx(norm, abs=1e-15)  # Eq. 9


def test_net_coefficients_move_a_draw_against_its_axis_alone():
    learner = _one_rule([0.0, -5.0, -0.2, -0.1], coefficients="net", temperature=10.0)
    for _ in range(200):
        learner.reset([0.0, 0.0])
        move = learner.act()
        if learner.last_action_index == DOWN:  # down is worse than up: no partner joins it
            assert move == (0.0, -1.0)
            return
    raise AssertionError("down was never drawn at T = 10")


def test_net_coefficients_equal_positive_ones_when_the_opposites_are_zero():
    for values in ([0.5, 0.0, 0.0, 0.4], [0.3, 0.0, 0.2, 0.0]):
        a = _one_rule(values).act(greedy=True)
        b = _one_rule(values, coefficients="net").act(greedy=True)
        assert a == pytest.approx(b, abs=1e-15)
