# A scenario file: `swarm-nf train --config config/example.yaml`.
# Every key is optional; `scenario:` names a preset to start from.
scenario: paper-b-swarm
name: example-wide-band
learner:
  gamma: 0.9
  temperature: 0.1
  actor_normalization: firing   # or: weights (Eq. 5 as printed)
world:
  width: 36
  height: 36
  starts: [[1, 4], [3, 1]]
  goals: [{x: [31, 36], y: [31, 36]}]
  max_steps: 10000
rewards:
  swarm: true
  r_swarm: 1.0
  r_a_swarm: -1.0
  min_dis: 1.5
  max_dis: 4.0
experiment:
  runs: 2
  episodes: 100
  seed: 0
  route_episodes: [1, 50]
