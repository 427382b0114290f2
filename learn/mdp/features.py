"""Optional per-car features appended to the paper's 720 numbers (issue 13, point 4; off by default).

The features are a function of the 720-number observation alone (:func:`augment`), so the env, the
vector env and a dataset of 720-number episodes (``learn.algo.buffer``) give the same numbers bit for
bit. The observation names every car on the road by its code (appendix D: 9 distinct codes in
{-1, 0, 1}^2, field 4 = 1 in a filled slot), its piece (the slot's place) and its position within the
piece (a fraction of the piece's length): :func:`decode` recovers the cars on the road, their route
positions up to float32 rounding, and their speeds.

Per car, :data:`PER_CAR` = 5 numbers, all zero for a car off the road (absent or finished):

    0  on the road: 1
    1  distance left to its goal / the longest goal distance of the layout, in (0, 1]
    2  smallest gap to another car on the road now (the rules of section 2, ``learn.mdp.dynamics.pair_gaps``)
    3  the same after one step at the current speeds (positions + time_step * speed; cars past their goal leave)
    4  the same after two steps

A gap g is reported as clip(g, -c, c) / c with c = :data:`GAP_SCALE` x the security distance (1: no
car related within c); rule 3 (opposite directions on one section) is the gap 0.

:func:`observation` (a state's observation, features included) runs compiled where
``learn/mdp/_observe_core.pyx`` is built: the same float operations as :func:`learn.mdp.dynamics.observe`
then :func:`augment`, bit for bit (tests/test_observe_core.py).
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import TypeVar

import numpy as np

from learn.mdp.dynamics import Cars, flat_arrays, observe, pair_gaps
from learn.mdp.layout import Layout

PER_CAR = 5
GAP_SCALE = 4.0
LOOKAHEAD = (0, 1, 2)
"""Steps ahead (at the current speeds) of the gap features."""
T = TypeVar("T")


def obs_size(layout: Layout, features: bool) -> int:
    """The observation's length: the paper's 720, plus ``PER_CAR`` per car with features."""
    return layout.obs_size + (PER_CAR * layout.n_cars if features else 0)


_PER_LAYOUT: dict[tuple[str, int], tuple[Layout, object]] = {}


def _per_layout(build: Callable[[Layout], T]) -> Callable[[Layout], T]:
    """``build`` cached per layout object (layouts are frozen; the entry keeps its layout alive, so its
    id is not reused)."""
    def cached(layout: Layout) -> T:
        key = (f"{build.__module__}.{build.__qualname__}", id(layout))
        entry = _PER_LAYOUT.get(key)
        if entry is None or entry[0] is not layout:
            entry = _PER_LAYOUT[key] = (layout, build(layout))
        return entry[1]
    return functools.wraps(build)(cached)


@_per_layout
def _piece_offset(layout: Layout) -> np.ndarray:
    """(n, P): where piece p starts on car i's route (NaN if the route does not pass it); cached per layout."""
    table = np.full((layout.n_cars, layout.n_pieces), np.nan)
    for car, (pieces, offsets) in enumerate(zip(layout.leg_piece, layout.leg_offset, strict=True)):
        for piece, offset in zip(pieces, offsets, strict=True):
            if piece < 0:
                continue
            if not np.isnan(table[car, piece]):
                raise ValueError(f"car {layout.car_ids[car]} drives piece {layout.piece_names[piece]} twice: the"
                                 " observation does not tell where it is")
            table[car, piece] = offset
    if len({tuple(code) for code in layout.car_code}) != layout.n_cars:
        raise ValueError("two cars share an identifier code: the observation does not tell them apart")
    return table


def _slots(layout: Layout, obs: np.ndarray) -> np.ndarray:
    obs = np.asarray(obs)
    if obs.shape[-1] < layout.obs_size:
        raise ValueError(f"an observation has {obs.shape[-1]} numbers, expected at least {layout.obs_size}")
    return obs[..., : layout.obs_size].reshape(obs.shape[:-1] + (layout.n_pieces, layout.slots, 5))


def _filled(layout: Layout, slots: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The filled slots of a flat batch (m, pieces * slots, 5) whose code is a car's: (state, slot, car)
    index arrays, and the (m, n) mask of the cars found."""
    state, slot = np.nonzero(slots[..., 4] == 1.0)
    same = (slots[state, slot, None, 2:4] == np.asarray(layout.car_code, dtype=slots.dtype)).all(-1)  # (k, n)
    known = same.any(-1)
    state, slot, car = state[known], slot[known], same[known].argmax(-1)
    road = np.zeros((slots.shape[0], layout.n_cars), dtype=bool)
    road[state, car] = True
    return state, slot, car, road


def road_mask(layout: Layout, obs: np.ndarray) -> np.ndarray:
    """(..., n) bool: the cars on the road (present and unfinished) in an observation; exact."""
    slots = _slots(layout, obs)
    flat = slots.reshape((-1, layout.n_pieces * layout.slots, 5))
    return _filled(layout, flat)[3].reshape(slots.shape[:-3] + (layout.n_cars,))


def decode(layout: Layout, obs: np.ndarray) -> Cars:
    """The cars on the road of an observation (positions and speeds up to float32 rounding); cars off
    the road come out absent, at position 0 with speed 0."""
    slots = _slots(layout, obs)
    flat = slots.reshape((-1, layout.n_pieces * layout.slots, 5))
    state, slot, car, road = _filled(layout, flat)
    piece = slot // layout.slots
    position, speed = np.zeros(road.shape), np.zeros(road.shape)
    position[state, car] = (_piece_offset(layout)[car, piece]
                            + flat[state, slot, 0].astype(np.float64) * layout.piece_lengths[piece])
    speed[state, car] = flat[state, slot, 1].astype(np.float64) * layout.max_speed
    shape = slots.shape[:-3] + (layout.n_cars,)
    return Cars(position.reshape(shape), speed.reshape(shape), road.reshape(shape), np.zeros(shape, dtype=bool))


def car_features(layout: Layout, cars: Cars) -> np.ndarray:
    """(..., n * PER_CAR) float32: the features of the module docstring, car by car."""
    road = cars.present & ~cars.finished
    scale = GAP_SCALE * layout.security_distance
    a, b = layout.pairs
    member = np.zeros((layout.n_cars, len(a)), dtype=bool)
    member[a, np.arange(len(a))] = member[b, np.arange(len(a))] = True
    steps = np.asarray(LOOKAHEAD, dtype=np.float64).reshape((-1,) + (1,) * cars.position.ndim)
    position = cars.position + steps * layout.time_step * cars.speed  # (lookahead, ..., n)
    ahead = Cars(position, np.broadcast_to(cars.speed, position.shape),
                 np.broadcast_to(cars.present, position.shape), cars.finished | (position >= layout.goal))
    gaps = np.where(member, pair_gaps(layout, ahead)[..., None, :], np.inf).min(-1, initial=np.inf)
    gaps = np.where(road, np.clip(gaps, -scale, scale) / scale, 0.0)
    columns = [road.astype(np.float64), np.where(road, (layout.goal - cars.position) / layout.goal.max(), 0.0)]
    return np.stack(columns + list(gaps), -1).astype(np.float32).reshape(road.shape[:-1] + (layout.n_cars * PER_CAR,))


def observation(layout: Layout, cars: Cars, features: bool) -> np.ndarray:
    """What a policy sees of ``cars``: the 720-number observation, followed by the per-car features
    if ``features``. Computed by the compiled core (``learn.mdp._observe_core``: the same numbers
    as ``observe`` then :func:`augment`, bit for bit) where it is built, by those two elsewhere."""
    core = _compiled_core(layout)
    if core is None:
        obs = observe(layout, cars)
        return augment(layout, obs) if features else obs
    arrays = flat_arrays(cars, layout.n_cars)
    out = np.empty((len(arrays[0]), obs_size(layout, features)), np.float32)
    core.observe(*arrays, features, out)
    return out.reshape(np.shape(cars.position)[:-1] + (out.shape[-1],))


@_per_layout
def _compiled_core(layout: Layout):
    """The compiled observation of ``layout`` (cached per layout), or None where it is not built."""
    try:
        from learn.mdp._observe_core import Core
    except ImportError:
        return None
    return Core(layout, _piece_offset(layout), GAP_SCALE * layout.security_distance, np.asarray(LOOKAHEAD, float))


def augment(layout: Layout, obs: np.ndarray) -> np.ndarray:
    """The 720-number observation(s) followed by their per-car features, float32."""
    obs = np.asarray(obs, dtype=np.float32)
    return np.concatenate([obs, car_features(layout, decode(layout, obs))], -1)
