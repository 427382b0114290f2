"""The env's collision test is the continuous-time semantics (docs/traffic.md, "Semantics"), in
float64: on random episodes its per-step collision flag equals "the exact validator
(``traffic.validate.check_motions``) finds a violation within that step", the float episode
converted to exact rationals; and hand-set violations between two step instants are collisions (at
the default time_step 1: through a node, before a goal; a pass-through on one section needs a
longer step, pinned to time_step 3)."""

from __future__ import annotations

import json
from collections.abc import Iterable
from dataclasses import replace
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

from learn.mdp.dynamics import Cars, Rewards, collides, crosses, move, on_road, step
from learn.mdp.env import LayeredTrafficEnv
from learn.mdp.episode import episode_from_speeds
from learn.mdp.initial import InitialState
from learn.mdp.layout import Layout, build_layout, default_layout
from traffic.scenario_yaml import load, parse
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


def random_steps(episodes: Iterable[int], push: float):
    """(state before, collision flag, end-state-only flag) of every step of random episodes, episode
    ``e`` from ``reset(seed=e)`` with actions uniform in [-1, 1] shifted by ``push`` (towards full
    speed), drawn from ``default_rng(e)``."""
    env, out = LayeredTrafficEnv(), []
    for e in episodes:
        env.reset(seed=e)
        rng, done = np.random.default_rng(e), False
        while not done:
            before = env.cars
            action = np.clip(rng.uniform(-1, 1, 9) + push, -1, 1).astype(np.float32)
            _, _, terminated, truncated, info = env.step(action)
            out.append((before, info["collision"], bool(collides(LAYOUT, env.cars))))
            done = terminated or truncated
    return out


BETWEEN = (24, 36, 93, 212)
"""Random episodes (push 0) with a collision invisible at both step instants of its step: at
time_step 1 a car drives at most 9/4 per step, so these are rare (26 of the first 1,500 episodes,
found by running them; 2026-12-15): a car crossing a node closer than e to another."""


@pytest.mark.slow
@pytest.mark.parametrize("episodes, push", [(range(12), 0.0), (range(100, 110), 0.6), (range(200, 214), -0.2),
                                            (range(300, 320), 1.0), (BETWEEN, 0.0)],
                         ids=["push-0", "push-0.6", "push--0.2", "push-1", "between"])
def test_env_collisions_are_the_exact_validators_on_random_episodes(episodes, push):
    steps = random_steps(episodes, push)
    flags = [(flag, verdict(before)) for before, flag, _ in steps]
    decided = [(env, exact) for env, exact in flags if exact is not None]
    assert all(env == exact for env, exact in decided), [k for k, (a, b) in enumerate(flags) if a != b]
    assert len(decided) >= 0.95 * len(flags)
    assert sum(flag for flag, _ in decided) >= len(episodes) // 2 and sum(not flag for flag, _ in decided) >= 50


def near_nodes(rng: np.random.Generator, count: int):
    """``count`` random states safe now: some cars of the paths through one inner node, each
    within 4 of it, random float speeds (where the rules bite within one step: a car drives at
    most 9/4 in a step, e = 3)."""
    scenario = LAYOUT.scenario
    nodes = sorted({n for c in scenario.cars for n in scenario.path_nodes(c.path)[1:-1]})
    while count:
        node = nodes[rng.integers(len(nodes))]
        at = np.array([float(scenario.node_offset(c.path, node)) if node in scenario.path_nodes(c.path) else -1.0
                       for c in scenario.cars])
        present = (at >= 0) & (rng.random(9) < 0.4)
        position = np.clip(at + rng.uniform(-4, 4, 9), 0, LAYOUT.goal - 1e-9) * present
        start = Cars(position, rng.uniform(0, LAYOUT.max_speed, 9) * present, present, np.zeros(9, bool))
        if present.sum() >= 2 and not collides(LAYOUT, start):
            count -= 1
            yield start


@pytest.mark.slow
def test_env_collisions_are_the_exact_validators_on_random_states():
    """One step from random states near the nodes: many more collisions between the step instants
    than in episodes (9 of 600 here, against 26 in 1,500 episodes)."""
    flags, between = [], 0
    for start in near_nodes(np.random.default_rng(5), 600):
        nxt, _, _, _, collision = step(LAYOUT, Rewards(), start, np.zeros(9))
        flags.append((bool(collision), verdict(start)))
        between += bool(collision) and not collides(LAYOUT, nxt)
    decided = [(env, exact) for env, exact in flags if exact is not None]
    assert all(env == exact for env, exact in decided), [k for k, (a, b) in enumerate(flags) if a != b]
    assert len(decided) >= 0.95 * len(flags) and between >= 5
    assert sum(f for f, _ in decided) >= 60 and sum(not f for f, _ in decided) >= 200


def test_random_episodes_contain_collisions_between_steps_only():
    """Not a vacuous cross-check: some collisions are invisible at the end of the step (and at its
    start: every episode state before a collision is safe), and the exact validator sees them."""
    steps = random_steps(BETWEEN, 0.0)
    between = [before for before, flag, at_end in steps if flag and not at_end]
    assert len(between) == len(BETWEEN) and all(verdict(before) for before in between)


def cars(**spec: tuple[float, float]) -> Cars:
    present, position, speed = np.zeros(9, bool), np.zeros(9), np.zeros(9)
    for name, (x, v) in spec.items():
        k = CARS[name[1:]]
        present[k], position[k], speed[k] = True, x, v
    return Cars(position, speed, present, np.zeros(9, bool))


@pytest.mark.parametrize(
    "spec, expected, between",
    [
        # time_step 1: every car drives position + s * speed, s in [0, 1]
        # rule 1: car 1 at 2 (speed 9/4) closes on car 2 standing at 7 (P0): 5 apart, then 2.75
        ({"c1": (2.0, 2.25), "c2": (7.0, 0.0)}, True, False),
        ({"c1": (2.0, 2.0), "c2": (7.0, 0.0)}, False, False),  # it ends exactly e behind: allowed
        # rule 3: car 1 (P0) enters n4_n6 at 102.4264 half a time unit into the step while car 7
        # (P2, backwards on n4_n6) is on it (57 + 1 = 58 at the end): both on n4_n6; at s = 0 they
        # head for n4 from both sides 1 + 3 = 4 apart (rule 2)
        ({"c1": (101.4264, 2.0), "c7": (57.0, 1.0)}, True, False),
        # rule 2 through n3 between steps: car 4 (P1) crosses n3 (60) at s = 1/2 onto n3_n5 while
        # car 1 (P0) stands 2.5 past it on n3_n4: 0 + 2.5 < e then; 1 + 2.5 at both ends
        ({"c1": (62.5, 0.0), "c4": (59.0, 2.0)}, True, True),
        ({"c1": (63.0, 0.0), "c4": (59.0, 2.0)}, False, False),  # 3 past n3: exactly e as car 4 crosses it
        # a car past its goal inside the step has left the road: car 7 (goal 138) leaves at s = 1/2,
        # car 8 (speed 9/4) is then 3.75 - 1.25 / 2 = 3.125 behind; at s = 1 it is at 136, which
        # would be 2.5 behind car 7 still on the road (138.5)
        ({"c7": (137.5, 1.0), "c8": (133.75, 2.25)}, False, False),
        # ... and car 8 a quarter closer: 3.5 - 1.25 / 2 = 2.875 behind as car 7 leaves at s = 1/2
        ({"c7": (137.5, 1.0), "c8": (134.0, 2.25)}, True, True),
    ],
    ids=["rule-1-closing", "rule-1-exactly-e", "rule-3-head-on", "rule-2-through-n3", "rule-2-exactly-e",
         "goal-left", "goal-not-yet"],
)
def test_hand_set_steps(spec, expected, between):
    """``between``: a collision invisible at both step instants (the end of the step is safe)."""
    start = cars(**spec)
    assert bool(crosses(LAYOUT, start)) == expected == exact_step(start)
    assert not collides(LAYOUT, start)
    assert bool(collides(LAYOUT, move(LAYOUT, start, np.zeros(9)))) == (expected and not between)


OLD_STEP = build_layout(replace(LAYOUT.scenario, params=replace(LAYOUT.scenario.params, time_step=Fraction(3),
                                                                max_speed=Fraction(2))))
"""The paper's network with the former default step (time_step 3, max_speed 2): a rear car drives
up to 6 = 2e further than the car ahead in one step, enough to drive through it between two
steps, which the default step (at most 9/4 per step) never allows on one section."""


@pytest.mark.parametrize("spec, expected, between", [({"c1": (2.0, 2.0), "c2": (5.0, 0.0)}, True, True),
                                                     ({"c1": (2.0, 2.0), "c2": (8.0, 0.0)}, True, False),
                                                     ({"c1": (2.0, 2.0), "c2": (11.0, 0.0)}, False, False)],
                         ids=["pass-through", "drive-into", "exactly-e"])
def test_rule_1_pass_through_with_a_step_of_3(spec, expected, between):
    # car 1 at 2 (P0) drives 3 * 2 = 6 in one step, to 8: with car 2 standing at 5 it starts e
    # behind and ends e ahead of it, level with it at s = 3/2 (safe at both step instants); with
    # car 2 at 8 it ends level with it; with car 2 at 11 it ends exactly e behind (allowed)
    start = cars(**spec)
    assert bool(crosses(OLD_STEP, start)) == expected == exact_step(start, layout=OLD_STEP)
    assert not collides(OLD_STEP, start)
    assert bool(collides(OLD_STEP, move(OLD_STEP, start, np.zeros(9)))) == (expected and not between)


def test_batches_keep_their_shape():
    start = cars(c1=(2.0, 2.25), c2=(7.0, 0.0))
    safe = cars(c1=(2.0, 2.0), c2=(7.0, 0.0))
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


@pytest.mark.slow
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
