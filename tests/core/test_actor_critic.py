import math
import zipfile

import numpy as np
import pytest

from swarm_nf_ros.config import LearnerConfig
from swarm_nf_ros.core.actor_critic import FuzzyActorCritic
from swarm_nf_ros.errors import CheckpointError, ConfigError


def _two_rule_learner(normalization="firing"):
    """Rules at x = 0 and x = 1 (y = 0), sigma 0.5, so x = 0.5 fires both equally."""
    learner = FuzzyActorCritic(
        LearnerConfig(sigma=0.5, actor_normalization=normalization), 2, np.random.default_rng(0)
    )
    learner.reset([0.0, 0.0])
    learner.reset([1.0, 0.0])
    assert learner.net.n_rules == 2
    learner.set_weights(v=[1.0, 3.0], w=[[1.0, 0.0, 0.0, 0.0], [3.0, 0.0, 0.0, 0.0]])
    assert learner.w_sums.tolist() == [4.0, 0.0, 0.0, 0.0]
    return learner


def test_eq4_value_is_the_firing_weighted_mean():
    learner = _two_rule_learner()
    act = learner.net.activation([0.5, 0.0])
    assert act.phi == pytest.approx((math.exp(-0.5), math.exp(-0.5)))
    assert learner.value([0.5, 0.0]) == pytest.approx(2.0, abs=1e-15)


def test_eq5_firing_normalization_divides_by_sum_phi():
    learner = _two_rule_learner("firing")
    values = learner.action_values([0.5, 0.0])
    assert values == pytest.approx([2.0, 0.0, 0.0, 0.0], abs=1e-15)


def test_eq5_as_printed_divides_by_sum_of_weights():
    learner = _two_rule_learner("weights")
    values = learner.action_values([0.5, 0.0])
    # (1 * e^-0.5 + 3 * e^-0.5) / (1 + 3); actions with sum_k w_kj = 0 are undefined: 0.
    assert values == pytest.approx([math.exp(-0.5), 0.0, 0.0, 0.0], abs=1e-15)


def _one_rule(actor_weights, **config):
    """One rule at (1, 1): phi = 1 there, so A_j (Eq. 5) is w_0j exactly."""
    learner = FuzzyActorCritic(LearnerConfig(**config), 2, np.random.default_rng(1))
    learner.reset([1.0, 1.0])
    learner.set_weights(w=[actor_weights])
    return learner


def test_eq6_boltzmann_probabilities():
    learner = _one_rule([0.0, 0.1, 0.0, 0.0], temperature=0.1)
    p = learner.probabilities([1.0, 1.0])
    e = math.e
    assert p == pytest.approx([1 / (3 + e), e / (3 + e), 1 / (3 + e), 1 / (3 + e)])


def test_eq6_sampling_follows_the_probabilities():
    learner = _one_rule([0.25, 0.25 + 0.1 * math.log(3.0), 0.25, 0.25], temperature=0.1)
    p = learner.probabilities([1.0, 1.0])  # action 1 three times as likely
    assert p == pytest.approx([1 / 6, 3 / 6, 1 / 6, 1 / 6])
    counts = np.bincount([learner.act() for _ in range(6000)], minlength=4)
    assert counts / 6000 == pytest.approx(p, abs=0.02)
    assert learner.last_action_probability == pytest.approx(p[learner.last_action_index])


def test_greedy_takes_the_largest_action_value():
    learner = _one_rule([0.1, 0.2, 0.9, 0.3])
    assert learner.act(greedy=True) == 2


def test_eq10_to_12_one_update_by_hand():
    cfg = LearnerConfig()  # Table I: v0 1.0, w0 0.25, beta 0.3, gamma 0.9
    learner = FuzzyActorCritic(cfg, 2, np.random.default_rng(0))
    learner.reset([1.0, 1.0])
    a = learner.act()
    # A wall crash: reward -1, the agent stays. TD = -1 + 0.9 * 1 - 1 = -1.1.
    td = learner.update(-1.0, (1.0, 1.0), False)
    assert td == pytest.approx(-1.1)
    assert learner.v == pytest.approx([1.0 - 0.33])
    expected = [0.25] * 4
    expected[a] = 0.25 - 0.33
    assert learner.w[0] == pytest.approx(expected)
    # A move to a new cell: its rule starts at v0 = 1. TD = 0 + 0.9 * 1 - 0.67.
    b = learner.act()
    td = learner.update(0.0, (2.0, 1.0), False)
    assert td == pytest.approx(0.9 - 0.67)
    assert learner.v[0] == pytest.approx(0.67 + 0.3 * (0.9 - 0.67))
    assert learner.v[1] == 1.0
    assert learner.w[0][b] == pytest.approx(expected[b] + 0.3 * (0.9 - 0.67))


def test_eq12_policy_gradient_scales_the_step_by_one_minus_p():
    cfg = LearnerConfig(actor_update="policy_gradient")
    learner = FuzzyActorCritic(cfg, 2, np.random.default_rng(0))
    learner.reset([1.0, 1.0])
    learner.set_weights(w=[[0.25, 0.25 + 0.1 * math.log(3.0), 0.25, 0.25]])  # P = 1/6, 3/6, 1/6, 1/6
    a = learner.act()
    p = [1 / 6, 3 / 6, 1 / 6, 1 / 6][a]
    assert learner.last_action_probability == pytest.approx(p)
    before = list(learner.w[0])
    td = learner.update(-1.0, (1.0, 1.0), False)  # crash: TD = -1 + 0.9 * 1 - 1
    assert td == pytest.approx(-1.1)
    assert learner.v == pytest.approx([1.0 - 0.33])  # Eq. 11 unchanged
    expected = list(before)
    expected[a] = before[a] + 0.3 * -1.1 * (1 - p)
    assert learner.w[0] == pytest.approx(expected, abs=1e-15)


def test_eq12_policy_gradient_stops_gaining_once_an_action_is_certain():
    # The printed step adds beta_w * TD however sure the policy already is; the policy-gradient
    # step adds almost nothing to an action of probability ~1, so a later better one can win.
    gains = {}
    for update in ("printed", "policy_gradient"):
        learner = FuzzyActorCritic(LearnerConfig(actor_update=update), 2, np.random.default_rng(0))
        learner.reset([1.0, 1.0])
        learner.set_weights(w=[[5.0, 0.0, 0.0, 0.0]])  # action 0: P = 1 - 6e-22 at T = 0.1
        assert learner.act() == 0
        learner.update(10.0, (1.0, 1.0), False)  # TD = 10 + 0.9 * 1 - 1 = 9.9
        gains[update] = learner.w[0][0] - 5.0
    assert gains["printed"] == pytest.approx(0.3 * 9.9)
    assert 0.0 <= gains["policy_gradient"] < 1e-15


def test_terminal_update_has_no_next_value():
    learner = FuzzyActorCritic(LearnerConfig(), 2, np.random.default_rng(0))
    learner.reset([1.0, 1.0])
    learner.act()
    assert learner.update(100.0, (1.0, 2.0), True) == pytest.approx(100.0 - 1.0)
    with pytest.raises(RuntimeError, match="before reset"):
        learner.act()


def test_no_learning_freezes_weights_but_not_the_net():
    learner = FuzzyActorCritic(LearnerConfig(), 2, np.random.default_rng(0))
    learner.learning = False
    learner.reset([1.0, 1.0])
    learner.act()
    learner.update(-1.0, (2.0, 1.0), False)
    assert learner.v.tolist() == [1.0, 1.0] and learner.w[0].tolist() == [0.25] * 4


def _trained(steps=300, seed=0):
    rng = np.random.default_rng(seed)
    learner = FuzzyActorCritic(LearnerConfig(), 2, np.random.default_rng(seed))
    x = (1.0, 1.0)
    learner.reset(x)
    for _ in range(steps):
        a = learner.act()
        x = (float(np.clip(x[0] + rng.integers(-1, 2), 1, 10)), float(np.clip(x[1] + a % 2, 1, 10)))
        learner.update(float(rng.normal()), x, False)
    return learner


def test_save_load_round_trip_continues_identically(tmp_path):
    a = _trained()
    path = a.save(tmp_path / "a.npz")
    b = FuzzyActorCritic.load(path)
    assert np.array_equal(b.v, a.v) and np.array_equal(b.w, a.w)
    assert np.array_equal(b.w_sums, a.w_sums) and b.net.centres == a.net.centres
    assert np.array_equal(b.net.rule_mfs, a.net.rule_mfs) and b.config == a.config
    for learner in (a, b):
        learner.reset((3.0, 4.0))
    assert [a.act() for _ in range(50)] == [b.act() for _ in range(50)]


def test_load_with_new_hyperparameters_but_same_structure(tmp_path):
    path = _trained().save(tmp_path / "a.npz")
    b = FuzzyActorCritic.load(path, LearnerConfig(temperature=0.05))
    assert b.config.temperature == 0.05
    with pytest.raises(CheckpointError, match="sigma"):
        FuzzyActorCritic.load(path, LearnerConfig(sigma=0.5))
    with pytest.raises(CheckpointError, match="saved with inputs='position'"):
        FuzzyActorCritic.load(path, LearnerConfig(inputs="position+neighbour"))
    with pytest.raises(CheckpointError, match="saved with neighbour_sigma=None"):
        FuzzyActorCritic.load(path, LearnerConfig(neighbour_sigma=1.5))


def test_load_bad_files(tmp_path):
    with pytest.raises(CheckpointError, match="no such learner file"):
        FuzzyActorCritic.load(tmp_path / "missing.npz")
    empty = tmp_path / "empty.npz"
    empty.write_bytes(b"")
    with pytest.raises(CheckpointError, match="not a readable learner file"):
        FuzzyActorCritic.load(empty)
    good = _trained().save(tmp_path / "good.npz")
    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    with pytest.raises(CheckpointError, match="not a readable learner file"):
        FuzzyActorCritic.load(truncated)
    other = tmp_path / "other.npz"
    np.savez(other, x=np.zeros(3))
    with pytest.raises(CheckpointError, match="no metadata"):
        FuzzyActorCritic.load(other)


def test_load_rejects_another_version(tmp_path):
    import json

    arrays = _trained().state_arrays()
    meta = json.loads(str(arrays["meta"]))
    meta["version"] = 99
    arrays["meta"] = np.array(json.dumps(meta))
    path = tmp_path / "v99.npz"
    np.savez(path, **arrays)
    with pytest.raises(CheckpointError, match="version 99"):
        FuzzyActorCritic.load(path)
    assert zipfile.is_zipfile(path)


def test_epsilon_floor_mixes_eq6_with_the_uniform():
    eps = 0.2
    learner = _one_rule([5.0, 0.0, 0.0, 0.0], temperature=0.1, epsilon=eps)
    p = learner.probabilities([1.0, 1.0])  # Eq. 6 alone: action 0 with P = 1 - 6e-22
    assert p == pytest.approx([1 - eps + eps / 4, eps / 4, eps / 4, eps / 4], abs=1e-12)
    counts = np.bincount([learner.act() for _ in range(8000)], minlength=4)
    assert counts / 8000 == pytest.approx(p, abs=0.02)
    assert learner.last_action_probability == pytest.approx(p[learner.last_action_index])


def test_epsilon_must_be_a_probability():
    for bad in (-0.1, 1.0, float("nan")):
        with pytest.raises(ConfigError, match="epsilon"):
            LearnerConfig(epsilon=bad)


def test_repeat_heat_warms_a_state_the_trial_keeps_returning_to():
    learner = _one_rule([1.0, 0.0, 0.0, 0.0], temperature=0.1, repeat_heat=1.0)
    cold = learner.probabilities([1.0, 1.0])
    e = math.exp(1.0 / 0.1)
    assert cold[0] == pytest.approx(e / (e + 3))  # first visit: T as given
    for _ in range(10):
        learner.act()  # ten decisions at the same state (phi = 1 there)
    t = 0.1 * (1 + 1.0 * 10)
    e = math.exp(1.0 / t)
    assert learner.probabilities([1.0, 1.0])[0] == pytest.approx(e / (e + 3))
    learner.reset([1.0, 1.0])  # a new trial forgets the repetitions
    assert learner.probabilities([1.0, 1.0]) == pytest.approx(cold)
    assert learner.act(greedy=True) == 0  # argmax is not affected


@pytest.mark.parametrize("heat_rules", ["all", "actor"])
def test_heat_rules_actor_leaves_a_place_revisited_at_another_offset_cold(heat_rules):
    """Rule groups: the product over (x, y, dx, dy) carries the actor and half the critic, the
    position's own rules the other half of the critic. Ten decisions at offset (1, 0) fire the
    position's rule at (4, 4) as much as the product's; at offset (-2, 2) the place is the same
    and the product's rule there has never fired."""
    config = LearnerConfig(
        actions="combined", sigma=0.5, temperature=0.1, repeat_heat=1.0, heat_rules=heat_rules,
        inputs="position+neighbour", neighbour_sigma=1.0, neighbour_rules="product+position-critic",
    )
    learner = FuzzyActorCritic(config, 4, np.random.default_rng(0))
    here, other = [4.0, 4.0, 1.0, 0.0], [4.0, 4.0, -2.0, 2.0]
    learner.reset(other)  # grows the product's rule at the other offset
    learner.reset(here)
    learner.set_weights(w=[[1.0, 0.0, 0.0, 0.0]] * learner.net.n_rules)
    cold_here, cold_other = learner.probabilities(here), learner.probabilities(other)
    for _ in range(10):
        learner.act()
    assert learner.probabilities(here)[0] < 0.9 * cold_here[0]  # heated under both rules
    warmed = learner.probabilities(other)[0]
    if heat_rules == "actor":
        assert warmed == pytest.approx(cold_other[0], rel=1e-3)
    else:
        assert warmed < 0.9 * cold_other[0]  # the position's rule heats the other offset


def test_repeat_heat_must_not_be_negative():
    with pytest.raises(ConfigError, match="repeat_heat"):
        LearnerConfig(repeat_heat=-1.0)


def _with_meta(tmp_path, name, change):
    import json

    arrays = _trained().state_arrays()
    meta = json.loads(str(arrays["meta"]))
    change(meta)
    arrays["meta"] = np.array(json.dumps(meta))
    path = tmp_path / name
    np.savez(path, **arrays)
    return path


@pytest.mark.parametrize(
    ("name", "change", "message"),
    [
        ("no_config.npz", lambda m: m.pop("config"), "config"),
        ("no_inputs.npz", lambda m: m.pop("n_inputs"), "inconsistent learner file"),
        ("bad_rng.npz", lambda m: m.update(rng_kind="__class__"), "unknown bit generator"),
        ("bad_state.npz", lambda m: m.update(rng={"nonsense": 1}), "inconsistent learner file"),
    ],
)
def test_load_refuses_a_malformed_file_with_one_message(tmp_path, name, change, message):
    with pytest.raises(CheckpointError, match=message):
        FuzzyActorCritic.load(_with_meta(tmp_path, name, change))


@pytest.mark.parametrize("key, value", [("v", np.nan), ("w", np.inf)])
def test_a_learner_with_non_finite_weights_is_refused_in_one_line(tmp_path, key, value):
    arrays = _trained().state_arrays()
    arrays[key] = arrays[key].copy()
    arrays[key].flat[0] = value
    path = tmp_path / "nan.npz"
    np.savez(path, **arrays)
    with pytest.raises(CheckpointError) as info:
        FuzzyActorCritic.load(path)
    assert str(info.value) == (f"{path}: 1 of {arrays[key].size} values of {key} are not finite "
                               "(NaN or infinite): not a learner to go on from")


def test_an_additive_learner_saves_and_continues_identically(tmp_path):
    cfg = LearnerConfig(sigma=0.5, inputs="position+neighbour", neighbour_sigma=1.5,
                        neighbour_rules="additive", actions="combined")
    a = FuzzyActorCritic(cfg, 4, np.random.default_rng(3))
    rng = np.random.default_rng(4)
    x = (1.0, 1.0, 0.5, -0.5)
    a.reset(x)
    for _ in range(300):
        dx, dy = a.act()
        x = (x[0] + 0.3 * dx, x[1] + 0.3 * dy, float(rng.uniform(-3, 3)), float(rng.uniform(-3, 3)))
        a.update(float(rng.normal()), x, False)
    b = FuzzyActorCritic.load(a.save(tmp_path / "a.npz"))
    assert np.array_equal(b.net.rule_mfs, a.net.rule_mfs) and np.array_equal(b.v, a.v)
    for learner in (a, b):
        learner.reset((3.0, 4.0, 1.0, 1.0))
    assert [a.act() for _ in range(50)] == [b.act() for _ in range(50)]
    product = LearnerConfig(sigma=0.5, inputs="position+neighbour", neighbour_sigma=1.5,
                            actions="combined")
    with pytest.raises(CheckpointError, match="saved with neighbour_rules='additive'"):
        FuzzyActorCritic.load(tmp_path / "a.npz", config=product)


@pytest.mark.parametrize("change, message", [
    ({"inputs": "position"}, "neighbour_rules: needs inputs: position\\+neighbour"),
    ({"actor_normalization": "weights"}, "neighbour_rules: needs actor_normalization"),
    ({"neighbour_rules": "sum"}, "neighbour_rules: must be one of"),
])
def test_neighbour_rules_are_validated(change, message):
    base = {"inputs": "position+neighbour", "neighbour_rules": "additive"}
    with pytest.raises(ConfigError, match=message):
        LearnerConfig(**{**base, **change})


def test_an_actor_only_offset_net_leaves_the_critic_to_the_position():
    cfg = LearnerConfig(sigma=0.5, inputs="position+neighbour", neighbour_sigma=1.5,
                        neighbour_rules="additive-actor")
    learner = FuzzyActorCritic(cfg, 4, np.random.default_rng(0))
    learner.reset((1.0, 1.0, 0.0, 0.0))
    learner.act()
    learner.update(-5.0, (1.2, 1.0, 0.5, 0.0), False)
    mfs = learner.net.rule_mfs
    offset = mfs[:, 0] < 0
    assert offset.sum() >= 1 and (learner.v[offset] == cfg.v_init).all()  # no Eq. 11 there
    assert (learner.v[~offset] != cfg.v_init).any() and (learner.w[offset] != cfg.w_init).any()
    for x in ((1.0, 1.0, 0.0, 0.0), (1.1, 0.9, 0.4, -0.2)):
        dense_v, dense_a = learner.dense_value_and_actions(x)
        assert learner.value(x) == pytest.approx(dense_v, rel=1e-12)
        assert learner.action_values(x) == pytest.approx(dense_a, rel=1e-12)
    position = FuzzyActorCritic(LearnerConfig(sigma=0.5), 2, np.random.default_rng(0))
    position.reset((1.0, 1.0))
    position.set_weights(v=learner.v[~offset])
    assert learner.value((1.1, 0.9, 0.4, -0.2)) == pytest.approx(position.value((1.1, 0.9)))


@pytest.mark.parametrize("rules, roles", [
    ("position-critic", ((True, False), (False, True))),
    ("product+position-critic", ((True, False), (True, True))),
])
def test_a_position_critic_values_the_position_and_acts_on_the_product(rules, roles):
    cfg = LearnerConfig(sigma=0.5, inputs="position+neighbour", neighbour_sigma=1.5,
                        neighbour_rules=rules, actions="combined")
    assert cfg.rule_roles(4) == roles
    learner = FuzzyActorCritic(cfg, 4, np.random.default_rng(1))
    x = (1.0, 1.0, 0.0, 0.0)
    learner.reset(x)
    for step in range(20):
        learner.act()
        x = (1.0 + 0.1 * step, 1.0, 0.3, -0.1 * step)
        learner.update(-1.0 + 0.2 * step, x, False)
    mfs = learner.net.rule_mfs
    position = (mfs[:, 2:] == -1).all(axis=1)
    assert position.any() and (~position).any()
    assert (learner.w[position] == cfg.w_init).all()  # the position's rules: no actor
    assert (learner.v[position] != cfg.v_init).any() and (learner.w[~position] != cfg.w_init).any()
    product_critic = roles[1][0]
    assert (learner.v[~position] != cfg.v_init).any() == product_critic
    for point in ((1.5, 1.0, 0.3, -1.0), (2.0, 1.2, 0.1, -1.5)):
        dense_v, dense_a = learner.dense_value_and_actions(point)
        assert learner.value(point) == pytest.approx(dense_v, rel=1e-12)
        assert learner.action_values(point) == pytest.approx(dense_a, rel=1e-12)
