"""Initial states of the MDP (paper, appendix D): the traffic layer's random instances.

One implementation of the distribution: :func:`traffic.random_instances.random_instance` on the
layout's scenario with the layout's :class:`learn.mdp.distributions.Sampling` (the paper's: each car
present with probability 0.8, at least one; a start on a grid of tenths in the first two thirds of
its path, the cars of one path in the order of their goals; a speed in tenths of [0, nominal
speed]; redrawn until ``traffic.scenario.spacing_conflicts`` finds none; the named distributions
of :mod:`learn.mdp.distributions` change the scenario and these parameters). The env draws such
an instance from a ``random.Random`` seeded by its own ``np_random`` and, as a safeguard in floats,
redraws while the instance breaks one of the env's three rules (:func:`learn.mdp.dynamics.collides`;
``spacing_conflicts`` checks the same rules exactly, rule 2 through any shared node included), so
every initial state is safe; collisions after the first step remain possible, as in the paper.
"""

from __future__ import annotations

import random
from collections.abc import Mapping
from dataclasses import dataclass, replace
from fractions import Fraction

import numpy as np

from learn.mdp.dynamics import Cars, collides
from learn.mdp.layout import Layout
from traffic.random_instances import random_instance
from traffic.scenario import Car, Scenario

MAX_TRIES = 10_000


@dataclass(frozen=True)
class InitialState:
    """Per car (in scenario order): present, position along its path, speed."""

    present: np.ndarray
    position: np.ndarray
    speed: np.ndarray

    def cars(self) -> Cars:
        n = len(self.present)
        return Cars(self.position.astype(np.float64), self.speed.astype(np.float64), self.present.astype(bool),
                    np.zeros(n, dtype=bool))

    @classmethod
    def coerce(cls, layout: Layout, state: InitialState | Mapping) -> InitialState:
        """An InitialState from itself or a mapping with keys present/position/speed; checked."""
        if isinstance(state, Mapping):
            state = cls(*(np.asarray(state[k]) for k in ("present", "position", "speed")))
        present = np.asarray(state.present, dtype=bool)
        position = np.asarray(state.position, dtype=np.float64)
        speed = np.asarray(state.speed, dtype=np.float64)
        n = layout.n_cars
        if not present.shape == position.shape == speed.shape == (n,):
            raise ValueError(f"an initial state needs {n} values for each of present, position, speed")
        if not present.any():
            raise ValueError("an initial state needs at least one present car")
        if np.any(present & ((position < 0) | (position >= layout.goal))):
            raise ValueError("present cars must stand in [0, goal) of their path")
        if np.any(present & ((speed < 0) | (speed > layout.max_speed))):
            raise ValueError(f"speeds must lie in [0, {layout.max_speed}]")
        out = cls(present, np.where(present, position, 0.0), np.where(present, speed, 0.0))
        if collides(layout, out.cars()):
            raise ValueError("the initial state violates the security distance (rules of section 2)")
        return out

    @classmethod
    def from_scenario(cls, layout: Layout, scenario: Scenario) -> InitialState:
        """The state of a scenario on the layout's network (its cars by id; the others absent)."""
        present, position, speed = np.zeros(layout.n_cars, bool), np.zeros(layout.n_cars), np.zeros(layout.n_cars)
        for car in scenario.cars:
            k = layout.car_ids.index(car.id)
            present[k], position[k], speed[k] = True, float(car.start), float(car.speed or 0)
        return cls(present, position, speed)

    def to_scenario(self, layout: Layout, name: str | None = None) -> Scenario:
        """The traffic scenario of this state: present cars with exact starts and speeds (the
        decimal of each float, e.g. 0.3 -> 3/10), paths and goals of the layout's scenario."""
        base = layout.scenario
        cars = tuple(
            Car(car.id, car.path, Fraction(repr(float(self.position[k]))), car.goal,
                Fraction(repr(float(self.speed[k]))))
            for k, car in enumerate(base.cars) if self.present[k]
        )
        return replace(base, name=name or base.name, cars=cars)


def sample_instance(layout: Layout, rng: np.random.Generator) -> tuple[InitialState, Scenario]:
    """A random instance of the layout's scenario that is safe under the env's rules."""
    draws = random.Random(int(rng.integers(2**63)))
    for _ in range(MAX_TRIES):
        s = layout.sampling
        scenario = random_instance(layout.scenario, draws, presence=s.presence, reach=s.reach, resolution=s.resolution)
        state = InitialState.from_scenario(layout, scenario)
        if not collides(layout, state.cars()):
            return state, scenario
    raise RuntimeError(f"no safe initial state in {MAX_TRIES} draws")


def sample_initial_state(layout: Layout, rng: np.random.Generator) -> InitialState:
    return sample_instance(layout, rng)[0]
