# Regression (issue 10): random instance 0 of `learn dataset --seed 0`
# (learn.mdp.initial.sample_instance(layout, default_rng(learn.data.dataset.instance_seed(0, 0)))) on the
# paper network; random0.json is `traffic solve random0.yaml --json` at commit 1e8a8e0 (the step-only
# refinement): cars 3 and 7 head-on on n4_n6 between steps (expected violations: random0.expected).
name: paper_r0_0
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
  - {id: 1, path: P0, start: 76/5, goal: 188033/1250, speed: 1/5}
  - {id: 2, path: P0, start: 63, goal: 195533/1250, speed: 9/10}
  - {id: 3, path: P0, start: 997/10, goal: 203033/1250, speed: 1/2}
  - {id: 5, path: P1, start: 172/5, goal: 195533/1250, speed: 7/10}
  - {id: 6, path: P1, start: 203/5, goal: 203033/1250, speed: 1/2}
  - {id: 7, path: P2, start: 179/10, goal: 138, speed: 1}
  - {id: 8, path: P2, start: 633/10, goal: 144, speed: 1/5}
  - {id: 9, path: P2, start: 671/10, goal: 150, speed: 0}
