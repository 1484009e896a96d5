# 16 agents on a larger arena (48 x 48 cells): `swarm-nf train --config config/example_16.yaml`
# trains them headless; `swarm-nf run --config config/example_16.yaml` runs the same scenario
# through ROS 2 (a world node and 16 agent nodes as processes). Starts: a 4 x 4 block in one
# corner, two cells apart; the goal: the opposite corner's 7 x 7 cells.
scenario: paper-b-swarm
name: swarm-16-wide
world:
  width: 48
  height: 48
  starts: [[1, 1], [3, 1], [5, 1], [7, 1],
           [1, 3], [3, 3], [5, 3], [7, 3],
           [1, 5], [3, 5], [5, 5], [7, 5],
           [1, 7], [3, 7], [5, 7], [7, 7]]
  goals: [{x: [42, 48], y: [42, 48]}]
  max_steps: 1000
experiment:
  runs: 2
  episodes: 1000
  seed: 0
  route_episodes: [1, 1000]
