# The single lane of single_lane.yaml without its access roads (issue 10): X drives p m q, Y
# drives q m p, both starting at an end of the lane.
#
#   p ---10--- m ---10--- q        car X: p m q (20), car Y: q m p (20); e = 3
#
# No plan exists. At time 0 X stands at p, on p_m (a car at a node is on the section it is about
# to drive), and Y stands at q, on m_q. X must drive m_q, where Y is, and rule 3 keeps it off
# m_q until Y has left it; Y can only leave m_q by driving onto p_m, which X occupies until it
# drives onto m_q. Neither can move first, at any speed: `traffic plan` answers "no
# collision-free plan" (exit 1), a proof (the search explores every plan of the abstraction,
# and this argument shows that any motion, not only the abstraction's, is stuck).
# The plan before issue 10: 23, both cars swapping places through each other at m.
name: no_passing
params:
  security_distance: 3
nodes:
  p: {x: 0, y: 0}
  m: {x: 1, y: 0}
  q: {x: 2, y: 0}
sections:
  - {from: p, to: m, length: 10}
  - {from: m, to: q, length: 10}
paths:
  PX: [p, m, q]
  PY: [q, m, p]
cars:
  - {id: X, path: PX, start: 0, goal: {node: q}}
  - {id: Y, path: PY, start: 0, goal: {node: p}}
