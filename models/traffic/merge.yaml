# A merge of two paths onto one (paper, section 2, rule 1, and section 4.2).
#
#   a --10--\
#            m ------20------ z       path P1: a m z (30), path P2: b m z (30)
#   b --10--/
#
# Cars 1 and 2 drive P1 (car 2 starts 3 ahead of car 1, exactly e), car 3 drives P2; all end at
# z; e = 3. Section m_z is shared: entries at least e apart, and the cars leave z in order.
# By hand: car 2 reaches m at 7, cars 1 and 3 both at 10.
#   car 2 enters m_z at 7; the first of cars 1 and 3 at 10 (7 + 3 <= 10), the other at 13 after
#   waiting 3 at m, and finishes at 13 + 20 = 33 (car 1 would finish at 30, car 3 at 30).
# Optimum 33: one of cars 1 and 3 waits 3 at m (both choices are optimal).
# Issue 10 (the rules at every instant): the same; passages of m are e apart (rule 2 at m),
# the waiting car stands e before m (7 along its road) from 7 to 10.
name: merge
params:
  security_distance: 3
nodes:
  a: {x: 0, y: 1}
  b: {x: 0, y: -1}
  m: {x: 1, y: 0}
  z: {x: 3, y: 0}
sections:
  - {from: a, to: m, length: 10}
  - {from: b, to: m, length: 10}
  - {from: m, to: z, length: 20}
paths:
  P1: [a, m, z]
  P2: [b, m, z]
cars:
  - {id: 1, path: P1, start: 0, goal: {node: z}}
  - {id: 2, path: P1, start: 3, goal: {node: z}}
  - {id: 3, path: P2, start: 0, goal: {node: z}}
