import pytest

from swarm_nf_ros.cli import main
from swarm_nf_ros.scenarios import resolve
from swarm_nf_ros.sweep.spec import SpecError, load_spec

BASIC = """
scenarios: [paper-a]
variants:
  base: []
  fast-critic: ["learner.beta_v=0.5"]
control: base
seeds: [0, 1]
episodes: 200
"""


def test_the_issues_form_gives_a_cell_per_variant_and_seed_each_as_train_resolves_it(tmp_path):
    (tmp_path / "s.yaml").write_text(BASIC)
    spec = load_spec(tmp_path / "s.yaml")
    assert spec.name == "s"
    assert [(c.row.variant, c.seed) for c in spec.cells] == [
        ("base", 0), ("base", 1), ("fast-critic", 0), ("fast-critic", 1)]
    cell = spec.cells[3]
    assert cell.config == resolve("paper-a", None, ["learner.beta_v=0.5"], episodes=200, seed=1,
                                  runs=1)
    assert [(v.variant, c.variant) for v, c in spec.controls] == [("fast-critic", "base")]
    assert spec.figures == ("trapped", "greedy_within", "in_band", "converge")


def test_seed_ranges_groups_own_scenarios_yaml_paths_and_control_lists(tmp_path):
    (tmp_path / "arena.yaml").write_text("scenario: paper-a\nworld: {max_steps: 300}\n")
    path = tmp_path / "s.yaml"
    path.write_text("""
name: mine
scenarios: [paper-a, arena.yaml]
variants:
  base: []
  swarm: {scenario: paper-b-swarm, set: ["world.max_steps=400"]}
  solo: {scenario: paper-b-individual}
  other: {set: ["learner.gamma=0.95"]}
control: {other: base, swarm: solo}
seeds: [{from: 10, count: 3}, {from: 4000, count: 2}]
block: 2
figures: [greedy_last, converge]
""")
    spec = load_spec(path)
    assert spec.name == "mine" and spec.block == 2 and spec.episodes is None
    assert spec.seed_groups == ((10, 11, 12), (4000, 4001))
    assert [r.label for r in spec.rows] == [
        "base (paper-a)", "base (arena)", "swarm (paper-b-swarm)", "solo (paper-b-individual)",
        "other (paper-a)", "other (arena)"]
    assert [(v.label, c.label) for v, c in spec.controls] == [
        ("other (paper-a)", "base (paper-a)"), ("other (arena)", "base (arena)"),
        ("swarm (paper-b-swarm)", "solo (paper-b-individual)")]
    arena = next(c for c in spec.cells if c.row.label == "base (arena)")
    assert arena.config.world.max_steps == 300 and arena.config.experiment.episodes == 2000
    assert len(spec.cells) == 6 * 5


BAD = [
    ("", "file is empty"),
    ("[1, 2]", "must be a mapping"),
    ("variants: {a: []}\nseeds: [0]\nscenarios: [paper-a]\nepisode: 3",
     "episode: unknown key"),
    ("scenarios: [nope]\nvariants: {a: []}\nseeds: [0]", "unknown scenario 'nope'"),
    ("scenarios: [missing.yaml]\nvariants: {a: []}\nseeds: [0]", "no such scenario file"),
    ("scenarios: [paper-a]\nvariants: {a: [learner.gamma=2]}\nseeds: [0]",
     "variants.a: learner.gamma"),
    ("scenarios: [paper-a]\nvariants: {a: [nokey]}\nseeds: [0]", "must look like section.key"),
    ("scenarios: [paper-a]\nvariants: {a: 3}\nseeds: [0]", "variants.a: must be a list"),
    ("scenarios: [paper-a]\nvariants: {a: {sett: []}}\nseeds: [0]", "variants.a.sett"),
    ("variants: {a: []}\nseeds: [0]", "variants.a: no scenario"),
    ("scenarios: [paper-a]\nvariants: {a: []}", "seeds: missing"),
    ("scenarios: [paper-a]\nvariants: {a: []}\nseeds: [0, 0]", "lists a seed twice"),
    ("scenarios: [paper-a]\nvariants: {a: []}\nseeds: [-1]", "seeds[0]: must be an integer"),
    ("scenarios: [paper-a]\nvariants: {a: []}\nseeds: {from: 0}", "must be {from: S, count"),
    ("scenarios: [paper-a]\nvariants: {a: []}\nseeds: {from: 0, count: 0}", "count: must be"),
    ("scenarios: [paper-a]\nvariants: {a: []}\nseeds: [0]\nepisodes: 0", "episodes: must be"),
    ("scenarios: [paper-a]\nvariants: {a: []}\nseeds: [0]\ncontrol: b", "'b' is not a variant"),
    ("scenarios: [paper-a]\nvariants: {a: []}\nseeds: [0]\ncontrol: {a: a}",
     "not its own control"),
    ("scenarios: [paper-a]\nvariants: {a: []}\nseeds: [0]\nfigures: [speed]", "figures:"),
    ("scenarios: [paper-a]\nvariants: {a: [experiment.init_from=x]}\nseeds: [0]",
     "share no disk"),
    ("scenarios: [paper-a\n", "not valid YAML at line"),
    ("scenarios: [paper-a, paper-b-individual]\nvariants: {a: [], b: {scenario: paper-c3}}\n"
     "seeds: [0]\ncontrol: {b: a}", "a runs on several scenarios, none of them b's"),
]


@pytest.mark.parametrize("text, message", BAD, ids=[m for _, m in BAD])
def test_a_bad_spec_is_one_line_naming_the_file_and_field_and_exit_2(tmp_path, capsys, text,
                                                                     message):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(SpecError, match=None) as info:
        load_spec(path)
    assert message in str(info.value) and str(info.value).startswith(str(path))
    assert main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("ERROR: ") and message in err
    assert not (tmp_path / "out").exists()


def test_sweep_arguments_that_do_not_fit_are_one_line(tmp_path, capsys):
    spec = tmp_path / "s.yaml"
    spec.write_text(BASIC)
    for argv, message in (
        (["sweep", str(spec)], "--out DIR is required"),
        (["sweep", str(spec), "elsewhere", "--out", "x"], "unexpected 'elsewhere'"),
        (["sweep", str(spec), "--out", "x", "--workers", "0"], "--workers: must be >= 1"),
        (["sweep", str(spec), "--out", "x", "--workers", "2", "--address", "tcp://h:1"],
         "not with --address"),
        (["sweep", "report", str(tmp_path), "--out", "x"], "takes no --out"),
        (["sweep", "report", str(tmp_path / "none")], "not a sweep folder"),
    ):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and message in err, (argv, err)
