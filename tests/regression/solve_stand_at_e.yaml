# A car that starts exactly e before a node another car crosses: `traffic solve` said "infeasible"
# (exit 1, a wrong negative answer) on a sound plan. In a step where a car crosses a node, the
# refinement asked the other to be e behind it in node coordinates at both ends of the step; car 3,
# standing e before n1 from the start, cannot be e behind car 1 or 2 before they reach n1. Rule 2
# only asks |u1| + |u3| >= e, which a car standing e away meets whatever the other does: the
# refinement now accepts that too (traffic/refine/rules.py, _node). Found by a fuzzer of `traffic
# solve` on random small scenarios (traffic/random_networks.py, seed 5, instance 13).
#
#   n0 --4.5-- n1 --6.5-- n2       path P0: n0 n1 n2 (car 3 at 1.5, goal n2 at 11)
#                                  path P1: n2 n1 (cars 1 at 3.5 and 2 at 0, goals n1 at 6.5)
#   (and n0 --4-- n2, unused)      e = 3; car 3 must drive n1_n2 against cars 1 and 2
#
# Plan by hand: car 1 reaches n1 at 3, car 2 at 6.5 (alone). Car 3 may not get on n1_n2 while they
# are on it (rule 3), and through n1 |u2| + |u3| >= 3 with car 2 reaching n1 at 6.5, so car 3 (3 from
# n1) stands until 6.5; then 9.5 to its goal: 16, the optimum (cars 1 and 2 alone: 3 and 6.5).
# Refinement by hand: car 2 from rest (acceleration 1/2 per step, speed at most 9/4) is at 0, 0,
# 1/2, 3/2, 3, 5, 29/4 after 0..6 steps, so it reaches n1 (6.5) at t = 5 + 2/3, where car 3 must
# still be |u3| >= 3 - |u2| = 3 from n1: it cannot have moved, and speeds are held per step, so v3 = 0
# in steps 0..5. From rest at step 6 it covers 1/2, 1, 3/2, 2, 9/4, 9/4: 9.5 after 6 steps, at its
# goal at step 12, the lower bound; rule 3 holds (it gets on n1_n2 at step 9, after both have left),
# and car 1 (3 from n1, 3.5 ahead of car 2) reaches n1 at step 4.
# expect: solved 12 plan 16
name: solve_stand_at_e
nodes:
  n0: {x: 0, y: 0}
  n1: {x: 4.5, y: 0}
  n2: {x: 4.5, y: 6.5}
sections:
  - {from: n0, to: n1, length: 4.5}
  - {from: n0, to: n2, length: 4}
  - {from: n1, to: n2, length: 6.5}
paths:
  P0: [n0, n1, n2]
  P1: [n2, n1]
cars:
  - {id: "1", path: P1, start: 3.5, goal: 6.5}
  - {id: "2", path: P1, start: 0, goal: 6.5}
  - {id: "3", path: P0, start: 1.5, goal: 11}
