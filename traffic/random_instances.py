"""Random instances on a fixed network (appendix D, "initial state distribution"), seeded.

Each car of a base scenario is present with probability ``presence`` (0.8 in the paper); a
present car keeps its path and goal and gets a random start in the first ``reach`` (two thirds)
of its path, on a grid of ``1/resolution``, and a random initial speed in [0, nominal speed].
Starts on one path keep the cars' order of goals (a car never has to overtake to reach its goal)
and every draw is redrawn until the security distance holds (``spacing_conflicts``).
"""

from __future__ import annotations

import random
from dataclasses import replace
from fractions import Fraction

from traffic.scenario import Car, Scenario, spacing_conflicts


def random_instance(base: Scenario, rng: random.Random, *, presence: float = 0.8,
                    reach: Fraction = Fraction(2, 3), resolution: int = 10, name: str | None = None) -> Scenario:
    """One random instance; the caller's ``rng`` makes a sequence of them reproducible."""
    while True:
        present = [car for car in base.cars if rng.random() < presence]
        if not present:
            continue
        starts: dict[str, Fraction] = {}
        for path in dict.fromkeys(car.path for car in present):
            cars = sorted((c for c in present if c.path == path), key=lambda c: c.goal)
            limit = int(base.path_length(path) * reach * resolution)
            draws = sorted(Fraction(rng.randrange(limit), resolution) for _ in cars)
            starts.update({c.id: d for c, d in zip(cars, draws, strict=True)})
        cars = tuple(
            Car(c.id, c.path, starts[c.id], c.goal,
                Fraction(rng.randrange(resolution + 1), resolution) * base.params.nominal_speed)
            for c in present
        )
        candidate = replace(base, name=name or base.name, cars=cars)
        if all(c.start < c.goal for c in cars) and not spacing_conflicts(candidate):
            return candidate


def random_instances(base: Scenario, count: int, seed: int = 0, **options) -> list[Scenario]:
    """``count`` random instances of ``base`` drawn from ``random.Random(seed)``."""
    rng = random.Random(seed)
    return [random_instance(base, rng, name=f"{base.name}_r{seed}_{i}", **options) for i in range(count)]
