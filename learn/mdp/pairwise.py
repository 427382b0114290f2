"""The inputs of the per-car network with shared weights (issue 24, point 4; docs/dagger.md).

The paper's actor reads all cars in one vector and must learn each car's role in its own slots.
The per-car network (``learn.algo.pairwise``) decides each car from that car's own numbers and,
pooled over the other cars, the numbers of each pair: one set of weights for every car, whatever
their number. Its inputs are a function of the state (:func:`pairwise_inputs`); a policy reads
them from the 720-number observation (:func:`from_observation`, via ``learn.mdp.features.decode``,
positions up to float32 rounding), so it runs wherever an observation policy runs.

Per car i, :data:`OWN` numbers (all 0 off the road): on the road (1), distance left to its goal /
the layout's longest goal distance, speed / max speed, distance driven / its goal distance.

Per ordered pair (i, j), j != i, :data:`PAIR` numbers (all 0 unless both are on the road):

    0  the pair is related (some gap below is finite: a rule of section 2 relates their sections)
    1  j's speed / max speed
    2  j's distance left to its goal / the longest goal distance
    3  i comes before j in the car order (1 or 0): the shield's candidates brake cars in that order,
       so where the two are alike its decision, and a label, tells them apart by it alone
    4  their gap now (``learn.mdp.dynamics.pair_gaps``), clip(g, -c, c) / c, c = GAP_SCALE x security distance
    5  the same with 4 c (a coarser view)
    6  for i at full throttle (+1) and j at +1 this step: their gap after the step, then
    7  the smallest gap at the ends of the steps of the braking continuation after it (both brake,
       -1, for ``brake_horizon`` steps: they stand), each scaled as 4
    8-13  the same for i braking (-1) and j at +1, i at +1 and j braking, both braking (:data:`COMBOS`)
    14-15 their gap after 2 and 3 steps both at full throttle (:data:`FULL`)
    16  i waits for j: i's drive from where it is to its goal breaks a rule with j standing where
        it is (``learn.mdp.clearing.passes``: the shield's liveness relation), 1 or 0
    17  j waits for i, the same
    18-19 the same two where the braking continuation of both ends (where they would stand)

So the network sees directly what each of the two can do to the other: 7 is the pair's part of the
shield's question (is the state after this step recoverable?), and which of them must yield is the
order of 9 and 11. A pair is related where one of the gaps is finite or one waits for the other, so
the network also sees the cars its route will meet further on.
"""

from __future__ import annotations

import numpy as np

from learn.mdp.clearing import passes
from learn.mdp.dynamics import Cars, move, on_road, pair_gaps
from learn.mdp.features import GAP_SCALE, _per_layout, _piece_offset, decode
from learn.mdp.layout import Layout
from learn.mdp.shield_reference import brake_horizon

OWN = 4
COMBOS = ((1.0, 1.0), (-1.0, 1.0), (1.0, -1.0), (-1.0, -1.0))
"""(action of i, action of j) of this step, before the braking continuation."""
FULL = (2, 3)
"""Steps ahead of the gaps at full throttle."""
PAIR = 6 + 2 * len(COMBOS) + len(FULL) + 4


def _scaled(gap: np.ndarray, scale: float) -> np.ndarray:
    return np.clip(gap, -scale, scale) / scale


def _continuations(layout: Layout, cars: Cars) -> list[Cars]:
    """The states of :func:`_row`'s order: now; after this step at +1, then each braking step; the
    same after this step at -1; after the steps of :data:`FULL` at full throttle."""
    def constant(state: Cars, value: float) -> Cars:
        return move(layout, state, np.full(np.shape(state.position), value))

    rows = [cars]
    for first in (1.0, -1.0):
        rows.append(constant(cars, first))
        for _ in range(brake_horizon(layout)):
            rows.append(constant(rows[-1], -1.0))
    full = rows[1]
    for k in range(2, max(FULL) + 1):
        full = constant(full, 1.0)
        if k in FULL:
            rows.append(full)
    return rows


def _row(layout: Layout, action: float, k: int) -> int:
    """Where :func:`_continuations` keeps the state k >= 1 steps after this step's ``action``."""
    return k if action > 0 else brake_horizon(layout) + 1 + k


def _gap_rows(layout: Layout) -> tuple[list[int], list[int]]:
    """The continuation of the first (i < j) and of the second car of each pair for every gap:
    now; per combination, the steps 1 .. horizon + 1 seen from the first car (its action first);
    the same seen from the second; the steps of :data:`FULL`."""
    steps = range(1, brake_horizon(layout) + 2)
    first = [0] + [_row(layout, x, k) for x, _ in COMBOS for k in steps] + [
        _row(layout, y, k) for _, y in COMBOS for k in steps]
    second = [0] + [_row(layout, y, k) for _, y in COMBOS for k in steps] + [
        _row(layout, x, k) for x, _ in COMBOS for k in steps]
    full = [2 * brake_horizon(layout) + 3 + m for m in range(len(FULL))]
    return first + full, second + full


def pairwise_inputs(layout: Layout, cars: Cars) -> tuple[np.ndarray, np.ndarray]:
    """(own (..., n, OWN), pair (..., n, n, PAIR)) float32 of the module docstring."""
    n, scale, longest = layout.n_cars, GAP_SCALE * layout.security_distance, layout.goal.max()
    road = on_road(cars)
    own = np.stack([road, np.where(road, (layout.goal - cars.position) / longest, 0.0),
                    np.where(road, cars.speed / layout.max_speed, 0.0),
                    np.where(road, cars.position / layout.goal, 0.0)], -1)
    futures = Cars(*(np.stack(f) for f in zip(*_continuations(layout, cars), strict=True)))
    first, second = _gap_rows(layout)
    gaps = pair_gaps(layout, Cars(*(f[first] for f in futures)), Cars(*(f[second] for f in futures)))
    gaps = np.moveaxis(gaps, 0, -1)  # (..., pairs, gaps)
    # passes (..., D) for the ordered pairs (a, b) then (b, a), now and where both stand after braking
    end = Cars(*(f[_row(layout, -1.0, brake_horizon(layout) + 1)] for f in futures))
    mover, stander = layout.ordered_pairs.mover, layout.ordered_pairs.stander
    still = on_road(end)[..., mover] & on_road(end)[..., stander]  # both stand on the road (not finished)
    waits = np.stack([passes(layout, cars.position, cars.position),
                      passes(layout, end.position, end.position) & still], -1)
    count = len(layout.pairs[0])
    related = np.isfinite(gaps).any(-1) | waits[..., :count, :].any(-1) | waits[..., count:, :].any(-1)
    h, c = brake_horizon(layout) + 1, len(COMBOS)
    now, full = gaps[..., :1], gaps[..., 1 + 2 * c * h:]
    a, b = layout.pairs
    pair = np.zeros(road.shape[:-1] + (n, n, PAIR))
    for side, (one, other) in enumerate(((a, b), (b, a))):
        mine = waits[..., side * count:(side + 1) * count, :]  # one waits for other
        theirs = waits[..., (1 - side) * count:(2 - side) * count, :]
        looks = gaps[..., 1 + side * c * h: 1 + (side + 1) * c * h].reshape(gaps.shape[:-1] + (c, h))
        ahead = np.stack([looks[..., 0], looks.min(-1)], -1).reshape(gaps.shape[:-1] + (2 * c,))
        both = road[..., one] & road[..., other]
        columns = np.concatenate([np.stack([related & both, cars.speed[..., other] / layout.max_speed,
                                            (layout.goal[other] - cars.position[..., other]) / longest,
                                            np.broadcast_to(one < other, both.shape)], -1),
                                  _scaled(now, scale), _scaled(now, 4 * scale), _scaled(ahead, scale),
                                  _scaled(full, scale), mine[..., :1], theirs[..., :1], mine[..., 1:],
                                  theirs[..., 1:]], -1)
        pair[..., one, other, :] = np.where(both[..., None], columns, 0.0)
    return own.astype(np.float32), pair.astype(np.float32)


def from_observation(layout: Layout, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`pairwise_inputs` of the state a 720-number observation shows (``decode``; the numbers
    after the first 720, such as the features, are not read). Computed by the compiled core
    (``learn.mdp._pairwise_core``: the same numbers bit for bit) where it is built."""
    obs = np.asarray(obs, np.float32)
    core = _compiled_core(layout)
    if core is None:
        return pairwise_inputs(layout, decode(layout, obs))
    flat = np.ascontiguousarray(obs.reshape(-1, obs.shape[-1]))
    if flat.shape[-1] < layout.obs_size:
        raise ValueError(f"an observation has {flat.shape[-1]} numbers, expected at least {layout.obs_size}")
    n = layout.n_cars
    own, pair = np.empty((len(flat), n * OWN), np.float32), np.empty((len(flat), n * n * PAIR), np.float32)
    core.inputs(flat, own, pair)
    return own.reshape(obs.shape[:-1] + (n, OWN)), pair.reshape(obs.shape[:-1] + (n, n, PAIR))


@_per_layout
def _compiled_core(layout: Layout):
    """The compiled inputs of ``layout`` (cached per layout), or None where they are not built."""
    try:
        from learn.mdp._pairwise_core import Core
    except ImportError:
        return None
    return Core(layout, _piece_offset(layout), GAP_SCALE * layout.security_distance, brake_horizon(layout),
                np.asarray(COMBOS, float), np.asarray(FULL, np.int64), OWN, PAIR)
