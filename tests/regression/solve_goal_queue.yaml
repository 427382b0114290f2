# A car whose goal is the node where the car ahead of it stands: `traffic solve` said "infeasible"
# (exit 1, a wrong negative answer) on a plan the plan checker accepts. The plan has f reach the end
# of its last piece at 17 but `done` (its goal, behind l) at 21; the refinement took 17 as both f's
# goal time and its pass of X, so f had to pass X before l (at 18) while staying behind l on the same
# lane: no trajectory. Found on the 24-car 4 x 4 SUMO grid (bench/traffic_grid_size.py), whose best
# plan at the limit got no trajectory at any tolerance or speed-up.
#
#   A --20-- X --10-- Z        path P: A X Z; car l at 6 (14 before X, goal Z), car f at 3 (goal X)
#            |
#   C --15-- X --30-- D        path Q: C X D; car q at 0 (15 before X, goal D); e = 3
#
# Plan by hand: q alone reaches D at 15 + 30 = 45, the latest free-flow arrival, so 45 is a lower
# bound; it is reached with q passing X at 15, l at 18 (e later; alone it would at 14, so it waits
# 4), done 28, and f queued behind l, at X when l is e past it: 21. Optimum 45. Refinement by hand:
# q from rest (acceleration 1/2 per step, speed at most 9/4) is at 0, 0, 1/2, 3/2, 3, 5, 29/4 after
# 0..6 steps, then 9/4 more per step: 45 after 6 + ceil((45 - 29/4) / (9/4)) = 6 + 17 = 23 steps,
# the lower bound, which the refinement reaches.
# expect: solved 23 plan 45
name: solve_goal_queue
params:
  security_distance: 3
nodes:
  A: {x: -20, y: 0}
  X: {x: 0, y: 0}
  Z: {x: 10, y: 0}
  C: {x: 0, y: -15}
  D: {x: 0, y: 30}
sections:
  - {from: A, to: X, length: 20}
  - {from: X, to: Z, length: 10}
  - {from: C, to: X, length: 15}
  - {from: X, to: D, length: 30}
paths:
  P: [A, X, Z]
  Q: [C, X, D]
cars:
  - {id: l, path: P, start: 6, goal: {node: Z}}
  - {id: f, path: P, start: 3, goal: {node: X}}
  - {id: q, path: Q, start: 0, goal: {node: D}}
