"""The initial state distribution of the MDP (paper, appendix D).

Each car is present with probability 0.8 (drawn again if no car is present); a present car gets a
speed uniform in [0, max_speed] and a position uniform in the first two thirds of its route
(``[0, 2/3 * goal]``, measured from its path's first node); positions are redrawn until no two
present cars violate the security distance (rejection sampling: the positions and speeds are
uniform conditioned on safety, the presence flags keep their 0.8 marginals). Collisions after the
first step remain possible, as in the paper.

Positions and speeds are whole tenths (``k / TENTHS``, the float nearest the decimal), so that a
random instance is an exact decimal scenario for the solver (``traffic`` reads numbers as exact
rationals): ``Fraction(round(x * TENTHS), TENTHS)`` recovers them.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from learn.dynamics import Cars, collides
from learn.layout import Layout

PRESENCE = 0.8
ROUTE_FRACTION = 2 / 3
TENTHS = 10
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


def sample_initial_state(layout: Layout, rng: np.random.Generator) -> InitialState:
    """One draw of the initial distribution (see the module docstring)."""
    n = layout.n_cars
    present = rng.random(n) < PRESENCE
    while not present.any():
        present = rng.random(n) < PRESENCE
    top = np.floor(ROUTE_FRACTION * layout.goal * TENTHS).astype(np.int64)
    speed_top = int(np.floor(layout.max_speed * TENTHS + 1e-9))
    for _ in range(MAX_TRIES):
        position = np.where(present, rng.integers(0, top + 1) / TENTHS, 0.0)
        speed = np.where(present, rng.integers(0, speed_top + 1, size=n) / TENTHS, 0.0)
        state = InitialState(present, position, speed)
        if not collides(layout, state.cars()):
            return state
    raise RuntimeError(f"no safe initial state in {MAX_TRIES} draws")
