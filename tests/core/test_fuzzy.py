import math

import numpy as np
import pytest

from swarm_nf_ros.config import LearnerConfig
from swarm_nf_ros.core.actor_critic import FuzzyActorCritic
from swarm_nf_ros.core.fuzzy import NEGLIGIBLE, FuzzyNet, dense_activation


def test_membership_is_eq1():
    net = FuzzyNet(1, sigma=0.5, threshold=0.4)
    net.grow([2.0])
    # exp(-(2.3 - 2)^2 / (2 * 0.25)) = exp(-0.18)
    assert net.membership(0, 0, 2.3) == pytest.approx(math.exp(-0.18), abs=1e-15)


def test_first_input_makes_one_function_per_dimension_and_one_rule():
    net = FuzzyNet(2, sigma=0.1, threshold=0.4)
    assert net.grow([3.0, 7.0]) == 1
    assert net.centres == [[3.0], [7.0]]
    assert net.n_rules == 1
    act = net.activation([3.0, 7.0])
    assert act.rules == (0,) and act.phi == (1.0,)


def test_eq3_threshold_decides_growth():
    net = FuzzyNet(1, sigma=0.1, threshold=0.4)
    net.grow([1.0])
    # B(1.1) = exp(-0.5) = 0.607 >= 0.4: covered; B(1.2) = exp(-2) = 0.135 < 0.4: new function.
    assert net.grow([1.1]) == 0
    assert net.grow([1.2]) == 1
    assert net.centres == [[1.0, 1.2]]


def test_new_function_makes_rules_with_every_function_of_the_other_dimensions():
    net = FuzzyNet(2, sigma=0.1, threshold=0.4)
    net.grow([1.0, 1.0])
    net.grow([1.0, 2.0])  # y grows: 1 new rule
    assert net.grow([2.0, 1.0]) == 2  # x grows: a rule with each of the 2 y functions
    assert net.mf_counts == [2, 2]
    assert sorted(map(tuple, net.rule_mfs.tolist())) == [(0, 0), (0, 1), (1, 0), (1, 1)]


def test_the_36_by_36_grid_grows_36_functions_per_dimension_and_1296_rules():
    net = FuzzyNet(2, sigma=0.1, threshold=0.4)
    for x in range(1, 37):
        for y in range(1, 37):
            net.grow([float(x), float(y)])
    assert net.mf_counts == [36, 36]
    assert net.n_rules == 1296


def _random_learner(rng, n_points, spread, sigma=0.1, normalization="firing"):
    cfg = LearnerConfig(sigma=sigma, actor_normalization=normalization)
    learner = FuzzyActorCritic(cfg, 2, np.random.default_rng(0))
    for x in rng.uniform(1, spread, size=(n_points, 2)):
        learner.reset(x)
    learner.set_weights(
        v=rng.uniform(-100, 100, learner.net.n_rules), w=rng.uniform(-50, 50, (learner.net.n_rules, 4))
    )
    return learner


@pytest.mark.parametrize("normalization", ["firing", "weights"])
@pytest.mark.parametrize(("n_points", "spread", "sigma"), [(4, 2, 0.1), (60, 36, 0.1), (400, 36, 0.3)])
def test_window_equals_dense_sum_over_all_rules(normalization, n_points, spread, sigma):
    rng = np.random.default_rng(7)
    learner = _random_learner(rng, n_points, spread, sigma, normalization)
    assert learner.net.n_rules >= 4
    for x in rng.uniform(1, spread, size=(200, 2)):
        learner.net.grow(x)  # new rules get the initial weights when next evaluated
        value = learner.value(x)
        assert len(learner.v) == learner.net.n_rules
        dense_v, dense_a = learner.dense_value_and_actions(x)
        assert abs(value - dense_v) <= 1e-12 * max(1.0, abs(dense_v))
        for a, d in zip(learner.action_values(x), dense_a):
            assert abs(a - d) <= 1e-12 * max(1.0, abs(d))


def test_window_leaves_out_only_negligible_rules():
    rng = np.random.default_rng(3)
    net = FuzzyNet(2, sigma=0.1, threshold=0.4)
    for x in rng.uniform(1, 36, size=(300, 2)):
        net.grow(x)
    x = [10.05, 20.02]
    net.grow(x)
    act = net.activation(x)
    dense = dense_activation(net, x)
    outside = np.delete(dense, list(act.rules))
    assert outside.max(initial=0.0) < NEGLIGIBLE
    np.testing.assert_allclose(dense[list(act.rules)], act.phi, rtol=0, atol=1e-15)


def test_restore_rejects_a_rule_table_that_is_not_a_product():
    net = FuzzyNet(2, sigma=0.1, threshold=0.4)
    with pytest.raises(ValueError, match="Cartesian product"):
        net.restore([[1.0, 2.0], [1.0]], [(0, 0)])


def test_evaluating_an_uncovered_input_does_not_stop_it_growing_later():
    net = FuzzyNet(2, sigma=0.1, threshold=0.4)
    net.grow([1.0, 1.0])
    far = [5.0, 5.0]
    assert net.activation(far).rules == ()  # uncovered: nothing fires, nothing grows
    assert net.n_rules == 1
    assert net.grow(far) == 3  # Eq. 3 still applies to it
    assert net.activation(far).rules != ()


def test_each_dimension_can_have_its_own_width():
    net = FuzzyNet(2, sigma=0.5, threshold=0.4, sigmas=[0.5, 2.0])
    assert net.sigmas == [0.5, 2.0]
    net.grow([1.0, 0.0])
    assert net.membership(1, 0, 1.0) == pytest.approx(math.exp(-1.0 / 8.0), abs=1e-15)  # Eq. 1
    # Eq. 3 spaces centres by sigma sqrt(-2 ln F): 0.68 in x, 2.7 in y.
    assert net.grow([1.6, 2.0]) == 0  # x: B = exp(-0.72) = 0.49 >= 0.4; y: 0.61
    assert net.grow([1.8, 2.8]) == 3  # x (B 0.28) and y (B 0.38) grow: 2 x 2 rules, 3 new
    assert net.mf_counts == [2, 2] and net.n_rules == 4
    with pytest.raises(ValueError, match="sigmas must be 2 widths > 0"):
        FuzzyNet(2, sigma=0.5, threshold=0.4, sigmas=[0.5])


def _grown(cfg, seed, n, width):
    """A 4-input learner grown over n random points (positions in [0, width], offsets in
    [-3, 3]); returns it, the point stream's generator and the points."""
    learner = FuzzyActorCritic(cfg, 4, np.random.default_rng(0))
    rng = np.random.default_rng(seed)
    points = np.column_stack([rng.uniform(0, width, (n, 2)), rng.uniform(-3, 3, (n, 2))])
    for x in points:
        learner.reset(x)
    return learner, rng, points


def _assert_window_is_dense(learner, rng, points):
    """With random weights, V and A_j at each point equal the dense sum over every rule."""
    learner.set_weights(v=rng.uniform(-100, 100, learner.net.n_rules),
                        w=rng.uniform(-50, 50, (learner.net.n_rules, 4)))
    for x in points:
        dense_v, dense_a = learner.dense_value_and_actions(x)
        assert abs(learner.value(x) - dense_v) <= 1e-12 * max(1.0, abs(dense_v))
        for a, d in zip(learner.action_values(x), dense_a):
            assert abs(a - d) <= 1e-12 * max(1.0, abs(d))


def test_a_wide_neighbour_offset_makes_few_functions_and_the_window_stays_exact():
    cfg = LearnerConfig(sigma=0.5, inputs="position+neighbour", neighbour_sigma=1.5)
    assert cfg.input_sigmas(4) == (0.5, 0.5, 1.5, 1.5)
    assert LearnerConfig(sigma=0.5, neighbour_sigma=1.5).input_sigmas(2) == (0.5, 0.5)
    learner, rng, points = _grown(cfg, seed=5, n=300, width=10)
    counts = learner.net.mf_counts
    assert counts[2] <= 4 and counts[3] <= 4 and counts[0] >= 10, counts
    _assert_window_is_dense(learner, rng, points[:50])


def test_an_additive_net_makes_rules_within_each_group_only():
    net = FuzzyNet(4, sigma=0.5, threshold=0.4, groups=[(0, 2), (2, 4)])
    assert net.groups == [(0, 2), (2, 4)]
    assert net.grow([0.0, 0.0, 0.0, 0.0]) == 2  # one rule over (x, y), one over (dx, dy)
    assert net.grow([2.0, 0.0, 0.0, 0.0]) == 1  # a new x function: one more position rule
    assert net.grow([2.0, 2.0, 2.0, 0.0]) == 2 + 1  # a new y function: 2 rules; dx: 1
    assert net.mf_counts == [2, 2, 2, 1] and net.n_rules == 2 * 2 + 2 * 1
    mfs = net.rule_mfs
    position = (mfs[:, :2] >= 0).all(axis=1)
    assert (mfs[position][:, 2:] == -1).all() and (mfs[~position][:, :2] == -1).all()
    assert sorted(map(tuple, mfs[position][:, :2].tolist())) == [(0, 0), (0, 1), (1, 0), (1, 1)]
    a = net.activation([1.0, 1.0, 1.0, 0.0])
    assert a.group_ends == (4, 6) and a.group_sums[0] + a.group_sums[1] == pytest.approx(a.phi_sum)
    phi = dense_activation(net, [1.0, 1.0, 1.0, 0.0])
    assert sorted(a.phi) == pytest.approx(sorted(phi), abs=1e-15)
    with pytest.raises(ValueError, match=r"groups must be distinct \(start, end\) ranges"):
        FuzzyNet(4, sigma=0.5, threshold=0.4, groups=[(0, 2), (2, 3)])


def test_an_additive_net_restores_and_rejects_a_table_that_mixes_groups():
    net = FuzzyNet(4, sigma=0.5, threshold=0.4, groups=[(0, 2), (2, 4)])
    for x in ([0.0, 0.0, 0.0, 0.0], [2.0, 1.0, -1.5, 1.5], [4.0, 2.0, 1.5, -1.5]):
        net.grow(x)
    copy = FuzzyNet(4, sigma=0.5, threshold=0.4, groups=[(0, 2), (2, 4)])
    copy.restore(net.centres, net.rule_mfs)
    assert np.array_equal(copy.rule_mfs, net.rule_mfs)
    x = [1.0, 1.0, 0.5, -0.5]
    assert copy.activation(x) == net.activation(x)
    bad = net.rule_mfs.copy()
    bad[0, 2] = 0  # a position rule with an offset function too
    with pytest.raises(ValueError, match="Cartesian product of the membership functions within"):
        copy.restore(net.centres, bad)
    with pytest.raises(ValueError, match="Cartesian product"):
        copy.restore(net.centres, net.rule_mfs[:-1])


def test_an_additive_learner_adds_the_two_nets_and_the_window_stays_exact():
    cfg = LearnerConfig(sigma=0.5, inputs="position+neighbour", neighbour_sigma=1.5,
                        neighbour_rules="additive")
    assert cfg.input_groups(4) == ((0, 2), (2, 4)) and LearnerConfig().input_groups(2) == ((0, 2),)
    learner, rng, points = _grown(cfg, seed=5, n=300, width=10)
    counts = learner.net.mf_counts
    assert learner.net.n_rules == counts[0] * counts[1] + counts[2] * counts[3]
    _assert_window_is_dense(learner, rng, points[:50])
    # V is the sum of the two groups' Eq. 4, not one Eq. 4 over their union
    a = learner.net.activation(points[0])
    v = learner.v
    (end0, _), (sum0, sum1) = a.group_ends, a.group_sums
    by_hand = (sum(v[k] * p for k, p in zip(a.rules[:end0], a.phi[:end0])) / sum0
               + sum(v[k] * p for k, p in zip(a.rules[end0:], a.phi[end0:])) / sum1)
    assert learner.value(points[0]) == pytest.approx(by_hand, rel=1e-12)


def test_overlapping_groups_add_a_position_net_beside_the_product():
    cfg = LearnerConfig(sigma=0.5, inputs="position+neighbour", neighbour_sigma=1.5,
                        neighbour_rules="product+position")
    assert cfg.input_groups(4) == ((0, 2), (0, 4))
    learner, rng, points = _grown(cfg, seed=6, n=200, width=6)
    c = learner.net.mf_counts
    assert learner.net.n_rules == c[0] * c[1] + c[0] * c[1] * c[2] * c[3]
    _assert_window_is_dense(learner, rng, points[:40])
    copy = FuzzyNet(4, sigma=0.5, threshold=0.4, sigmas=cfg.input_sigmas(4),
                    groups=cfg.input_groups(4))
    copy.restore(learner.net.centres, learner.net.rule_mfs)
    assert copy.activation(points[3]) == learner.net.activation(points[3])
