# A plan search that no bound closes quickly (tests/test_traffic_input.py's limit tests): the 12-car
# instance of bench/traffic_grid_size.py (netgenerate's 4 x 4 grid of 30 m one-lane streets, routes of
# bench/sumo_grid_routes.py --seed 1), imported with `traffic import --param episode_steps=150`.
# dfs: best 183, not proven, 1.3 million states in 30 CPU s (2026-12-21).
name: grid4x4_12
params:
  episode_steps: 150
nodes:
  A0: {x: 0, y: 0}
  A1: {x: 0, y: 30}
  B0: {x: 30, y: 0}
  A2: {x: 0, y: 60}
  B1: {x: 30, y: 30}
  A3: {x: 0, y: 90}
  B2: {x: 30, y: 60}
  B3: {x: 30, y: 90}
  C0: {x: 60, y: 0}
  C1: {x: 60, y: 30}
  C2: {x: 60, y: 60}
  C3: {x: 60, y: 90}
  D0: {x: 90, y: 0}
  D1: {x: 90, y: 30}
  D2: {x: 90, y: 60}
  D3: {x: 90, y: 90}
sections:
  - {name: A0A1, from: A0, to: A1, length: 30}
  - {name: A0B0, from: A0, to: B0, length: 30}
  - {name: A1A0, from: A1, to: A0, length: 30}
  - {name: A1A2, from: A1, to: A2, length: 30}
  - {name: A1B1, from: A1, to: B1, length: 30}
  - {name: A2A1, from: A2, to: A1, length: 30}
  - {name: A2A3, from: A2, to: A3, length: 30}
  - {name: A2B2, from: A2, to: B2, length: 30}
  - {name: A3A2, from: A3, to: A2, length: 30}
  - {name: A3B3, from: A3, to: B3, length: 30}
  - {name: B0A0, from: B0, to: A0, length: 30}
  - {name: B0B1, from: B0, to: B1, length: 30}
  - {name: B0C0, from: B0, to: C0, length: 30}
  - {name: B1A1, from: B1, to: A1, length: 30}
  - {name: B1B0, from: B1, to: B0, length: 30}
  - {name: B1B2, from: B1, to: B2, length: 30}
  - {name: B1C1, from: B1, to: C1, length: 30}
  - {name: B2A2, from: B2, to: A2, length: 30}
  - {name: B2B1, from: B2, to: B1, length: 30}
  - {name: B2B3, from: B2, to: B3, length: 30}
  - {name: B2C2, from: B2, to: C2, length: 30}
  - {name: B3A3, from: B3, to: A3, length: 30}
  - {name: B3B2, from: B3, to: B2, length: 30}
  - {name: B3C3, from: B3, to: C3, length: 30}
  - {name: C0B0, from: C0, to: B0, length: 30}
  - {name: C0C1, from: C0, to: C1, length: 30}
  - {name: C0D0, from: C0, to: D0, length: 30}
  - {name: C1B1, from: C1, to: B1, length: 30}
  - {name: C1C0, from: C1, to: C0, length: 30}
  - {name: C1C2, from: C1, to: C2, length: 30}
  - {name: C1D1, from: C1, to: D1, length: 30}
  - {name: C2B2, from: C2, to: B2, length: 30}
  - {name: C2C1, from: C2, to: C1, length: 30}
  - {name: C2C3, from: C2, to: C3, length: 30}
  - {name: C2D2, from: C2, to: D2, length: 30}
  - {name: C3B3, from: C3, to: B3, length: 30}
  - {name: C3C2, from: C3, to: C2, length: 30}
  - {name: C3D3, from: C3, to: D3, length: 30}
  - {name: D0C0, from: D0, to: C0, length: 30}
  - {name: D0D1, from: D0, to: D1, length: 30}
  - {name: D1C1, from: D1, to: C1, length: 30}
  - {name: D1D0, from: D1, to: D0, length: 30}
  - {name: D1D2, from: D1, to: D2, length: 30}
  - {name: D2C2, from: D2, to: C2, length: 30}
  - {name: D2D1, from: D2, to: D1, length: 30}
  - {name: D2D3, from: D2, to: D3, length: 30}
  - {name: D3C3, from: D3, to: C3, length: 30}
  - {name: D3D2, from: D3, to: D2, length: 30}
paths:
  r0: {sections: [B0A0, A0A1, A1A2]}
  r1: {sections: [D2D1, D1D0, D0C0, C0B0, B0B1, B1C1]}
  r2: {sections: [D0C0, C0C1, C1B1, B1B0, B0A0, A0A1]}
  r3: {sections: [C2D2, D2D3, D3C3]}
  r4: {sections: [D0D1, D1C1, C1C0, C0B0]}
  r5: {sections: [B1C1, C1C0, C0B0, B0A0, A0A1]}
cars:
  - {id: c0a, path: r0, start: 4, goal: 90}
  - {id: c0b, path: r0, start: 9, goal: 90}
  - {id: c1a, path: r1, start: 4, goal: 180}
  - {id: c1b, path: r1, start: 9, goal: 180}
  - {id: c2a, path: r2, start: 4, goal: 180}
  - {id: c2b, path: r2, start: 9, goal: 180}
  - {id: c3a, path: r3, start: 4, goal: 90}
  - {id: c3b, path: r3, start: 9, goal: 90}
  - {id: c4a, path: r4, start: 4, goal: 120}
  - {id: c4b, path: r4, start: 9, goal: 120}
  - {id: c5a, path: r5, start: 4, goal: 150}
  - {id: c5b, path: r5, start: 9, goal: 150}
