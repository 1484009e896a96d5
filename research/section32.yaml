# Section 3.2 as a sweep: what `make section32` trains (docs/section32.md). The five presets,
# 20 runs x 2000 trials (the presets' own) on seeds 0-19 and on the fresh block 4000-4019; the
# paper's claims, each variant against its control, with Holm's correction per block.
#
#   .venv/bin/swarm-nf sweep research/section32.yaml --out out/section32-sweep
#   .venv/bin/swarm-nf sweep research/section32-step.yaml --out out/section32-sweep
#   .venv/bin/swarm-nf sweep report out/section32-sweep
#
# The criteria rows per 10 seeds are research/report32.py's; the tests are its claims table's
# (greedy route, trials to converge, in-band fraction; Holm over the p on ranks).
variants:
  paper-I-individual: {scenario: paper-I-individual}
  paper-I-swarm: {scenario: paper-I-swarm}
  paper-II-individual: {scenario: paper-II-individual}
  paper-II-swarm: {scenario: paper-II-swarm}
  paper-II-individual-same-learner: {scenario: paper-II-individual-same-learner}
control:
  paper-I-swarm: paper-I-individual
  paper-II-swarm: [paper-II-individual, paper-II-individual-same-learner]
  paper-II-individual-same-learner: paper-II-individual
seeds: [{from: 0, count: 20}, {from: 4000, count: 20}]
block: 10
figures: [greedy_last, converge, in_band]
