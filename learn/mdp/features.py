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
"""

from __future__ import annotations

import numpy as np

from learn.mdp.dynamics import Cars, observe, pair_gaps
from learn.mdp.layout import Layout

PER_CAR = 5
GAP_SCALE = 4.0
LOOKAHEAD = (0, 1, 2)
"""Steps ahead (at the current speeds) of the gap features."""


def obs_size(layout: Layout, features: bool) -> int:
    """The observation's length: the paper's 720, plus ``PER_CAR`` per car with features."""
    return layout.obs_size + (PER_CAR * layout.n_cars if features else 0)


_OFFSETS: dict[int, tuple[Layout, np.ndarray]] = {}


def _piece_offset(layout: Layout) -> np.ndarray:
    """(n, P): where piece p starts on car i's route (NaN if the route does not pass it); cached per layout."""
    cached = _OFFSETS.get(id(layout))
    if cached is not None and cached[0] is layout:
        return cached[1]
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
    _OFFSETS[id(layout)] = (layout, table)
    return table


def _slots(layout: Layout, obs: np.ndarray) -> np.ndarray:
    obs = np.asarray(obs)
    if obs.shape[-1] < layout.obs_size:
        raise ValueError(f"an observation has {obs.shape[-1]} numbers, expected at least {layout.obs_size}")
    return obs[..., : layout.obs_size].reshape(obs.shape[:-1] + (layout.n_pieces, layout.slots, 5))


def _match(layout: Layout, slots: np.ndarray) -> np.ndarray:
    """(..., n, P, S): car i sits in piece p, slot s."""
    filled = slots[..., 4] == 1.0
    code = np.asarray(layout.car_code)[:, None, None, :]  # (n, 1, 1, 2)
    return filled[..., None, :, :] & (slots[..., None, :, :, 2:4] == code).all(-1)


def road_mask(layout: Layout, obs: np.ndarray) -> np.ndarray:
    """(..., n) bool: the cars on the road (present and unfinished) in an observation; exact."""
    return _match(layout, _slots(layout, obs)).any((-2, -1))


def decode(layout: Layout, obs: np.ndarray) -> Cars:
    """The cars on the road of an observation (positions and speeds up to float32 rounding); cars off
    the road come out absent, at position 0 with speed 0."""
    slots = _slots(layout, obs)
    match = _match(layout, slots)
    road = match.any((-2, -1))
    piece = match.any(-1).argmax(-1)  # (..., n)
    frac = np.where(match, slots[..., None, :, :, 0], 0).sum((-2, -1), dtype=np.float64)
    speed = np.where(match, slots[..., None, :, :, 1], 0).sum((-2, -1), dtype=np.float64) * layout.max_speed
    offset = np.take_along_axis(np.broadcast_to(_piece_offset(layout), road.shape + (layout.n_pieces,)),
                                piece[..., None], -1)[..., 0]
    position = np.where(road, offset + frac * layout.piece_lengths[piece], 0.0)
    return Cars(position, np.where(road, speed, 0.0), road, np.zeros_like(road))


def car_features(layout: Layout, cars: Cars) -> np.ndarray:
    """(..., n * PER_CAR) float32: the features of the module docstring, car by car."""
    road = cars.present & ~cars.finished
    scale = GAP_SCALE * layout.security_distance
    a, b = layout.pairs
    member = np.zeros((layout.n_cars, len(a)), dtype=bool)
    member[a, np.arange(len(a))] = member[b, np.arange(len(a))] = True
    columns = [road.astype(np.float64), np.where(road, (layout.goal - cars.position) / layout.goal.max(), 0.0)]
    for k in LOOKAHEAD:
        position = cars.position + k * layout.time_step * cars.speed
        ahead = Cars(position, cars.speed, cars.present, cars.finished | (position >= layout.goal))
        gaps = np.where(member, pair_gaps(layout, ahead)[..., None, :], np.inf).min(-1, initial=np.inf)
        columns.append(np.where(road, np.clip(gaps, -scale, scale) / scale, 0.0))
    return np.stack(columns, -1).astype(np.float32).reshape(road.shape[:-1] + (layout.n_cars * PER_CAR,))


def observation(layout: Layout, cars: Cars, features: bool) -> np.ndarray:
    """What a policy sees of ``cars``: the 720-number observation, followed by the per-car features
    if ``features``."""
    obs = observe(layout, cars)
    return augment(layout, obs) if features else obs


def augment(layout: Layout, obs: np.ndarray) -> np.ndarray:
    """The 720-number observation(s) followed by their per-car features, float32."""
    obs = np.asarray(obs, dtype=np.float32)
    return np.concatenate([obs, car_features(layout, decode(layout, obs))], -1)
