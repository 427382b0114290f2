"""learn.data.complete: the plan-free feasibility check agrees with the layered solver where it can."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest

from learn.data.complete import feasible, relaxation
from learn.mdp.initial import InitialState, sample_instance
from learn.mdp.layout import default_layout

LAYOUT = default_layout()


@pytest.mark.slow
def test_an_instance_the_layered_solver_solves_is_feasible():
    state, _ = sample_instance(LAYOUT, np.random.default_rng(0))  # solved in tests/test_solver_episodes.py
    assert feasible(state, 120.0, LAYOUT).result == "sat"


def test_an_instance_with_a_too_fast_follower_is_infeasible():
    present, position, speed = np.zeros(9, bool), np.zeros(9), np.zeros(9)
    present[[0, 1]] = True
    position[[0, 1]] = 10.0, 13.5  # car 2 stands 3.5 ahead of car 1 on P0
    speed[[0, 1]] = 1.0, 0.0  # car 1 gains 1 in the first step (time_step 1): 2.5 apart after it
    state = InitialState.coerce(LAYOUT, {"present": present, "position": position, "speed": speed})
    assert feasible(state, 60.0, LAYOUT).result == "unsat"


def test_seed_74_is_infeasible_as_the_layered_solver_says():
    # Cars 3 (P0, 44.7, speed 1) and 5 (P1, 47.9, speed 2/5) share n1_n3, car 5 3.2 ahead; the
    # first step drives the initial speeds (time_step 1): 45.7 and 48.3, 2.6 < e apart, whatever
    # the actions. The layered solver says infeasible too (learn.solver.solve_state: "refinement:
    # infeasible after 5 z3 checks", 0.5 s; 2026-12-15).
    state, scenario = sample_instance(LAYOUT, np.random.default_rng(74))
    assert [(c.id, c.start, c.speed) for c in scenario.cars if c.id in "35"] == [
        ("3", Fraction(447, 10), 1), ("5", Fraction(479, 10), Fraction(2, 5))]
    assert feasible(state, 60.0, LAYOUT).result == "unsat"


def test_a_shorter_horizon_than_one_car_needs_alone_is_infeasible():
    # Car 1 alone from rest at 0 to its goal 150.4264 (time_step 1, +1/2 per step, at most 9/4):
    # speeds 0, 1/2, 1, 3/2, 2 in its first 5 steps (5 driven), then 9/4: after n >= 5 steps at
    # most 5 + 9/4 (n - 5), which is 149 < 150.4264 at n = 69 and 151.25 at n = 70. So it needs
    # 70 steps: both the complete check and its step-only relaxation (the order-free lower bound)
    # say so.
    present, position, speed = np.zeros(9, bool), np.zeros(9), np.zeros(9)
    present[0] = True
    state = InitialState.coerce(LAYOUT, {"present": present, "position": position, "speed": speed})
    for check in (feasible, relaxation):
        assert check(state, 60.0, LAYOUT, horizon=69).result == "unsat"
        assert check(state, 60.0, LAYOUT, horizon=70).result == "sat"
