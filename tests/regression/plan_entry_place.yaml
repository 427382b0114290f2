# Issue 23, found by the fuzzer of random small scenarios (traffic/random_networks.py, seed 1,
# scenario 23): `traffic plan --algorithm astar` exited 70, "car 3: reaches the entry of n3_n4_1 (4)
# at t = 0, leaves it at t = 3 (plan: enters at 5/2)".
#
#   n4 ---- 7 ---- n3        path P0: n4 -> n3; car 1 at 1/2, car 3 at 4, both to n3 (7)
#   n0 -- 9/2 -- n1 -- 13/2 -- n2        path P1: n0 -> n2; car 2 at 2, to n2 (11)
#
# Car 3's start cuts n3_n4 into n3_n4_2 (1/2 .. 4) and n3_n4_1 (4 .. 7, length 3 = e). The lane
# n3_n4_1 counted a standing place e before its exit, at 4: its entry point itself. A car that
# entered it and then waited at the exit (car 3 waiting at its goal for car 1's event) stood on
# that entry until e before it passed the exit, later than the plan's entry. A place on the
# entry point is no place on the lane (traffic/geometry.py, capacity).
#
# Optimum by hand: car 2 alone drives 9 (2 -> 11) and nobody else needs longer (car 1: 13/2,
# car 3: 3, on a lane of their own, car 3 ahead): 9.
# expect: reached 9
name: plan_entry_place
nodes: {n0: ~, n1: ~, n2: ~, n3: ~, n4: ~}
sections:
  - {from: n0, to: n1, length: 9/2}
  - {from: n1, to: n2, length: 13/2}
  - {from: n3, to: n4, length: 7}
paths:
  P0: [n4, n3]
  P1: [n0, n1, n2]
cars:
  - {id: 1, path: P0, start: 1/2, goal: {node: n3}}
  - {id: 2, path: P1, start: 2, goal: {node: n2}}
  - {id: 3, path: P0, start: 4, goal: {node: n3}}
