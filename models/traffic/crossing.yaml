# Two cars crossing one intersection in the same direction (paper, section 4.2).
#
#   a1 --10--\                  /--10-- b1
#             m ------20------ n
#   a2 --11--/                  \--10-- b2
#
# Car A drives a1 m n b1 (40), car B drives a2 m n b2 (41); e = 3. Section m_n is an
# intersection: entries in the same direction must be at least e apart.
# By hand: A reaches m at 10, B at 11.
#   A first: A enters m_n at 10, B may enter at 13 (waits 2 at m), B done at 13 + 30 = 43.
#   B first: B enters at 11, A at 14 (waits 4), A done at 14 + 30 = 44.
# Optimum 43: B waits 2 at m before m_n.
# Issue 10 (the rules at every instant): the same. Rule 2 at m keeps passages of m e apart,
# and B stands e before m (8 along a2_m) from 8 to 10.
name: crossing
params:
  security_distance: 3
nodes:
  a1: {x: 0, y: 1}
  a2: {x: 0, y: -1}
  m: {x: 1, y: 0}
  n: {x: 3, y: 0}
  b1: {x: 4, y: 1}
  b2: {x: 4, y: -1}
sections:
  - {from: a1, to: m, length: 10}
  - {from: a2, to: m, length: 11}
  - {from: m, to: n, length: 20}
  - {from: n, to: b1, length: 10}
  - {from: n, to: b2, length: 10}
paths:
  PA: [a1, m, n, b1]
  PB: [a2, m, n, b2]
cars:
  - {id: A, path: PA, start: 0, goal: {node: b1}}
  - {id: B, path: PB, start: 0, goal: {node: b2}}
