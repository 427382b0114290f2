# opposite.yaml plus a car C that starts 10 into p_q on A's path (issue 10): a car standing
# inside a section occupies it for the other direction.
#
#   a --5-- p ---10--C---10--- q --5-- c        cars A and C: path a p q c (A from 0, C from 15)
#   f --5--/                    \--8-- d        car B: d q p f (33)
#
# e = 3. C is on p_q (forward) from time 0 until it leaves it at q, so B may not get on p_q
# before then (rule 3); A, behind C, may follow it on p_q.
# By hand:
#   C first, then A, then B: C drives straight to c (at q at 10, done at 15); A enters p_q at 5
#   (C is 10 ahead), leaves it at q at 25; B gets on p_q at q once A is e past q, at 28 (it
#   stands on d_q, e before q, from 5 to 25), and is done at 28 + 20 + 5 = 53.
#   B before A: B cannot get on p_q before C has left it (at 10 at the earliest, B then at 13),
#   it leaves p_q at p at 33 or later, A gets on p_q at 36 or later and is done at 61 or later.
# Optimum 53 (the plan before issue 10: 39, B driving through the standing C).
name: opposite_start
params:
  security_distance: 3
nodes:
  a: {x: 0, y: 1}
  f: {x: 0, y: -1}
  p: {x: 1, y: 0}
  q: {x: 5, y: 0}
  c: {x: 6, y: 1}
  d: {x: 6, y: -1}
sections:
  - {from: a, to: p, length: 5}
  - {from: p, to: q, length: 20}
  - {from: q, to: c, length: 5}
  - {from: d, to: q, length: 8}
  - {from: p, to: f, length: 5}
paths:
  PA: [a, p, q, c]
  PB: [d, q, p, f]
cars:
  - {id: A, path: PA, start: 0, goal: {node: c}}
  - {id: B, path: PB, start: 0, goal: {node: f}}
  - {id: C, path: PA, start: 15, goal: {node: c}}
