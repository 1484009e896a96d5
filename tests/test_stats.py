import math

import numpy as np
import pytest

from swarm_nf_ros.stats import holm, permutation_p, trials_to_reach


def test_trials_to_reach_is_the_trial_that_ends_the_first_window_at_or_below_the_threshold():
    steps = [500] * 100 + [100] * 100
    # Trials 76-125 are 25 x 500 + 25 x 100: the first 50-trial mean of 300, at trial 125.
    assert trials_to_reach(steps, 300) == 125
    assert trials_to_reach(steps, 100) == 150  # trials 101-150, all 100
    assert trials_to_reach(steps, 99) is None
    assert trials_to_reach([1] * 10, 5) is None  # shorter than the window


def test_trials_to_reach_on_a_hand_made_curve():
    # Means of 3: (9+9+3)/3 = 7 at trial 3, (9+3+3)/3 = 5 at trial 4, (3+3+3)/3 = 3 at trial 5.
    curve = [9, 9, 3, 3, 3, 3]
    assert trials_to_reach(curve, 7, window=3) == 3
    assert trials_to_reach(curve, 5, window=3) == 4
    assert trials_to_reach(curve, 4, window=3) == 5
    assert trials_to_reach([2, 2, 2], 2, window=3) == 3  # never before the window is full


def test_permutation_p_exact_by_hand():
    # a = [0, 1], b = [2, 3]: of the 6 relabellings two ({0,1} and {2,3}) are as extreme.
    assert permutation_p([0, 1], [2, 3]) == pytest.approx(2 / 6)
    assert permutation_p([1, 2, 3], [1, 2, 3]) == 1.0


def test_a_monte_carlo_p_counts_the_observed_labelling_as_a_draw():
    """20 + 20 values (C(40, 20) relabellings, too many to enumerate): no random relabelling
    is as extreme as two groups that do not overlap, so p = (0 + 1) / (draws + 1)."""
    a, b = list(range(20)), list(range(100, 120))
    assert math.comb(40, 20) > 200_000
    assert permutation_p(a, b, draws=999) == 1 / 1000
    assert permutation_p(a, b, draws=99) == 1 / 100
    same = list(np.linspace(0, 1, 40))
    assert permutation_p(same[::2], same[1::2], draws=999) > 0.5


def test_permutation_p_separates_clearly_different_groups():
    a = [100, 110, 120, 105, 115, 108, 112, 118, 102, 111]
    b = [200, 210, 190, 205, 215, 198, 202, 208, 195, 212]
    assert permutation_p(a, b) < 0.001
    with pytest.raises(ValueError):
        permutation_p([], [1.0])


def test_holm_by_hand():
    # Sorted 0.01, 0.02, 0.03, 0.5 times 4, 3, 2, 1: 0.04, 0.06, 0.06, 0.5, each kept at
    # least as large as the one before, in the order given.
    assert holm([0.03, 0.5, 0.01, 0.02]) == pytest.approx([0.06, 0.5, 0.04, 0.06])
    assert holm([0.4, 0.6]) == [0.8, 0.8]  # capped at 1 and monotone
    assert holm([0.9, 0.9, 0.9]) == [1.0, 1.0, 1.0]
    assert holm([]) == []
    assert holm([0.02]) == [0.02]
