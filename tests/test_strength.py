"""The mechanisms that make the search strong (issue 11) against references that do not use them.

Every mechanism is cross-checked on random networks (``models()``: anything; ``resource_models()``:
jobs sharing machines, the structure the mechanisms look for): dfs and astar with everything on
must give the same status and optimal time as uniform-cost search with everything off.
"""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from random_models import models, resource_models

from swa.bounds import combined_bound, resource_bound
from swa.check import check
from swa.dominance import store_for
from swa.jobshop import jobshop_model, random_jobshop
from swa.reduction import Reduced
from swa.resources import resources
from swa.search import DIVE_WIDTHS, Counters, Limits, astar, dfs, dive_diverse, dive_widths
from swa.semantics import Semantics
from swa.trace import realize, replay

FAST = settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
ANY_MODEL = st.one_of(models(), resource_models())


def reference(model):
    """Uniform-cost search with no bound and no reduction on the pure-Python engine (no compiled
    core): the plain definition of the optimum."""
    return check(model, optimal=True, algorithm="astar", use_automatic_bound=False, reduce=False, compiled=False)


@pytest.mark.slow
@FAST
@given(ANY_MODEL)
def test_strong_search_agrees_with_the_plain_reference(model):
    plain = reference(model)
    for algorithm in ("dfs", "astar"):
        strong = check(model, optimal=True, algorithm=algorithm)
        assert (strong.status, strong.time) == (plain.status, plain.time), algorithm


def test_each_later_dive_is_one_diverse_beam_twice_as_wide_as_the_last():
    assert dive_widths(0) == DIVE_WIDTHS == (1, 2, 4, 8, 16, 32, 64)
    assert [dive_widths(stage) for stage in (1, 2, 3)] == [(128,), (256,), (512,)]
    assert not dive_diverse(0) and all(dive_diverse(stage) for stage in (1, 2, 3))


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(ANY_MODEL)
def test_the_anytime_dive_keeps_the_optimum(model):
    """dfs and astar that dive at once (``dive_after=0``) prove the reference's optimum, and the
    trace they return (the dive's or their own) replays to that time."""
    plain = reference(model)
    sem = Semantics(model)
    goal = sem.compile_goal(model.goal)
    for search in (dfs, astar):
        found = search(Reduced(sem, goal), goal, combined_bound(sem, goal), Limits(None, None, None), Counters(),
                       store=store_for(sem, goal, True), dive_after=0)
        assert found.complete, search.__name__
        if found.time is None:
            assert plain.status == "unreachable", search.__name__
        else:
            assert plain.status == "reached" and sem.fraction(found.time) == plain.time, search.__name__
            _, trace = realize(model, found.actions)
            replay(model, trace)
            assert trace[-1].time == plain.time if trace else plain.time == 0


def _state_of(sem: Semantics, step):
    locs = tuple(sem.location_index[i][step.locations[p.name]] for i, p in enumerate(sem.processes))
    vals = tuple(sem._cap(i, int(step.clocks[c] * sem.scale)) for i, c in enumerate(sem.clocks))
    return locs, vals, tuple(tuple(ch.symbols.index(s) for s in step.channels[ch.name]) for ch in sem.channels)


def _true_remaining(model, state, goal) -> int | None:
    """The exact least time from ``state`` to the goal, by uniform-cost search without bounds."""
    class From(Semantics):
        def initial(self):
            return state

    return astar(From(model), goal, lambda s: 0, Limits(None, None, None), Counters()).time


@pytest.mark.slow
@FAST
@given(resource_models())
def test_resource_bound_is_admissible_in_every_state_of_an_optimal_trace(model):
    sem = Semantics(model)
    goal = sem.compile_goal(model.goal)
    bound = resource_bound(sem, goal)
    result = reference(model)
    if bound is None or result.status != "reached":
        return
    for step in (result.initial, *result.trace):
        state = _state_of(sem, step)
        remaining = _true_remaining(model, state, goal)
        assert remaining is not None  # the rest of the optimal trace is a witness
        assert bound(state) <= remaining


def test_machines_of_a_job_shop_are_resources():
    sem = Semantics(jobshop_model(random_jobshop(3, 4, seed=2)))
    found = resources(sem)
    names = sorted(sem.processes[r.process].name for r in found)
    assert names == ["M1", "M2", "M3", "M4"]
    for r in found:
        assert {sem.processes[j].name for j, _ in r.holders} == {"J1", "J2", "J3"}
        for j, holding in r.holders:
            assert all(sem.location_names[j][loc].startswith("run") for loc in holding)


def test_a_stray_release_is_no_resource():
    """A job that can leave its operation without releasing the machine breaks mutual exclusion."""
    from dataclasses import replace

    from swa.model import Edge

    model = jobshop_model([[(0, 2)], [(0, 3)]], bounds=False)  # its declared bounds would not hold
    j1 = model.processes[0]
    leak = replace(j1, edges=j1.edges + (Edge("run0", "done"),))
    model = replace(model, processes=(leak, *model.processes[1:]))
    assert resources(Semantics(model)) == ()
    assert check(model, optimal=True).time == reference(model).time == 3


def test_forced_releases_are_fired_alone():
    """Two jobs finish at the same instant on two machines: the reduction fires one release
    first, alone (its invariant blocks time, its machine can only move with it)."""
    from swa.reduction import Reduced

    model = jobshop_model([[(0, 2)], [(1, 2)]])
    sem = Semantics(model)
    reduced = Reduced(sem, sem.compile_goal(model.goal))
    state = sem.initial()
    for _ in range(2):  # J1 and J2 take their machines at 0
        state = next(s for a, s, _ in sem.successors(state) if a is not None)
    state, delay = sem.apply(state, None)  # both operations end at 2
    assert delay == 2 * sem.scale
    full = [a for a, _, _ in sem.successors(state)]
    forced = [a for a, _, _ in reduced.successors(state)]
    assert len(full) == 2 and len(forced) == 1 and forced[0] in full
    assert check(model, optimal=True).time == reference(model).time == 2
