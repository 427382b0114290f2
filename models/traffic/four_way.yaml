# Four cars from four directions through one node o, each on its own roads in and out: they
# share no section, only the node (issue 10).
#
#              n1  n2
#              |    |                     car N: n1 o s1, car S: s2 o n2,
#   w2 ------- o ------- e1               car E: e2 o w1, car W: w2 o e1
#   w1 -------/|\------- e2               (every road 20 long, e = 3)
#              |  |
#             s1  s2
#
# Rule 2 at o: two cars on two sections meeting at o are never closer than e through o, so at
# nominal speed two cars pass o at least e apart in time (passing at t1 and t2, their distances
# to o add up to |t - t1| + |t - t2| >= |t1 - t2|, with equality in between).
# By hand: all four reach o at 20; they pass at 20, 23, 26 and 29 (each waiting car stands e
# before o), and the last one is done at 29 + 20 = 49. Nobody can pass o before 20, and four
# passages e apart take 9, so 49 is the optimum (the plan before issue 10: 40, all four at o at
# the same instant).
name: four_way
params:
  security_distance: 3
nodes:
  o: {x: 0, y: 0}
  n1: {x: -0.2, y: 2}
  n2: {x: 0.2, y: 2}
  s1: {x: -0.2, y: -2}
  s2: {x: 0.2, y: -2}
  e1: {x: 2, y: 0.2}
  e2: {x: 2, y: -0.2}
  w1: {x: -2, y: -0.2}
  w2: {x: -2, y: 0.2}
sections:
  - {from: n1, to: o, length: 20}
  - {from: o, to: s1, length: 20}
  - {from: s2, to: o, length: 20}
  - {from: o, to: n2, length: 20}
  - {from: e2, to: o, length: 20}
  - {from: o, to: w1, length: 20}
  - {from: w2, to: o, length: 20}
  - {from: o, to: e1, length: 20}
paths:
  PN: [n1, o, s1]
  PS: [s2, o, n2]
  PE: [e2, o, w1]
  PW: [w2, o, e1]
cars:
  - {id: N, path: PN, start: 0, goal: {node: s1}}
  - {id: S, path: PS, start: 0, goal: {node: n2}}
  - {id: E, path: PE, start: 0, goal: {node: w1}}
  - {id: W, path: PW, start: 0, goal: {node: e1}}
