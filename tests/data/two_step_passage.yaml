# A passage of two steps (tests/test_traffic_compiled.py): car X starts 1 past node b, so it holds
# b and its start point, and its departure releases both (two handshakes at one instant).
name: two_step_passage
nodes: {a: ~, b: ~, c: ~}
sections:
  - {from: a, to: b, length: 10}
  - {from: b, to: c, length: 10}
paths:
  P: [a, b, c]
cars:
  - {id: X, path: P, start: 11, goal: 18}
  - {id: Z, path: P, start: 0, goal: {node: c}}
