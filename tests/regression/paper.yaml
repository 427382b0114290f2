# Regression (issue 10): the paper example as shipped at commit 1e8a8e0 (models/traffic/paper.yaml);
# paper.json is `traffic solve paper.yaml --json` of that commit (the step-only refinement), which
# breaks rule 2 between steps (expected violations: paper.expected).
# The running example of the paper (section 2, figures "running example" and "Initial and goal
# position of cars"): 12 sections of length 30, except n3-n4 and n3-n5 of length 30*sqrt(2)
# (written as the exact decimal 42.4264), three paths, three cars per path starting 0, 2e and 4e
# after the first node and ending L-4e, L-2e and L after the last inner node, e = 3.
# Intersections: n1_n3 (P0 and P1, same direction), n4_n6 (P0 and P2, opposite directions),
# n5_n8 (P1 and P2, same direction). After subdivision by the start and goal nodes: 24 sections.
name: paper
params: {security_distance: 3, nominal_speed: 1, max_speed: 2, max_acceleration: 1/2, max_deceleration: 1/2, time_step: 3,
         timing_tolerance: 6, episode_steps: 85}  # the defaults at capture time, pinned
nodes:                      # coordinates of the paper's figure, for drawing
  n0: {x: 1.5, y: 0}
  n1: {x: 2, y: 0}
  n2: {x: 2.5, y: 0}
  n3: {x: 2, y: -0.5}
  n4: {x: 1.5, y: -1.2}
  n5: {x: 2.5, y: -1.2}
  n6: {x: 1, y: -1.2}
  n7: {x: 0.5, y: -1.2}
  n8: {x: 3, y: -1.2}
  n9: {x: 3.5, y: -1.2}
  n10: {x: 3, y: -1.7}
  n11: {x: 1, y: -1.7}
sections:
  - {from: n0, to: n1, length: 30}
  - {from: n2, to: n1, length: 30}
  - {from: n1, to: n3, length: 30}
  - {from: n3, to: n4, length: 42.4264}
  - {from: n3, to: n5, length: 42.4264}
  - {from: n4, to: n6, length: 30}
  - {from: n6, to: n11, length: 30}
  - {from: n7, to: n6, length: 30}
  - {from: n4, to: n5, length: 30}
  - {from: n5, to: n8, length: 30}
  - {from: n8, to: n10, length: 30}
  - {from: n8, to: n9, length: 30}
paths:
  P0: [n0, n1, n3, n4, n6, n11]
  P1: [n2, n1, n3, n5, n8, n10]
  P2: [n7, n6, n4, n5, n8, n9]
cars:
  - {id: 1, path: P0, start: 0, goal: {node: n6, offset: 18}}
  - {id: 2, path: P0, start: 6, goal: {node: n6, offset: 24}}
  - {id: 3, path: P0, start: 12, goal: {node: n11}}
  - {id: 4, path: P1, start: 0, goal: {node: n8, offset: 18}}
  - {id: 5, path: P1, start: 6, goal: {node: n8, offset: 24}}
  - {id: 6, path: P1, start: 12, goal: {node: n10}}
  - {id: 7, path: P2, start: 0, goal: {node: n8, offset: 18}}
  - {id: 8, path: P2, start: 6, goal: {node: n8, offset: 24}}
  - {id: 9, path: P2, start: 12, goal: {node: n9}}
