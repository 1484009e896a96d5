import pytest

from swarm_nf_ros.stats import permutation_p, trials_to_reach


def test_trials_to_reach_is_the_first_window_at_or_below_the_threshold():
    steps = [500] * 100 + [100] * 100
    # The 50-trial mean first reaches <= 300 at trial 76 (25 x 500 + 25 x 100 = 300 mean).
    assert trials_to_reach(steps, 300) == 76
    assert trials_to_reach(steps, 100) == 101
    assert trials_to_reach(steps, 99) is None
    assert trials_to_reach([1] * 10, 5) is None  # shorter than the window


def test_permutation_p_exact_by_hand():
    # a = [0, 1], b = [2, 3]: of the 6 relabellings two ({0,1} and {2,3}) are as extreme.
    assert permutation_p([0, 1], [2, 3]) == pytest.approx(2 / 6)
    assert permutation_p([1, 2, 3], [1, 2, 3]) == 1.0


def test_permutation_p_separates_clearly_different_groups():
    a = [100, 110, 120, 105, 115, 108, 112, 118, 102, 111]
    b = [200, 210, 190, 205, 215, 198, 202, 208, 195, 212]
    assert permutation_p(a, b) < 0.001
    with pytest.raises(ValueError):
        permutation_p([], [1.0])
