# A column of five cars at rest e apart on one lane, all starting at once (issue 23, "tight plans").
#
#   A ----------------------- 20 ----------------------- B        path P: A B
#   car 1 at 0, car 2 at 3, car 3 at 6, car 4 at 9, car 5 at 12; every goal B (20); e = 3
#
# Free flow: car k drives 20 - 3 (k - 1): cars 5, 4, 3, 2, 1 reach B at 8, 11, 14, 17, 20, e apart
# (the passages of B are e apart), and at nominal speed the cars stay e apart on the lane at every
# instant (rule 1 holds with equality): nobody needs to wait. The continuous-time lower bound is
# car 1's free-flow time, 20, and it is reached. With `traffic plan` (its default `--queues tight`:
# lanes count only the cars that stand or will stand on them) the optimum is 20. With `--queues
# counting` the last piece, 12 .. 20, counts every car on it and has room for 2 standing cars: a
# third car may not get on it while two are there, so two cars wait 3 at their starts: 26.
# expect: 20; expect counting: 26
name: column
params:
  security_distance: 3
nodes:
  A: {x: 0, y: 0}
  B: {x: 20, y: 0}
sections:
  - {from: A, to: B, length: 20}
paths:
  P: [A, B]
cars:
  - {id: 1, path: P, start: 0, goal: {node: B}}
  - {id: 2, path: P, start: 3, goal: {node: B}}
  - {id: 3, path: P, start: 6, goal: {node: B}}
  - {id: 4, path: P, start: 9, goal: {node: B}}
  - {id: 5, path: P, start: 12, goal: {node: B}}
