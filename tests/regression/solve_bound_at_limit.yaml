# The refinement's lower bound equal to the episode limit: `traffic solve` exited 70 (z3: "invalid
# declaration, constant 'goal.21' already declared"), and `learn eval --solver` counted the crash of its
# worker as an invalid solution. Found on the coordination benchmark (four_way.yaml, reset seed 2000130
# of `learn --distribution coordination`). When the optimal plan has no refinement at the first timing
# tolerance, one check of the loosest problem at the lower bound, then at the episode limit, tells
# whether relaxing can help (traffic/refine/horizon.py); with bound = limit the second check declared
# the assumption literal of the first again. Expected: the plan (optimum 208/5, proven) has
# no refinement within the limit: the refinement's lower bound is 21 steps, the limit, and both the
# first tolerance (6) and the loosest problem are unsat at 21 (exit 1, a proven negative answer).
# expect: infeasible
name: refine_bound_at_limit
params:
  security_distance: 3
  max_speed: 9/4
  max_acceleration: 1/2
  max_deceleration: 1/2
  episode_steps: 21
nodes:
  o: {x: 0, y: 0}
  n1: {x: -0.2, y: 2}
  n2: {x: 0.2, y: 2}
  s1: {x: -0.2, y: -2}
  s2: {x: 0.2, y: -2}
  e1: {x: 2, y: 0.2}
  e2: {x: 2, y: -0.2}
  w1: {x: -2, y: -0.2}
  w2: {x: -2, y: 0.2}
sections:
  - {from: n1, to: o, length: 20}
  - {from: o, to: s1, length: 20}
  - {from: s2, to: o, length: 20}
  - {from: o, to: n2, length: 20}
  - {from: e2, to: o, length: 20}
  - {from: o, to: w1, length: 20}
  - {from: w2, to: o, length: 20}
  - {from: o, to: e1, length: 20}
paths:
  PN: [n1, o, s1]
  PS: [s2, o, n2]
  PE: [e2, o, w1]
  PW: [w2, o, e1]
cars:
  - {id: N, path: PN, start: 6, goal: 40, speed: 4/5}
  - {id: S, path: PS, start: 1/10, goal: 40, speed: 1/5}
  - {id: E, path: PE, start: 63/10, goal: 40, speed: 7/10}
  - {id: W, path: PW, start: 37/5, goal: 40, speed: 0}
