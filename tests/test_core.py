"""The compiled core (swa._core) against the pure-Python engine it accelerates (issue 22).

``check(..., compiled=False)`` runs the reference engine alone; with the core on, every answer,
trace and state count must be the same, on random networks of every family and on models whose
constants leave int64 (where the core declines and the exact Python path runs).
"""

from __future__ import annotations

import itertools
from fractions import Fraction
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from random_models import declared_models, left_shift_models, models, resource_models

from swa import _core, _search, jobshop, search
from swa.bounds import combined_bound, declared_bound, resource_bound
from swa.check import check
from swa.dominance import TimeStore, store_for
from swa.parser import load
from swa.reduction import Reduced
from swa.semantics import Semantics
from traffic.compile import compile_scenario
from traffic.scenario_yaml import load as load_scenario

ROOT = Path(__file__).resolve().parent.parent


def _same(model, **options) -> None:
    """The compiled and the pure-Python engine agree on everything a user or a bench sees."""
    for algorithm in ("bfs", "dfs", "astar"):
        optimal = algorithm != "bfs"
        a = check(model, optimal=optimal, algorithm=algorithm, compiled=True, **options)
        b = check(model, optimal=optimal, algorithm=algorithm, compiled=False, **options)
        assert (a.status, a.time, a.optimal) == (b.status, b.time, b.optimal), algorithm
        assert (a.stats.states_explored, a.stats.states_stored) == (b.stats.states_explored, b.stats.states_stored)
        assert a.trace == b.trace, algorithm


def _declared_bounds_agree(model, limit: int) -> int:
    """The compiled declared bound (swa._core.DeclaredBound) equals the Python one on every state of
    a depth-first walk of the reachable states, up to ``limit`` of them; returns how many."""
    sem = Semantics(model)
    fast, pure = declared_bound(sem), declared_bound(Semantics(model, compiled=False))
    assert isinstance(fast, _core.DeclaredBound) and not isinstance(pure, _core.DeclaredBound)
    seen, frontier = {sem.initial()}, [sem.initial()]
    while frontier and len(seen) < limit:
        state = frontier.pop()
        assert fast(state) == pure(state), state
        for _, nxt, _ in sem.successors(state):
            if nxt not in seen:
                seen.add(nxt)
                frontier.append(nxt)
    return len(seen)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.one_of(models(), resource_models(), left_shift_models(), declared_models(models())))
def test_compiled_and_pure_python_engines_agree_on_random_networks(model):
    _same(model)
    if model.remaining:
        _declared_bounds_agree(model, 300)


TRAFFIC = sorted(str(p.relative_to(ROOT)) for p in (ROOT / "models" / "traffic").glob("*.yaml"))


@pytest.mark.parametrize("path", TRAFFIC)
def test_compiled_declared_bounds_equal_the_python_ones_on_the_traffic_models(path):
    """traffic.compile's many conditional declarations (issue 10's wait bounds), on up to 2,000
    reachable states of each shipped scenario."""
    model = compile_scenario(load_scenario(ROOT / path))
    assert _declared_bounds_agree(model, 2000) > 30


def test_declared_bounds_past_int64_take_the_exact_path():
    """Three jobs of one operation of 2**62 - 1 on one machine: the declared machine load (3 of them)
    leaves int64 and the compiled declared bound answers with the Python one, as for a clock value
    past int64; durations of 2**62 (the core's limit) keep the Python bound alone. The same values."""
    for k, in_c in ((2**62 - 1, True), (2**62, False)):
        model = jobshop.jobshop_model([[(0, k)]] * 3)
        fast, pure = Semantics(model), Semantics(model, compiled=False)
        bound, reference = declared_bound(fast), declared_bound(pure)
        assert isinstance(bound, _core.DeclaredBound) == in_c
        locs, vals, chans = fast.initial()
        for state in (fast.initial(), (locs, (2**63,) * len(vals), chans)):
            assert bound(state) == reference(state)
        assert bound(fast.initial()) == 3 * k > 2**63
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
    for model, compiled_bound in ((huge, False), (_shop(1), True)):
        sem = Semantics(model)
        goal = sem.compile_goal(model.goal)
        bound = combined_bound(sem, goal)
        assert isinstance(bound, _core.Bound) == compiled_bound
        assert bound(sem.initial()) == combined_bound(Semantics(model, compiled=False), goal)(sem.initial())
    assert check(huge, optimal=True).time == small.time * k
    _same(huge)


def _shop(k: int):
    """A 2 x 2 job shop (:mod:`swa.jobshop`: in the left-shift class) with durations times ``k``."""
    return jobshop.jobshop_model([[(0, 2 * k), (1, 3 * k)], [(1, 2 * k), (0, k)]], bounds=False)


def test_a_sum_past_int64_in_a_plan_falls_back_to_python():
    """Each constant fits in int64, their sum does not: ``value`` answers None, never a wrapped sum."""
    half = 2**62
    plan = _core.ResourcePlan(((),), (((0, True, half, 0, half, False, 0), (0, False, half, 0, 0, False, 0)),))
    assert plan.value(()) is None
    assert _core.ResourcePlan(((),), (((0, True, 3, 0, 4, False, 0),),)).value(()) == 7


def test_a_clock_value_past_int64_falls_back_to_python():
    plan = _core.ResourcePlan((((0, 5),),), (((0, True, 1, 0, 0, False, 0),),))
    assert plan.value((2,)) == 4
    assert plan.value((-(2**63) - 1,)) is None
    assert plan.value((Fraction(1),)) is None


def test_times_past_int64_in_a_compiled_store_rerun_on_the_exact_engine():
    """Durations of 2**61 fit the packed keys, but a job of five of them ends past 2**63: the
    compiled clock store raises WordOverflow and :func:`swa.check.check` answers with the exact
    engine."""
    k = 2**61
    long = jobshop.jobshop_model([[(0, k), (1, k), (0, k), (1, k), (0, k)], [(1, k)]], bounds=False)
    sem = Semantics(long)
    store = store_for(sem, sem.compile_goal(long.goal))
    assert store.relation == "clock" and isinstance(store, _core.ClockStore)
    with pytest.raises(_core.WordOverflow):
        store.add(sem.initial(), 2**63)
    assert check(long, optimal=True).time == 5 * k
    _same(long)


def test_compiled_stores_decide_as_the_python_stores():
    """The packed-key stores against :mod:`swa.dominance`'s, used as the searches use them (a state
    is added when not covered), on every state of a small job shop."""
    model = jobshop.jobshop_model([[(0, 2), (1, 3)], [(1, 2), (0, 1)], [(0, 1), (1, 1)]], bounds=False)
    sem = Semantics(model)
    goal = sem.compile_goal(model.goal)
    packer = _core.packer_for(sem)
    for pure, fast in ((store_for(Semantics(model, compiled=False), goal), store_for(sem, goal)),
                       (TimeStore(), _core.TimeStore(packer))):
        assert type(fast).__name__ == type(pure).__name__ and type(fast) is not type(pure)
        frontier = [(sem.initial(), 0)]
        for store in (pure, fast):
            store.add(sem.initial(), 0)
        while frontier:
            state, t = frontier.pop()
            for action, nxt, d in sem.successors(state):
                discrete = action is not None
                covered = pure.covers(nxt, t + d, discrete)
                assert fast.covers(nxt, t + d, discrete) == covered
                if not covered:
                    for store in (pure, fast):
                        store.add(nxt, t + d, discrete)
                    frontier.append((nxt, t + d))
                assert fast.current(nxt, t + d) == pure.current(nxt, t + d)
                assert packer.unpack(packer.pack(nxt)) == nxt  # A*'s frontier is kept packed
                assert len(fast) == len(pure)
        assert len(pure) > 20


SHIPPED = sorted(str(p.relative_to(ROOT)) for p in [*(ROOT / "models").rglob("*.swa"),
                                                     *(ROOT / "tests" / "regression").glob("*.swa")]
                 if p.name != "ft06.swa")
"""The shipped models (ft06 left out: a second per engine) and the regression models (constants of 19
to 50 digits, denominators around 2**62: either side of the core's int64 boundary)."""


@pytest.mark.parametrize("path", SHIPPED)
def test_compiled_and_pure_python_engines_agree_on_shipped_models(path):
    _same(load(ROOT / path))


def test_compiled_bounds_equal_the_python_bounds_in_every_state():
    """The resource bound's plans built in C, and the combined bound, against the Python ones on
    every reachable state of a 3 x 3 job shop."""
    model = jobshop.jobshop_model(jobshop.random_jobshop(3, 3, 1), bounds=False)
    fast, pure = Semantics(model), Semantics(model, compiled=False)
    goal = fast.compile_goal(model.goal)
    pairs = [(resource_bound(fast, goal), resource_bound(pure, goal)),
             (combined_bound(fast, goal), combined_bound(pure, goal))]
    assert isinstance(pairs[0][0], _core.ResourceBound) and isinstance(pairs[1][0], _core.Bound)
    seen, frontier = {fast.initial()}, [fast.initial()]
    while frontier:
        state = frontier.pop()
        for compiled_bound, python_bound in pairs:
            assert compiled_bound(state) == python_bound(state)
        for _, nxt, _ in fast.successors(state):
            if nxt not in seen:
                seen.add(nxt)
                frontier.append(nxt)
    assert len(seen) > 500


def _readings(step: float):
    """A clock that moves ``step`` seconds at every reading: both engines' limits and progress
    reports then fall on the same ticks, whatever the machine's speed."""
    count = itertools.count()
    return lambda: next(count) * step


SHOP = jobshop.jobshop_model(jobshop.random_jobshop(5, 5, seed=0), bounds=False)
"""A 5 x 5 random job shop: 2,000 to 6,000 states explored, cut short by the limits below."""


@pytest.mark.parametrize("algorithm", ["dfs", "astar"])
@pytest.mark.parametrize("limit", [{"max_states": 300}, {"timeout": 2.0}])
def test_compiled_loops_stop_at_the_limits_of_the_python_loops(algorithm, limit):
    """swa._search's Ticker reads the limits as Limits.tick does: the same stop, the same counts,
    the same progress reports (counts and seconds) and the same best schedule so far."""
    outcomes = []
    for compiled in (True, False):
        reports: list[tuple] = []

        def report(stats, reports=reports) -> None:
            reports.append((stats.states_explored, stats.states_stored, stats.seconds))

        result = check(SHOP, optimal=True, algorithm=algorithm, compiled=compiled, clock=_readings(0.05),
                       progress=report, **limit)
        outcomes.append((result.status, result.limit, result.time, result.stats.states_explored,
                         result.stats.states_stored, result.stats.seconds, result.trace, reports))
    assert outcomes[0] == outcomes[1]
    assert outcomes[0][1] == next(iter(limit)).replace("_", "-") and outcomes[0][-1]


@pytest.mark.parametrize("algorithm", ["dfs", "astar"])
def test_compiled_loops_dive_as_the_python_loops(algorithm):
    """The anytime dive after 40 explored states, run by both loops on their own engine's pieces:
    the same best goal, the same actions, the same counts (the dive's expansions included)."""
    found = []
    for compiled, loops in ((True, _search), (False, search)):
        sem = Semantics(SHOP, compiled=compiled)
        goal = sem.compile_goal(SHOP.goal)
        store = store_for(sem, goal)
        assert _search.runs(store) == compiled
        counters = search.Counters()
        run = getattr(loops, algorithm)
        outcome = run(Reduced(sem, goal), goal, combined_bound(sem, goal), search.Limits(None, 800, None),
                      counters, store=store, dive_after=40)
        found.append((outcome, counters.explored, counters.stored))
    assert found[0] == found[1]
    assert found[0][0].time is not None and found[0][1] > 40


def test_compiled_loops_run_the_diverse_dives_as_the_python_loops():
    """dfs with no bound on a 4 x 3 job shop, diving at once, runs a second dive (width 128, one
    state per location vector at each depth, :func:`swa.search.dive_diverse`; it drops 826
    candidates here) before it ends: both loops give the same optimum, actions and counts."""
    shop = jobshop.jobshop_model(jobshop.random_jobshop(4, 3, seed=0), bounds=False)
    found = []
    for compiled, loops in ((True, _search), (False, search)):
        sem = Semantics(shop, compiled=compiled)
        goal = sem.compile_goal(shop.goal)
        counters = search.Counters()
        outcome = loops.dfs(Reduced(sem, goal), goal, lambda state: 0, search.Limits(None, None, None), counters,
                            store=store_for(sem, goal), dive_after=0)
        found.append((outcome, counters.explored, counters.stored))
    assert found[0] == found[1]
    assert found[0][0].complete and found[0][0].time == check(shop, optimal=True).time == 29
    assert found[0][1] > 2 * found[0][2]  # the dives' expansions: more than twice the states stored


def test_a_python_bound_runs_in_the_compiled_loops_and_a_float_one_on_the_python_engine():
    """``check(bound=...)`` (traffic's own bound): a callable on the state tuple, called by the
    compiled loops; one that answers a float (no int64) sends the search to the exact engine."""
    calls = []

    def zero(state) -> int:
        calls.append(type(state))
        return 0

    shop = jobshop.jobshop_model(jobshop.random_jobshop(4, 4, seed=1), bounds=False)
    reference = check(shop, optimal=True, compiled=False)
    for bound in (zero, lambda state: 0.0):
        for algorithm in ("dfs", "astar"):
            result = check(shop, optimal=True, algorithm=algorithm, bound=bound)
            assert (result.time, result.optimal) == (reference.time, True)
    assert calls and set(calls) == {tuple}


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.one_of(models(), resource_models(), left_shift_models()))
def test_the_compiled_reduction_has_the_successors_of_the_python_one(model):
    """swa._search.Reduction against Reduced.successors on up to 300 reachable states."""
    sem = Semantics(model)
    goal = sem.compile_goal(model.goal)
    reduced = Reduced(sem, goal)
    compiled = _search.Reduction(reduced)
    seen, frontier = {sem.initial()}, [sem.initial()]
    while frontier and len(seen) < 300:
        state = frontier.pop()
        steps = list(reduced.successors(state))
        assert compiled(state) == steps
        for _, nxt, _ in steps:
            if nxt not in seen:
                seen.add(nxt)
                frontier.append(nxt)


@pytest.mark.parametrize("options", [{"reduce": False}, {"use_automatic_bound": False}, {"clock_dominance": False}])
def test_compiled_loops_agree_without_the_reduction_the_bounds_or_the_clock_dominance(options):
    """The plain reference searches tests/test_strength.py compares against, on both engines."""
    _same(jobshop.jobshop_model(jobshop.random_jobshop(3, 3, seed=1), bounds=False), **options)
