# Two paths merging at their shared goal node: `traffic solve` exited 70 (invalid), "t = 21:
# neighbouring: cars a, c: 0 apart through node B1 ... as the limit". The plan was sound (the
# plan checker accepted it); the refinement let cars a and c arrive at B1 from its two sections
# at one instant. A car leaves the road only at the instant it reaches its goal (docs/traffic.md,
# "Semantics", point 2): until then its distance to B1 counts for rule 2, but the encoding of
# rule 2 (traffic/refine/rules.py, _node) left out the step in which a car reaches a goal node.
#
#   A1 ---20--- B1        path P: A0 A1 B1 (cars a at 0, b at 5), path Q: A0 B0 B1 (car c at 4)
#   |           |         every goal 40 (B1); e = 3
#   20          20
#   |           |
#   A0 ---20--- B0
#
# Plan by hand: alone, b reaches B1 at 35, c at 36, a at 40. Rule 2 through B1 (b or a on A1_B1,
# c on B0_B1) and rule 1 on A1_B1 (a behind b) keep any two arrivals at least e = 3 apart: the one
# arriving later is still on the road, at least e from B1, when the first reaches it. a arrives
# after b (same lane); the orders b c a: 35, 38, 41; c b a: 36, 39, 42; b a c: 35, 40, 43.
# Optimum 41. Refinement by hand: the slowest car, a, from rest (acceleration 1/2 per step, speed
# at most 9/4) is at 0, 0, 1/2, 3/2, 3, 5, 29/4 after 0..6 steps, then 9/4 more per step: 40 after
# 6 + ceil((40 - 29/4) / (9/4)) = 6 + 15 = 21 steps, the lower bound, which the refinement reaches.
# expect: solved 21 plan 41
name: solve_goal_merge
nodes:
  A0: {x: 0, y: 0}
  A1: {x: 0, y: 20}
  B0: {x: 20, y: 0}
  B1: {x: 20, y: 20}
sections:
  - {from: A0, to: A1, length: 20}
  - {from: A1, to: B1, length: 20}
  - {from: A0, to: B0, length: 20}
  - {from: B0, to: B1, length: 20}
paths:
  P: [A0, A1, B1]
  Q: [A0, B0, B1]
cars:
  - {id: a, path: P, start: 0, goal: 40}
  - {id: b, path: P, start: 5, goal: 40}
  - {id: c, path: Q, start: 4, goal: 40, speed: 1}
