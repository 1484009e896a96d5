# A research/screen.py screen as a sweep: one variant on the four Section 3.2 presets, 10 runs
# x 2000 trials on seeds 0-9 (the screens' size), against the presets as they are. Here the
# row C-heat2 of docs/section32.md's variant table; edit `heat2` to screen another.
#
#   .venv/bin/swarm-nf sweep research/screen32.yaml --out out/screens && \
#     .venv/bin/swarm-nf sweep report out/screens
scenarios: [paper-I-individual, paper-I-swarm, paper-II-individual, paper-II-swarm]
variants:
  preset: []
  heat2: [learner.repeat_heat=2.0]
control: preset
seeds: {from: 0, count: 10}
