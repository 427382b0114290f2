# Three cars that must each move a little in turn: the automata have no plan, so `traffic solve`
# answered "infeasible" (exit 1), yet a safe motion exists. Found by bench/solve_fuzz.py
# (traffic/random_networks.py, seed 9, instance 19): the free-order refinement found a trajectory
# that the validator accepts. `traffic solve` now runs that refinement when there is no plan.
#
#   n0 --3-- n1 --4.5-- n2       path P0: n0 n1 n2 (car 1 at 1, car 3 at 4.5; goals n2 at 7.5)
#    \______4.5______/           path P1: n2 n0 n1 (car 2 at n2, goal n1 at 7.5); e = 3
#
# Why the abstraction has no plan: its point controllers let a car near a point (within e) only
# after the previous car has passed it by e. Car 3 (3 before n2) may not approach n2 before car 2
# is 3 past n2, i.e. 1.5 before n0; car 2 may not get within e of n0 before car 1 (1 past n0) is 3
# past n0, i.e. at n1; and car 1 may not reach n1 before car 3 (1.5 past n1, 3 ahead of it on the
# lane) has moved on: a cycle. Rule 2 only asks |u_i| + |u_j| >= e at a node, so they can all move
# by turns. By hand: car 2 drives to 1.5 (1.5 from n2, 3 before n0) and stands; car 3 drives to 6
# (|u2| + |u3| = 1.5 + 1.5 = 3) and stands; car 1 drives to n1 (3 behind car 3; 3 past n0, so
# |u1| + |u2| >= 3 for any position of car 2); car 2 drives to n0; car 3, now 4.5 from car 2's
# node, reaches n2 and leaves; car 1 follows it; car 2 enters n0_n1 after car 1 has left it and
# reaches n1. Every step moves one car at a time, each at most 9/4 a step: far within 85 steps.
# expect: solved plan none
nodes: {n0: , n1: , n2: }
sections:
  - {from: n0, to: n1, length: 3}
  - {from: n1, to: n2, length: 4.5}
  - {from: n0, to: n2, length: 4.5}
paths:
  P0: [n0, n1, n2]
  P1: [n2, n0, n1]
cars:
  - {id: "1", path: P0, start: 1, goal: 7.5}
  - {id: "2", path: P1, start: 0, goal: 7.5}
  - {id: "3", path: P0, start: 4.5, goal: 7.5}
