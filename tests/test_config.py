import pytest

from swarm_nf_ros.config import (
    LearnerConfig,
    RewardConfig,
    ScenarioConfig,
    apply_overrides,
    parse_override,
)
from swarm_nf_ros.errors import ConfigError, UnknownScenarioError
from swarm_nf_ros.scenarios import SCENARIOS, get_scenario, load_yaml, resolve


def test_learner_defaults_are_table_i():
    cfg = LearnerConfig()
    assert (cfg.sigma, cfg.threshold, cfg.v_init, cfg.w_init) == (0.1, 0.4, 1.0, 0.25)
    assert (cfg.beta_v, cfg.beta_w, cfg.gamma, cfg.temperature) == (0.3, 0.3, 0.9, 0.1)
    assert cfg.n_actions == 4 and cfg.actor_normalization == "firing"


def test_reward_defaults_are_table_i():
    r = get_scenario("paper-b-swarm-printed").rewards
    assert (r.goal, r.crash, r.r_swarm, r.r_a_swarm, r.min_dis, r.max_dis) == (
        100.0, -1.0, 1.0, -1.0, 1.5, 3.0,
    )
    assert r.swarm and not get_scenario("paper-b-individual").rewards.swarm


def test_presets_have_the_papers_starts():
    assert get_scenario("paper-a").world.starts == ((1.0, 1.0),)
    assert get_scenario("paper-b-swarm").world.starts == ((1.0, 4.0), (3.0, 1.0))
    assert get_scenario("paper-c3").world.n_agents == 3
    assert get_scenario("paper-c4").world.n_agents == 4
    assert get_scenario("paper-d").world.starts == ((1.0, 22.0), (19.0, 1.0))
    assert get_scenario("paper-d").experiment.pretrain == "paper-b-swarm"
    assert set(SCENARIOS) >= {"paper-a", "paper-b-individual", "paper-b-swarm"}


def test_unknown_scenario_names_the_known_ones():
    with pytest.raises(UnknownScenarioError, match="unknown scenario 'paper-z'.*paper-a"):
        get_scenario("paper-z")


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("learner.sigma=-1", "learner.sigma: must be > 0"),
        ("learner.gamma=1.5", "learner.gamma: must be in"),
        ("learner.actor_normalization=both", "actor_normalization: must be one of"),
        ("learner.temperature=0", "temperature"),
        ("learner.sigma=abc", "learner.sigma: must be a number"),
        ("learner.bogus=1", "learner.bogus: unknown key"),
        ("world.starts=[[0, 1]]", r"world.starts\[0\]: must lie inside the arena"),
        ("world.starts=[[1, 1], [1, 1]]", "must differ"),
        ("world.starts=[[1.5, 1]]", "whole cell"),
        ("world.max_steps=0", "world.max_steps"),
        ("world.goals=[{x: [5, 2], y: [1, 1]}]", "min <= max"),
        ("rewards.max_dis=1", "rewards.max_dis: must be >= min_dis"),
        ("rewards.swarm=yes please", "rewards.swarm: must be true or false"),
        ("rewards.swarm_rule=both", r"rewards.swarm_rule: must be one of \['printed'"),
        ("rewards.swarm_rule=1", "rewards.swarm_rule: must be one of"),
        ("rewards.shaping_gamma=1.5", r"rewards.shaping_gamma: must be in \[0, 1\]"),
        ("rewards.shaping_gamma=.nan", "rewards.shaping_gamma: must be a finite number"),
        ("experiment.runs=0", "experiment.runs"),
        ("experiment.episodes=1.5", "experiment.episodes: must be an integer"),
    ],
)
def test_bad_values_name_the_field(override, message):
    with pytest.raises(ConfigError, match=message):
        apply_overrides(get_scenario("paper-b-swarm"), [parse_override(override)])


def test_swarm_rule_defaults_and_presets():
    assert RewardConfig().swarm_rule == "printed" and RewardConfig().shaping_gamma is None
    assert get_scenario("paper-b-swarm-printed").rewards == RewardConfig(swarm=True)
    printed = get_scenario("paper-b-swarm-printed")
    assert printed.world == get_scenario("paper-b-swarm").world
    for name in ("paper-b-swarm", "paper-c3", "paper-c4", "paper-d"):
        r = get_scenario(name).rewards
        assert (r.swarm, r.swarm_rule, r.r_swarm, r.r_a_swarm) == (True, "new_cell", 0.3, -0.3), name
        learner = get_scenario(name).learner
        assert (learner.gamma, learner.v_init) == (0.998, 100.0), name
    ok = apply_overrides(get_scenario("paper-b-swarm"), [
        parse_override("rewards.swarm_rule=shaping"), parse_override("rewards.shaping_gamma=1"),
    ])
    assert ok.rewards.swarm_rule == "shaping" and ok.rewards.shaping_gamma == 1.0


def test_swarm_rewards_need_two_agents():
    with pytest.raises(ConfigError, match="at least two agents"):
        apply_overrides(get_scenario("paper-a"), [parse_override("rewards.swarm=true")])


def test_override_syntax():
    assert parse_override("learner.gamma=0.99") == {"learner": {"gamma": 0.99}}
    with pytest.raises(ConfigError, match="section.key=value"):
        parse_override("gamma")


def test_yaml_from_a_preset_with_changes(tmp_path):
    path = tmp_path / "mine.yaml"
    path.write_text(
        "scenario: paper-b-swarm\n"
        "learner: {gamma: 0.99}\n"
        "world:\n  width: 20\n  height: 20\n  starts: [[1, 1], [2, 2]]\n"
        "  goals: [{x: [18, 20], y: [18, 20]}]\n"
        "experiment: {runs: 2}\n"
    )
    s = load_yaml(path)
    assert s.name == "mine" and s.learner.gamma == 0.99 and s.learner.sigma == 0.1
    assert s.world.width == 20 and s.world.goals[0].x == (18.0, 20.0)
    assert s.rewards.swarm and s.experiment.runs == 2


def test_yaml_without_a_preset(tmp_path):
    path = tmp_path / "plain.yaml"
    path.write_text("name: plain\nworld: {starts: [[2, 3]]}\n")
    s = load_yaml(path)
    assert isinstance(s, ScenarioConfig) and s.world.starts == ((2.0, 3.0),)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("", "file is empty"),
        ("learner: [1, 2\n", "not valid YAML at line"),
        ("- 1\n- 2\n", "must be a mapping of sections"),
        ("scenario: nope\n", "unknown scenario 'nope'"),
        ("learner: {sigma: 0}\n", r"bad.yaml: learner.sigma: must be > 0"),
        ("learnr: {}\n", "learnr: unknown key"),
    ],
)
def test_bad_yaml_files(tmp_path, text, message):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=message):
        load_yaml(path)


def test_missing_yaml_file(tmp_path):
    with pytest.raises(ConfigError, match="cannot read"):
        load_yaml(tmp_path / "nope.yaml")


def test_the_example_file_loads():
    from pathlib import Path

    s = load_yaml(Path(__file__).parent.parent / "config" / "example.yaml")
    assert s.name == "example-wide-band" and s.rewards.max_dis == 4.0


def test_the_example_maze_loads_with_its_walls():
    from pathlib import Path

    s = load_yaml(Path(__file__).parent.parent / "config" / "example_maze.yaml")
    assert s.world.space == "continuous" and s.learner.actions == "combined"
    assert len(s.world.obstacles) == 2 and s.world.walls == (((26.0, 6.0), (32.0, 12.0)),)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("world: {obstacles: [{x: [1, 2], y: [1, 2]}]}\n", "world.obstacles: need space: continuous"),
        ("scenario: paper-II-swarm\nworld: {walls: [[1, 2, 3, 4]]}\n",
         r"world.walls\[0\]: must be a list of 2 values"),
        ("scenario: paper-II-swarm\nworld: {obstacles: [{x: [0, 3], y: [0, 3]}]}\n",
         r"world.starts\[0\]: lies in obstacles\[0\]"),
        ("scenario: paper-II-swarm\nworld: {walls: [[[0, 1], [5, 1]]]}\n",
         r"world.starts\[0\]: lies on walls\[0\]"),
        ("scenario: paper-II-swarm\nworld: {starts: [[1, 1], [1.2, 1]]}\n",
         r"world.starts\[1\]: is closer than 2 \* agent_radius"),
        ("scenario: paper-II-swarm\nworld: {starts: [[-1, 1], [2, 1]]}\n",
         r"world.starts\[0\]: must lie inside the arena \[0, 36\]"),
        ("scenario: paper-II-swarm\nworld: {space: hex}\n", "world.space: must be one of"),
        ("scenario: paper-II-swarm\nworld: {obstacles: [{x: [3, 2], y: [0, 1]}]}\n",
         r"x: must be \[min, max\]"),
        ("scenario: paper-II-swarm\nworld: {step_length: 0}\n", "world.step_length: must be > 0"),
        ("scenario: paper-II-swarm\nworld: {space: grid, obstacles: []}\n",
         "learner.actions: combined moves need world.space: continuous"),
        ("scenario: paper-II-swarm\nlearner: {actor_bound: -1}\n", "learner.actor_bound"),
    ],
)
def test_bad_arena_yaml(tmp_path, text, message):
    path = tmp_path / "arena.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=message):
        load_yaml(path)


def test_paper_a_takes_eq12_with_the_policy_gradient_factor():
    assert get_scenario("paper-a").learner == LearnerConfig(actor_update="policy_gradient")
    printed = apply_overrides(get_scenario("paper-a"), [parse_override("learner.actor_update=printed")])
    assert printed.learner == LearnerConfig()


def test_one_resolver_takes_a_preset_or_a_file_then_overrides_then_the_experiment(tmp_path):
    s = resolve("paper-a", None, ["learner.gamma=0.99"], episodes=7, seed=3, runs=2)
    assert (s.name, s.learner.gamma) == ("paper-a", 0.99)
    assert (s.experiment.episodes, s.experiment.seed, s.experiment.runs) == (7, 3, 2)
    assert resolve().name == "paper-b-swarm"
    path = tmp_path / "mine.yaml"
    path.write_text("scenario: paper-a\nlearner: {gamma: 0.95}\n")
    assert resolve(None, path, [{"learner": {"sigma": 0.2}}]).learner.sigma == 0.2
    with pytest.raises(ConfigError, match="not both"):
        resolve("paper-a", path)


def test_config_is_a_leaf_module():
    import ast
    from pathlib import Path as P

    import swarm_nf_ros.config as config

    tree = ast.parse(P(config.__file__).read_text())
    imported = {node.module for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)}
    imported |= {a.name for node in ast.walk(tree) if isinstance(node, ast.Import) for a in node.names}
    assert {m for m in imported if m and m.startswith("swarm_nf_ros")} == {"swarm_nf_ros.errors"}


def test_presets_carry_the_cap_their_documented_results_used():
    for name in ("paper-b-swarm", "paper-b-swarm-printed", "paper-c3", "paper-c4", "paper-d",
                 "paper-I-individual", "paper-I-swarm", "paper-II-individual", "paper-II-swarm"):
        assert get_scenario(name).world.max_steps == 2000, name
    for name in ("paper-a", "paper-b-individual"):
        assert get_scenario(name).world.max_steps == 10_000, name
