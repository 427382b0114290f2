# Regression (issue 10): a corridor, a leader and 5 followers e apart, one goal for all;
# corridor.json is `traffic solve corridor.yaml --json` at commit 1e8a8e0 (the step-only refinement):
# followers close up on the car ahead between steps, cars 5 and 6 reach the goal at the same point at
# t = 51 (expected violations: corridor.expected).
name: corridor
params: {security_distance: 3, nominal_speed: 1, max_speed: 2, max_acceleration: 1/2, max_deceleration: 1/2, time_step: 3,
         timing_tolerance: 6, episode_steps: 85}  # the defaults at capture time, pinned
nodes: {a: {x: 0, y: 0}, b: {x: 1, y: 0}, c: {x: 2, y: 0}, d: {x: 3, y: 0}}
sections:
  - {from: a, to: b, length: 30}
  - {from: b, to: c, length: 30}
  - {from: c, to: d, length: 30}
paths: {P: [a, b, c, d]}
cars:
  - {id: 1, path: P, start: 15, goal: {node: d}}
  - {id: 2, path: P, start: 12, goal: {node: d}}
  - {id: 3, path: P, start: 9, goal: {node: d}}
  - {id: 4, path: P, start: 6, goal: {node: d}}
  - {id: 5, path: P, start: 3, goal: {node: d}}
  - {id: 6, path: P, start: 0, goal: {node: d}}
