import math

import numpy as np
import pytest

from swarm_nf_ros.baselines import QLearning, SarsaLambda, make_tabular
from swarm_nf_ros.config import BaselineConfig, LearnerConfig
from swarm_nf_ros.errors import ConfigError

LEARNER = LearnerConfig(gamma=0.9, temperature=0.1, v_init=1.0)


def _q(alpha=0.5, q_init=0.0, seed=0):
    return QLearning(BaselineConfig("qlearning", alpha=alpha, q_init=q_init), LEARNER, 5, 4,
                     np.random.default_rng(seed))


def _sarsa(alpha=0.5, trace_decay=0.8, q_init=0.0, seed=0):
    return SarsaLambda(BaselineConfig("sarsa", alpha=alpha, trace_decay=trace_decay,
                                      q_init=q_init), LEARNER, 5, 4, np.random.default_rng(seed))


def test_cells_are_table_rows_and_anything_else_is_refused():
    q = _q()
    assert q.q.shape == (20, 4)
    assert q.state((1.0, 1.0)) == 0 and q.state((5.0, 1.0)) == 4 and q.state((2.0, 3.0)) == 11
    for bad in ((0.0, 1.0), (6.0, 1.0), (1.0, 5.0), (1.5, 2.0)):
        with pytest.raises(ValueError, match="is not a cell of the 5 x 4 grid"):
            q.state(bad)


def test_q_init_defaults_to_the_critics_v_init():
    assert (make_tabular(BaselineConfig("sarsa"), LEARNER, 5, 4, np.random.default_rng(0)).q
            == 1.0).all()
    assert (_q(q_init=-2.0).q == -2.0).all()


def test_q_learning_moves_q_toward_reward_plus_discounted_best_next_value():
    q = _q(alpha=0.5)
    s, s2 = q.state((2, 2)), q.state((3, 2))
    q.q[s2] = [1.0, 2.0, 3.0, 0.0]
    q.reset((2, 2))
    a = q.act()
    td = q.update(-1.0, (3, 2), False)
    assert td == pytest.approx(-1.0 + 0.9 * 3.0)
    assert q.q[s, a] == pytest.approx(0.5 * (-1.0 + 0.9 * 3.0))
    assert np.count_nonzero(q.q) == 3 + 1  # Q(s2, .) as set, and Q(s, a): nothing else


def test_q_learning_arrival_is_terminal_and_the_cap_is_not():
    q = _q(alpha=1.0)
    q.q[q.state((5, 4))] = 50.0
    q.reset((4, 4))
    a = q.act()
    q.update(100.0, (5, 4), True)
    assert q.q[q.state((4, 4)), a] == 100.0  # no bootstrap from the goal cell
    q.reset((4, 4))
    a = q.act()
    q.update(0.0, (5, 4), False)  # the same step cut by the cap bootstraps
    assert q.q[q.state((4, 4)), a] == pytest.approx(0.9 * 50.0)


def test_sarsa_lambda_credits_earlier_steps_through_the_traces():
    sarsa = _sarsa(alpha=0.5, trace_decay=0.8)
    s0, s1 = sarsa.state((1, 1)), sarsa.state((2, 1))
    sarsa.reset((1, 1))
    a0 = sarsa.act()
    assert sarsa.update(1.0, (2, 1), False) == pytest.approx(1.0)  # 1 + 0.9 Q(s1, a1) - 0
    assert sarsa.q[s0, a0] == pytest.approx(0.5)
    assert sarsa.e[s0, a0] == pytest.approx(0.9 * 0.8)
    a1 = sarsa.act()
    assert sarsa.update(10.0, (3, 1), True) == pytest.approx(10.0)
    assert sarsa.q[s1, a1] == pytest.approx(5.0)
    assert sarsa.q[s0, a0] == pytest.approx(0.5 + 0.5 * 10.0 * 0.72)
    assert np.count_nonzero(sarsa.q) == 2
    sarsa.reset((1, 1))
    assert not sarsa.e.any()  # traces end with the episode


def test_sarsa_bootstraps_on_the_action_it_then_takes():
    sarsa = _sarsa(alpha=1.0, trace_decay=0.0)
    s1 = sarsa.state((2, 1))
    sarsa.q[s1] = [0.0, 0.05, 0.1, 0.15]  # close values: the Boltzmann draw varies
    for _ in range(200):
        sarsa.reset((1, 1))
        a0 = sarsa.act()
        before = sarsa.q[s1].copy()
        sarsa.update(0.0, (2, 1), False)
        a1 = sarsa.act()
        assert sarsa.q[sarsa.state((1, 1)), a0] == pytest.approx(0.9 * before[a1])


def test_boltzmann_draws_follow_the_softmax_at_the_temperature():
    q = _q(seed=3)
    q.q[0] = [0.0, 0.1, 0.2, -1.0]
    draws = np.bincount([q.choose(0, False) for _ in range(20000)], minlength=4) / 20000
    e = np.exp(np.array([0.0, 0.1, 0.2, -1.0]) / 0.1)
    assert np.allclose(draws, e / e.sum(), atol=0.01)
    assert q.choose(0, True) == 2
    q.q[0] = [1.0, 3.0, 3.0, 0.0]
    assert q.choose(0, True) == 1  # the first of the largest, as the fuzzy learner's argmax


def test_same_stream_same_actions():
    a, b = _q(seed=9), _q(seed=9)
    a.reset((1, 1))
    b.reset((1, 1))
    assert [a.act() for _ in range(50)] == [b.act() for _ in range(50)]


def test_learning_off_freezes_the_table():
    for learner in (_q(q_init=1.0), _sarsa(q_init=1.0)):
        learner.learning = False
        learner.reset((1, 1))
        learner.act()
        learner.update(-1.0, (1, 1), False)
        assert (learner.q == 1.0).all()


def test_act_before_reset_is_an_error():
    with pytest.raises(RuntimeError, match="before reset"):
        _q().act()


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [({"alpha": 0.0}, "alpha: must be a number in (0, 1]"),
     ({"alpha": math.nan}, "alpha"),
     ({"trace_decay": 1.5}, "trace_decay: must be a number in [0, 1]"),
     ({"algorithm": "dqn"}, "algorithm: must be one of"),
     ({"q_init": math.inf}, "q_init: must be a finite number")],
)
def test_bad_baseline_settings_name_the_field(kwargs, message):
    with pytest.raises(ConfigError) as info:
        BaselineConfig(**kwargs)
    assert message in str(info.value)
