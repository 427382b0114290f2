# Stress scenario for the benchmarks: a 3x3 grid of nodes gRC (row R, column C), sections of
# length 20 between neighbours, six paths that share sections in both directions, two cars per
# path (12 cars) starting 0 and 2e (10 and 10 + 2e on C and F) after the first node, ending 2e before and at its
# last node; e = 3. The optimum is not computed by hand; docs/benchmarks.md reports it.
name: grid
params:
  security_distance: 3
nodes:
  g00: {x: 0, y: 0}
  g01: {x: 1, y: 0}
  g02: {x: 2, y: 0}
  g10: {x: 0, y: -1}
  g11: {x: 1, y: -1}
  g12: {x: 2, y: -1}
  g20: {x: 0, y: -2}
  g21: {x: 1, y: -2}
  g22: {x: 2, y: -2}
sections:
  - {from: g00, to: g01, length: 20}
  - {from: g00, to: g10, length: 20}
  - {from: g01, to: g02, length: 20}
  - {from: g01, to: g11, length: 20}
  - {from: g02, to: g12, length: 20}
  - {from: g10, to: g11, length: 20}
  - {from: g10, to: g20, length: 20}
  - {from: g11, to: g12, length: 20}
  - {from: g11, to: g21, length: 20}
  - {from: g12, to: g22, length: 20}
  - {from: g20, to: g21, length: 20}
  - {from: g21, to: g22, length: 20}
paths:
  A: [g00, g01, g02, g12, g22]
  B: [g20, g21, g22, g12, g02]
  C: [g00, g10, g11, g12, g02]
  D: [g02, g01, g11, g21, g20]
  E: [g10, g11, g21, g22]
  F: [g20, g10, g11, g01]
cars:
  - {id: 1, path: A, start: 0, goal: 74}
  - {id: 2, path: A, start: 6, goal: 80}
  - {id: 3, path: B, start: 0, goal: 74}
  - {id: 4, path: B, start: 6, goal: 80}
  - {id: 5, path: C, start: 10, goal: 74}
  - {id: 6, path: C, start: 16, goal: 80}
  - {id: 7, path: D, start: 0, goal: 74}
  - {id: 8, path: D, start: 6, goal: 80}
  - {id: 9, path: E, start: 0, goal: 54}
  - {id: 10, path: E, start: 6, goal: 60}
  - {id: 11, path: F, start: 10, goal: 54}
  - {id: 12, path: F, start: 16, goal: 60}
