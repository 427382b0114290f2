# A car waits for a crossing car, and the car behind it really queues (issue 23, "tight plans").
#
#   A --9-- X --10-- Z        path P: A X Z; car p2 at 0 (9 before X), car p1 at 3 (6 before X); goals Z
#           |
#   C --6-- X --14-- D        path Q: C X D; car q at 0 (6 before X); goal D
#   e = 3; the two paths cross at X.
#
# By hand: alone, q and p1 reach X at 6, p2 at 9. Any two cars pass X at least e = 3 apart (rule 2
# through X for q and a car of P: |t - t1| + |t - t2| >= e at every instant; rule 1 on P for p1
# and p2, and p2 cannot pass p1). Orders of X: q 6, p1 9, p2 12: done q 6 + 14 = 20, p1 9 + 10 =
# 19, p2 12 + 10 = 22; p1 6, q 9, p2 12: q done 23; p1 6, p2 9, q 12: q done 26; q first and p2
# before p1 is impossible. Optimum 22 (the lower bound, every car alone, is 20): p1 waits 3 for q
# (standing e before X from 3 to 6) and p2 queues behind it (3 more): `traffic plan` (its default
# `--queues tight`). With `--queues counting` the piece 3 .. 9 (p1's start to X) counts every car on
# it and has room for one standing car: p2 cannot get on it before p1 has passed X. Then q first, p1
# at 9, p2 on at 9 and at X at 15: 25; p1 first at 6, p2 on at 6 and at X at 12, q at 9 (between
# them): q done 23.
# expect: 22; expect counting: 23
name: queue
params:
  security_distance: 3
nodes:
  A: {x: -9, y: 0}
  X: {x: 0, y: 0}
  Z: {x: 10, y: 0}
  C: {x: 0, y: -6}
  D: {x: 0, y: 14}
sections:
  - {from: A, to: X, length: 9}
  - {from: X, to: Z, length: 10}
  - {from: C, to: X, length: 6}
  - {from: X, to: D, length: 14}
paths:
  P: [A, X, Z]
  Q: [C, X, D]
cars:
  - {id: p1, path: P, start: 3, goal: {node: Z}}
  - {id: p2, path: P, start: 0, goal: {node: Z}}
  - {id: q, path: Q, start: 0, goal: {node: D}}
