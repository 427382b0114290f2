# A single-lane stretch p - m - q used in both directions (issue 10): nobody can pass anyone
# on it and nobody can wait aside at m (no other road there).
#
#   a --5--\                          /--5-- c      car X: a p m q c  (30)
#           p ---10--- m ---10--- q                  car Y: d q m p f  (30)
#   f --5--/                          \--5-- d
#
# e = 3. Rule 3 forbids the two cars on one section in opposite directions at any instant, and
# both must drive p_m and m_q: one car clears the whole stretch before the other gets on it.
# By hand, X first: X enters the stretch at p at 5 and leaves it at q at 25; Y may get on it at
# q only once X is e past q (rule 2 at q: X on q_c, Y on m_q), at 28. Y stands on d_q, e before
# q (at 2 from d), from 2 to 25, and is done at 28 + 20 + 5 = 53. Y first is the mirror image.
# Nobody can do better: each car reaches the stretch at 5 at the earliest and needs 20 on it,
# so the second one gets on at 5 + 20 + 3 = 28 at the earliest and needs 25 more.
# Optimum 53 (the plan before issue 10: 33, both cars swapping places through each other at m).
name: single_lane
params:
  security_distance: 3
nodes:
  a: {x: 0, y: 1}
  f: {x: 0, y: -1}
  p: {x: 1, y: 0}
  m: {x: 3, y: 0}
  q: {x: 5, y: 0}
  c: {x: 6, y: 1}
  d: {x: 6, y: -1}
sections:
  - {from: a, to: p, length: 5}
  - {from: p, to: m, length: 10}
  - {from: m, to: q, length: 10}
  - {from: q, to: c, length: 5}
  - {from: d, to: q, length: 5}
  - {from: p, to: f, length: 5}
paths:
  PX: [a, p, m, q, c]
  PY: [d, q, m, p, f]
cars:
  - {id: X, path: PX, start: 0, goal: {node: c}}
  - {id: Y, path: PY, start: 0, goal: {node: f}}
