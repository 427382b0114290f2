"""The compiled core (swa._core) against the pure-Python engine it accelerates (issue 22).

``check(..., compiled=False)`` runs the reference engine alone; with the core on, every answer,
trace and state count must be the same, on random networks of every family and on models whose
constants leave int64 (where the core declines and the exact Python path runs).
"""

from __future__ import annotations

from fractions import Fraction

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from random_models import jobshop_model, left_shift_models, models, resource_models

from swa import _core
from swa.bounds import resource_bound
from swa.check import check
from swa.semantics import Semantics


def _same(model, **options) -> None:
    """The compiled and the pure-Python engine agree on everything a user or a bench sees."""
    for algorithm in ("bfs", "dfs", "astar"):
        optimal = algorithm != "bfs"
        a = check(model, optimal=optimal, algorithm=algorithm, compiled=True, **options)
        b = check(model, optimal=optimal, algorithm=algorithm, compiled=False, **options)
        assert (a.status, a.time, a.optimal) == (b.status, b.time, b.optimal), algorithm
        assert (a.stats.states_explored, a.stats.states_stored) == (b.stats.states_explored, b.stats.states_stored)
        assert a.trace == b.trace, algorithm


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.one_of(models(), resource_models(), left_shift_models()))
def test_compiled_and_pure_python_engines_agree_on_random_networks(model):
    _same(model)


def test_a_job_shop_with_constants_past_int64_takes_the_exact_path():
    """Durations of the order of 2**70: the core's plans decline (OverflowError) and the Python
    path answers, exactly; the same shop with small durations runs on the core."""
    k = 2**70
    small = check(_shop(1), optimal=True)
    huge = _shop(k)
    values = []
    for compiled in (True, False):
        sem = Semantics(huge, compiled=compiled)
        values.append(resource_bound(sem, sem.compile_goal(huge.goal))(sem.initial()))
    assert values[0] == values[1] > 2**63
    assert check(huge, optimal=True).time == small.time * k
    _same(huge)


def _shop(k: int):
    return jobshop_model([[(0, 2 * k), (1, 3 * k)], [(1, 2 * k), (0, k)]])


def test_a_sum_past_int64_in_a_plan_falls_back_to_python():
    """Each constant fits in int64, their sum does not: ``value`` answers None, never a wrapped sum."""
    half = 2**62
    plan = _core.ResourcePlan(((),), (((0, True, half, 0, half), (0, False, half, 0, 0)),))
    assert plan.value(()) is None
    assert _core.ResourcePlan(((),), (((0, True, 3, 0, 4),),)).value(()) == 7


def test_a_clock_value_past_int64_falls_back_to_python():
    plan = _core.ResourcePlan((((0, 5),),), (((0, True, 1, 0, 0),),))
    assert plan.value((2,)) == 4
    assert plan.value((-(2**63) - 1,)) is None
    assert plan.value((Fraction(1),)) is None
