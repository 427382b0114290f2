# Two cars meeting on a shared section in opposite directions (paper, section 4.2, appendix A).
#
#   a --5-- p ------20------ q --5-- c        car A: a p q c   (30)
#   f --5--/                  \--8-- d        car B: d q p f   (33)
#
# Section p_q is driven forward by A and backward by B; e = 3. An entry in one direction must
# wait until length + e = 23 after the last entry in the other direction.
# By hand: A reaches p at 5, B reaches q at 8.
#   A first: A enters p_q at 5; B may enter at 5 + 23 = 28 (waits 20 at q); B done 28 + 25 = 53.
#   B first: B enters at 8; A may enter at 31 (waits 26 at p); A done 31 + 25 = 56.
# Optimum 53: B waits 20 at q before p_q.
# Issue 10 (the rules at every instant): the same. B gets on p_q once A is e past q, and it
# stands e before q (5 along d_q) from 5 to 25.
name: opposite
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
