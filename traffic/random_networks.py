"""Random small scenarios, network included, seeded: the fuzzer of issue 23 (tests/test_traffic_fuzz.py,
bench/plan_fuzz.py).

A connected network of 3 to 5 nodes (a random tree and up to two more sections, lengths 3 to 12 in
halves), 2 or 3 simple paths of 1 to 4 sections, and 2 to 4 cars at rest on them, each starting in
the first two thirds of its path (in halves) and driving to its end; draws that break the security
distance at time 0 (:func:`traffic.scenario.spacing_conflicts`) are drawn again (after
:data:`DRAWS` of them, on another network).
"""

from __future__ import annotations

import random
from fractions import Fraction

from traffic.params import Params
from traffic.scenario import Car, Node, Route, Scenario, Section, Step, spacing_conflicts

DRAWS = 50
"""Draws of the cars on one network before another network is drawn."""


def _network(rng: random.Random) -> tuple[tuple[Node, ...], tuple[Section, ...]]:
    names = [f"n{k}" for k in range(rng.randint(3, 5))]
    pairs = [(names[rng.randrange(k)], names[k]) for k in range(1, len(names))]
    others = [(a, b) for i, a in enumerate(names) for b in names[i + 1:] if (a, b) not in pairs and (b, a) not in pairs]
    pairs += rng.sample(others, min(len(others), rng.randint(0, 2)))
    sections = tuple(Section(f"{a}_{b}", a, b, Fraction(rng.randint(6, 24), 2)) for a, b in pairs)
    return tuple(Node(n) for n in names), sections


def _path(rng: random.Random, name: str, sections: tuple[Section, ...]) -> Route:
    node = rng.choice([s.start for s in sections] + [s.end for s in sections])
    seen, steps = {node}, []
    for _ in range(rng.randint(1, 4)):
        ways = [(s, s.start == node) for s in sections if node in (s.start, s.end)
                and (s.end if s.start == node else s.start) not in seen]
        if not ways:
            break
        sec, forward = rng.choice(ways)
        node = sec.end if forward else sec.start
        seen.add(node)
        steps.append(Step(sec.name, forward))
    if not steps:
        return _path(rng, name, sections)
    return Route(name, tuple(steps))


def random_scenario(rng: random.Random, name: str = "random") -> Scenario:
    """One random small scenario; the caller's ``rng`` makes a sequence of them reproducible."""
    nodes, sections = _network(rng)
    paths = tuple(_path(rng, f"P{k}", sections) for k in range(rng.randint(2, 3)))
    bare = Scenario(name, f"<{name}>", Params(), nodes, sections, paths, ())
    for _ in range(DRAWS):
        cars = []
        for k in range(rng.randint(2, 4)):
            path = rng.choice(paths).name
            length = bare.path_length(path)
            cars.append(Car(str(k + 1), path, Fraction(rng.randrange(int(length * 4 / 3)), 2), length))
        candidate = Scenario(name, bare.source, bare.params, nodes, sections, paths, tuple(cars))
        if not spacing_conflicts(candidate):
            return candidate
    return random_scenario(rng, name)  # paths too short for their cars: another network


def random_scenarios(count: int, seed: int = 0) -> list[Scenario]:
    """``count`` random small scenarios drawn from ``random.Random(seed)``."""
    rng = random.Random(seed)
    return [random_scenario(rng, f"random_{seed}_{k}") for k in range(count)]
