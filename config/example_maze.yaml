# A continuous arena of your own, from the paper-II-swarm preset (Section 3.2, Table II).
# Run it:  swarm-nf train --config config/example_maze.yaml
#          swarm-nf run   --config config/example_maze.yaml
scenario: paper-II-swarm
name: example-two-room-maze
world:
  space: continuous          # the square [0, width] x [0, height]; moves of step_length
  width: 36
  height: 36
  starts: [[1, 1], [2, 1]]
  goals:
    - {x: [35, 36], y: [35, 36]}
  # Closed rectangles no move may touch; a zero-width one is a thin wall.
  obstacles:
    - {x: [0, 24], y: [17, 18]}     # a wall from the left, a door on the right
    - {x: [12, 12], y: [24, 36]}    # a thin wall hanging from the top
  # Wall segments [[x1, y1], [x2, y2]], any direction.
  walls:
    - [[26, 6], [32, 12]]
  agent_radius: 0.25
  max_steps: 2000
experiment:
  runs: 4
  episodes: 500
