"""learn.data.complete: the plan-free feasibility check agrees with the layered solver where it can."""

from __future__ import annotations

import numpy as np

from learn.data.complete import feasible, relaxation
from learn.mdp.initial import InitialState, sample_instance
from learn.mdp.layout import default_layout

LAYOUT = default_layout()


def test_an_instance_the_layered_solver_solves_is_feasible():
    state, _ = sample_instance(LAYOUT, np.random.default_rng(0))  # solved in tests/test_solver_episodes.py
    assert feasible(state, 120.0, LAYOUT).result == "sat"


def test_an_instance_with_a_too_fast_follower_is_infeasible():
    present, position, speed = np.zeros(9, bool), np.zeros(9), np.zeros(9)
    present[[0, 1]] = True
    position[[0, 1]] = 10.0, 13.5  # car 2 stands 3.5 ahead of car 1 on P0
    speed[[0, 1]] = 1.0, 0.0  # car 1 gains 3 in the first step: 0.5 apart after it
    state = InitialState.coerce(LAYOUT, {"present": present, "position": position, "speed": speed})
    assert feasible(state, 60.0, LAYOUT).result == "unsat"


def test_seed_11_is_infeasible_as_the_layered_solver_says():
    state, _ = sample_instance(LAYOUT, np.random.default_rng(11))
    assert feasible(state, 120.0, LAYOUT).result == "unsat"


def test_a_shorter_horizon_than_one_car_needs_alone_is_infeasible():
    # Car 1 alone from rest at 0 to its goal 150.4264 needs 27 steps (tests/test_refine.py): both
    # the complete check and its step-only relaxation (the order-free lower bound) say so.
    present, position, speed = np.zeros(9, bool), np.zeros(9), np.zeros(9)
    present[0] = True
    state = InitialState.coerce(LAYOUT, {"present": present, "position": position, "speed": speed})
    for check in (feasible, relaxation):
        assert check(state, 60.0, LAYOUT, horizon=26).result == "unsat"
        assert check(state, 60.0, LAYOUT, horizon=27).result == "sat"
