# The critic step controls of `make section32` (docs/section32.md, departure 23): the rule
# groups (paper-II-swarm) against the product alone, each with its own critic step and with
# the other's (beta_v 0.3 scaled by the ratio of their critic gains: 0.1 and 0.9, from
# research/critic_step.py). Swept into the same folder as section32.yaml, its paper-II-swarm
# cells are that SPEC's, found by their key and not run twice.
variants:
  paper-II-swarm: {scenario: paper-II-swarm}
  step-grouped-matched: {scenario: paper-II-swarm, set: [learner.beta_v=0.1]}
  step-product:
    scenario: paper-II-swarm
    set: [learner.neighbour_rules=product, learner.v_init=100]
  step-product-matched:
    scenario: paper-II-swarm
    set: [learner.neighbour_rules=product, learner.v_init=100, learner.beta_v=0.9]
control:
  paper-II-swarm: [step-product, step-product-matched]
  step-product-matched: step-product
  step-grouped-matched: [paper-II-swarm, step-product]
seeds: [{from: 0, count: 20}, {from: 4000, count: 20}]
block: 10
figures: [greedy_last, converge, in_band]
