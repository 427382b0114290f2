"""Clearable standing states (learn.mdp.clearing, docs/shield.md) against drives simulated in the
env: a car drives step by step to its goal while the others stand, and the env's own continuous
rule (learn.mdp.dynamics.crosses, exact over each step) says whether it ever comes too close; an
order of the cars clears the state when every drive of it is clean. Nothing of clearing's section
arithmetic is used by the reference."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from learn.mdp.clearing import clearable, passes
from learn.mdp.dynamics import Cars, collides, crosses, move, on_road
from learn.mdp.layout import default_layout

LAYOUT = default_layout()
N = LAYOUT.n_cars
PACE = LAYOUT.max_speed
"""The speed of a simulated drive (any speed in (0, max_speed] sweeps the same positions)."""


def drive_breaks(cars: Cars, mover: np.ndarray) -> np.ndarray:
    """For each state of ``cars`` (K, n): car ``mover[k]`` drives at PACE to its goal, the others on
    the road stand; does the env's rule break at some instant (K,)?"""
    k = np.arange(len(mover))
    speed = np.zeros_like(cars.speed)
    speed[k, mover] = PACE
    state = Cars(cars.position.copy(), speed, cars.present, cars.finished.copy())
    broken = collides(LAYOUT, state)
    while on_road(state)[k, mover].any():
        broken |= crosses(LAYOUT, state)
        state = move(LAYOUT, state, np.zeros(N))  # action 0 keeps the speeds: PACE and 0
        broken |= collides(LAYOUT, state)
    return broken


def standing(rng, count: int, cars: int, near_nodes: bool = False) -> Cars:
    """Random standing states with ``cars`` cars on the road; ``near_nodes``: each car up to 4
    short of a node of its route (where deadlocks happen)."""
    present = np.zeros((count, N), bool)
    for row in present:
        row[rng.choice(N, cars, replace=False)] = True
    position = rng.uniform(0, 1, (count, N)) ** 0.5 * LAYOUT.goal * 0.97
    if near_nodes:
        for i in range(N):
            offsets = LAYOUT.section_offset[i]
            nodes = offsets[(offsets > 4) & (offsets < LAYOUT.goal[i])]
            position[:, i] = rng.choice(nodes, count) - rng.uniform(0, 4, count)
    return Cars(position, np.zeros((count, N)), present, np.zeros((count, N), bool))


def test_passes_is_the_env_rule_on_a_simulated_drive():
    rng = np.random.default_rng(11)
    cars = standing(rng, 400, 2)
    movers, standers = LAYOUT.ordered_pairs.mover, LAYOUT.ordered_pairs.stander
    computed = passes(LAYOUT, cars.position, cars.position)  # (K, D)
    pair = np.array([np.flatnonzero(row) for row in cars.present])  # the two cars of each state
    for first, second in ((0, 1), (1, 0)):
        i, j = pair[:, first], pair[:, second]
        d = np.array([np.flatnonzero((movers == a) & (standers == b))[0] for a, b in zip(i, j, strict=True)])
        reference = drive_breaks(cars, i)
        assert np.array_equal(computed[np.arange(len(d)), d], reference)
    assert 50 < computed[cars.present[:, movers] & cars.present[:, standers]].sum() < 750  # both verdicts occur


def clears_by_some_order(cars: Cars) -> bool:
    """Brute force: some order of the cars on the road in which each drive, the later cars
    standing and the earlier ones finished, is clean in the env (all orders side by side)."""
    orders = np.array(list(itertools.permutations(np.flatnonzero(on_road(cars)))))
    present = np.broadcast_to(cars.present, (len(orders), N)).copy()
    clean = np.ones(len(orders), bool)
    for turn in range(orders.shape[1]):
        state = Cars(*(np.broadcast_to(f, (len(orders), N)) for f in (cars.position, cars.speed)), present,
                     np.broadcast_to(cars.finished, (len(orders), N)))
        clean &= ~drive_breaks(state, orders[:, turn])
        present[np.arange(len(orders)), orders[:, turn]] = False  # finished: off the road
    return bool(clean.any())


@pytest.mark.slow
def test_clearable_is_some_order_of_clean_drives():
    rng = np.random.default_rng(12)
    parts = standing(rng, 40, 3), standing(rng, 80, 3, True), standing(rng, 80, 4, True)
    cars = Cars(*(np.concatenate(f) for f in zip(*parts, strict=True)))
    cars = Cars(*(f[~collides(LAYOUT, cars)] for f in cars))  # standing states the env accepts
    computed = clearable(LAYOUT, passes(LAYOUT, cars.position, cars.position), on_road(cars))
    reference = np.array([clears_by_some_order(Cars(*(f[k] for f in cars))) for k in range(len(cars.position))])
    assert np.array_equal(computed, reference)
    assert 10 < (~reference).sum() < len(reference) - 10  # deadlocks and clearable states both occur


def test_two_cars_short_of_a_merge_wait_for_each_other():
    """Cars 1 (path P0) and 4 (P1) stand 1.6 and 1.85 before node n1, where P0 and P1 merge: each
    drive would come within 1.6 or 1.85 < e = 3 of the other (rule 2): a deadlock. With car 4 3.5
    before the node, car 1 can go first."""
    present = np.zeros(N, bool)
    present[[0, 3]] = True
    for far, expected in ((30 - 1.85, False), (30 - 3.5, True)):
        position = np.zeros(N)
        position[[0, 3]] = 30 - 1.6, far
        cars = Cars(position, np.zeros(N), present, np.zeros(N, bool))
        assert not collides(LAYOUT, cars)
        assert bool(clearable(LAYOUT, passes(LAYOUT, position, position), on_road(cars))) is expected
