"""The env's collision test is the continuous-time semantics (docs/traffic.md, "Semantics"), in
float64: on random episodes its per-step collision flag equals "the exact validator
(``traffic.validate.check_motions``) finds a violation within that step", the float episode
converted to exact rationals; and hand-set pass-throughs between two steps are collisions."""

from __future__ import annotations

import json
from dataclasses import replace
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

from learn.mdp.dynamics import Cars, Rewards, collides, crosses, on_road, step
from learn.mdp.env import LayeredTrafficEnv
from learn.mdp.episode import episode_from_speeds
from learn.mdp.initial import InitialState
from learn.mdp.layout import Layout, build_layout, default_layout
from traffic.scenario import load, parse
from traffic.validate import check_motions

LAYOUT = default_layout()
CARS = {c: k for k, c in enumerate(LAYOUT.car_ids)}
REGRESSION = Path(__file__).parent / "regression"


TIE = Fraction(1, 10**9)
"""Gaps this close to e are ties that float64 cannot decide (random states on a grid of tenths
hit gaps of exactly e in decimals, which are 3 +- 1e-15 as floats)."""


def exact_step(cars: Cars, slack: Fraction = Fraction(0), layout: Layout = LAYOUT) -> bool:
    """check_motions on the step from ``cars``, with security distance e + ``slack``: every car on
    the road drives position + s * speed, s in [0, time_step], exactly (the floats as rationals)."""
    dt = Fraction(layout.time_step)
    motions = {}
    for k in np.flatnonzero(on_road(cars)):
        p, v = Fraction(float(cars.position[k])), Fraction(float(cars.speed[k]))
        motions[layout.car_ids[k]] = ((Fraction(0), p), (dt, p + dt * v))
    scenario = layout.scenario
    params = replace(scenario.params, security_distance=scenario.params.security_distance + slack)
    return bool(check_motions(replace(scenario, params=params), motions))


def verdict(cars: Cars, layout: Layout = LAYOUT) -> bool | None:
    """The exact verdict of the step, None when a change of e by TIE changes it (a tie)."""
    below, above = exact_step(cars, -TIE, layout), exact_step(cars, TIE, layout)
    return below if below == above else None


def random_steps(seed: int, episodes: int, push: float):
    """(state before, collision flag, end-state-only flag) of every step of random episodes;
    actions uniform in [-1, 1] shifted by ``push`` (towards full speed)."""
    env, rng = LayeredTrafficEnv(), np.random.default_rng(seed)
    out = []
    for e in range(episodes):
        env.reset(seed=seed * 1000 + e)
        done = False
        while not done:
            before = env.cars
            action = np.clip(rng.uniform(-1, 1, 9) + push, -1, 1).astype(np.float32)
            _, _, terminated, truncated, info = env.step(action)
            out.append((before, info["collision"], bool(collides(LAYOUT, env.cars))))
            done = terminated or truncated
    return out


@pytest.mark.parametrize("seed, episodes, push", [(1, 12, 0.0), (2, 10, 0.6), (4, 10, -0.5), (7, 20, 1.0)])
def test_env_collisions_are_the_exact_validators_on_random_episodes(seed, episodes, push):
    steps = random_steps(seed, episodes, push)
    flags = [(flag, verdict(before)) for before, flag, _ in steps]
    decided = [(env, exact) for env, exact in flags if exact is not None]
    assert all(env == exact for env, exact in decided), [k for k, (a, b) in enumerate(flags) if a != b]
    assert len(decided) >= 0.95 * len(flags)
    assert sum(flag for flag, _ in decided) >= episodes // 2 and sum(not flag for flag, _ in decided) >= 50


def near_nodes(rng: np.random.Generator, count: int):
    """``count`` random states safe now: some cars of the paths through one inner node, each
    within 7 of it, random float speeds (where the rules bite within one step)."""
    scenario = LAYOUT.scenario
    nodes = sorted({n for c in scenario.cars for n in scenario.path_nodes(c.path)[1:-1]})
    while count:
        node = nodes[rng.integers(len(nodes))]
        at = np.array([float(scenario.node_offset(c.path, node)) if node in scenario.path_nodes(c.path) else -1.0
                       for c in scenario.cars])
        present = (at >= 0) & (rng.random(9) < 0.4)
        position = np.clip(at + rng.uniform(-7, 7, 9), 0, LAYOUT.goal - 1e-9) * present
        start = Cars(position, rng.uniform(0, LAYOUT.max_speed, 9) * present, present, np.zeros(9, bool))
        if present.sum() >= 2 and not collides(LAYOUT, start):
            count -= 1
            yield start


def test_env_collisions_are_the_exact_validators_on_random_states():
    """One step from random states near the nodes: many more pass-throughs than in episodes."""
    flags, between = [], 0
    for start in near_nodes(np.random.default_rng(5), 300):
        nxt, _, _, _, collision = step(LAYOUT, Rewards(), start, np.zeros(9))
        flags.append((bool(collision), verdict(start)))
        between += bool(collision) and not collides(LAYOUT, nxt)
    decided = [(env, exact) for env, exact in flags if exact is not None]
    assert all(env == exact for env, exact in decided), [k for k, (a, b) in enumerate(flags) if a != b]
    assert len(decided) >= 0.95 * len(flags) and between >= 3
    assert sum(f for f, _ in decided) >= 30 and sum(not f for f, _ in decided) >= 100


def test_random_episodes_contain_collisions_between_steps_only():
    """Not a vacuous cross-check: some collisions are invisible at the end of the step."""
    steps = random_steps(2, 10, 0.6)
    assert sum(flag and not at_end for _, flag, at_end in steps) >= 2


def cars(**spec: tuple[float, float]) -> Cars:
    present, position, speed = np.zeros(9, bool), np.zeros(9), np.zeros(9)
    for name, (x, v) in spec.items():
        k = CARS[name[1:]]
        present[k], position[k], speed[k] = True, x, v
    return Cars(position, speed, present, np.zeros(9, bool))


@pytest.mark.parametrize(
    "spec, expected",
    [
        # rule 1: car 1 at 2 drives through car 2 standing at 6 (P0): 6 in one step
        ({"c1": (2.0, 2.0), "c2": (8.0, 0.0)}, True),
        ({"c1": (2.0, 2.0), "c2": (11.0, 0.0)}, False),  # it ends exactly e behind: allowed
        # rule 3: car 1 (P0) enters n4_n6 at 102.4264 + 0 while car 7 (P2, backwards on n4_n6)
        # leaves it at 60 one time unit later: both on n4_n6 for 1/2 time unit
        ({"c1": (100.4264, 2.0), "c7": (57.0, 1.0)}, True),
        # rule 2 through n3 between steps: car 4 (P1) crosses n3 (60) at s = 1.75 onto n3_n5 while
        # car 1 (P0) stands 2.5 past it on n3_n4: 0 + 2.5 < e then; 3.5 + 2.5 and 2.5 + 2.5 at the ends
        ({"c1": (62.5, 0.0), "c4": (56.5, 2.0)}, True),
        ({"c1": (63.0, 0.0), "c4": (56.5, 2.0)}, False),  # 3 past n3: exactly e as car 4 crosses it
        # a car past its goal inside the step has left the road: car 7 (goal 138) leaves at s = 1
        ({"c7": (137.0, 1.0), "c8": (131.5, 2.0)}, False),
        ({"c7": (137.0, 0.25), "c8": (131.5, 2.0)}, True),  # still there at s = 4 - ... : 1.5 apart at s = 3
    ],
    ids=["rule-1-pass-through", "rule-1-exactly-e", "rule-3-head-on", "rule-2-through-n3", "rule-2-exactly-e",
         "goal-left", "goal-not-yet"],
)
def test_hand_set_steps(spec, expected):
    start = cars(**spec)
    assert bool(crosses(LAYOUT, start)) == expected == exact_step(start)
    assert not collides(LAYOUT, start)


def test_batches_keep_their_shape():
    start = cars(c1=(2.0, 2.0), c2=(8.0, 0.0))
    safe = cars(c1=(2.0, 2.0), c2=(11.0, 0.0))
    batch = Cars(*(np.stack([np.stack([a, b]), np.stack([b, b])]) for a, b in zip(start, safe, strict=True)))
    assert crosses(LAYOUT, batch).tolist() == [[True, False], [False, False]]


@pytest.mark.parametrize("name, steps", [("paper", 5), ("random0", 8), ("corridor", 15)])
def test_the_step_only_refinements_trajectories_collide_in_the_env(name, steps):
    """tests/regression (see tests/test_validate.py): replayed in the env on their own network, the
    step-only refinement's trajectories collide in the step where the validator's first violation
    begins (paper: t in (12, 15); random0: t = 21.54; corridor: t = 42.25), never at a step instant.
    The env's e is 1e-6 less: the trajectories keep gaps of exactly e at some step instants, which
    the float32 actions of an episode turn into 3 - 2e-8 (the solver's episodes keep a margin)."""
    scenario = load(REGRESSION / f"{name}.yaml")
    data = json.loads((REGRESSION / f"{name}.json").read_text())
    params = replace(scenario.params, security_distance=scenario.params.security_distance - Fraction(1, 10**6))
    layout = build_layout(replace(scenario, params=params))
    speeds = np.array([[float(Fraction(v)) for v in car["speeds"][:-1]] for car in data["cars"]]).T
    episode = episode_from_speeds(InitialState.from_scenario(layout, scenario), speeds, layout)
    assert not episode.success and len(episode) == steps and episode.terminated[-1]
    assert episode.rewards[-1] < 0 and (episode.rewards[:-1] > 0).all()


SHORT = """
name: short
params: {security_distance: 1, max_speed: 2, time_step: 3}
nodes: {a: ~, b: ~, c: ~, d: ~, e: ~, f: ~, g: ~}
sections:
  - {from: a, to: b, length: 2}
  - {from: b, to: c, length: 1.5}
  - {from: c, to: d, length: 4}
  - {from: d, to: e, length: 10}
  - {from: f, to: c, length: 5}
  - {from: c, to: g, length: 5}
paths: {P: [a, b, c, d, e], Q: [e, d, c, b, a], R: [f, c, g]}
cars:
  - {id: 1, path: P, start: 0, goal: 17.5}
  - {id: 2, path: P, start: 1, goal: 17.5}
  - {id: 3, path: Q, start: 0, goal: 17.5}
  - {id: 4, path: R, start: 0, goal: 10}
  - {id: 5, path: R, start: 2, goal: 10}
"""


def test_a_network_of_short_sections_crossed_several_per_step():
    """Any network: sections shorter than one step's drive (up to 4 of them touched in a step),
    two-way traffic and a crossing at c; random states, the env against check_motions."""
    scenario = parse(SHORT, "short.yaml")
    layout = build_layout(scenario)
    assert layout.step_sections == 4
    rng, flags = np.random.default_rng(3), []
    while len(flags) < 300:
        present = rng.random(5) < 0.7
        start = Cars(rng.uniform(0, layout.goal) * present, rng.uniform(0, 2, 5) * present, present, np.zeros(5, bool))
        if present.sum() < 2 or collides(layout, start):
            continue
        nxt, _, _, _, collision = step(layout, Rewards(), start, np.zeros(5))
        flags.append((bool(collision), verdict(start, layout), bool(collides(layout, nxt))))
    decided = [(env, exact, end) for env, exact, end in flags if exact is not None]
    assert all(env == exact for env, exact, _ in decided)
    assert len(decided) >= 0.95 * len(flags) and sum(env and not end for env, _, end in decided) >= 20
