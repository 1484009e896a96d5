"""research/*.yaml: the sweeps of the research scripts, as `make section32` runs them today."""

from pathlib import Path

import pytest

from swarm_nf_ros.scenarios import resolve
from swarm_nf_ros.sweep.spec import load_spec

RESEARCH = Path(__file__).resolve().parents[2] / "research"
PRESETS = ("paper-I-individual", "paper-I-swarm", "paper-II-individual", "paper-II-swarm",
           "paper-II-individual-same-learner")
SEEDS = (*range(0, 20), *range(4000, 4020))
PRODUCT = ["learner.neighbour_rules=product", "learner.v_init=100"]
STEP = {
    "paper-II-swarm": [],
    "step-grouped-matched": ["learner.beta_v=0.1"],
    "step-product": PRODUCT,
    "step-product-matched": [*PRODUCT, "learner.beta_v=0.9"],
}


def _cells(spec):
    return {(c.row.variant, c.seed): c.config for c in spec.cells}


def test_section32_is_make_section32s_five_presets_on_both_blocks_of_seeds():
    spec = load_spec(RESEARCH / "section32.yaml")
    expected = {(p, s): resolve(p, None, [], seed=s, runs=1) for p in PRESETS for s in SEEDS}
    assert _cells(spec) == expected
    assert spec.seed_groups == (tuple(range(0, 20)), tuple(range(4000, 4020)))
    assert [(v.variant, c.variant) for v, c in spec.controls] == [
        ("paper-I-swarm", "paper-I-individual"), ("paper-II-swarm", "paper-II-individual"),
        ("paper-II-swarm", "paper-II-individual-same-learner"),
        ("paper-II-individual-same-learner", "paper-II-individual")]


def test_section32_step_is_make_section32s_critic_step_controls():
    spec = load_spec(RESEARCH / "section32-step.yaml")
    expected = {(v, s): resolve("paper-II-swarm", None, sets, seed=s, runs=1)
                for v, sets in STEP.items() for s in SEEDS}
    assert _cells(spec) == expected
    pairs = {(v.variant, c.variant) for v, c in spec.controls}
    assert pairs == {("paper-II-swarm", "step-product"),
                     ("step-product-matched", "step-product"),
                     ("paper-II-swarm", "step-product-matched"),
                     ("step-grouped-matched", "paper-II-swarm"),
                     ("step-grouped-matched", "step-product")}


@pytest.mark.parametrize("path", sorted(RESEARCH.glob("*.yaml")), ids=lambda p: p.name)
def test_every_research_spec_loads(path):
    assert load_spec(path).cells
