"""Clock dominance (swa.dominance): the left-shift class, its relation, and what goes wrong
without each of its conditions. Cross-checked on random networks of the class against the plain
reference (uniform cost, no bound, no reduction, time dominance only)."""

from __future__ import annotations

from fractions import Fraction

import pytest
from hypothesis import HealthCheck, given, settings
from random_models import left_shift_models

from swa.check import check
from swa.dominance import ClockStore, TimeStore, left_shift_class
from swa.jobshop import FT06, jobshop_model, random_jobshop
from swa.model import Atom, Edge, GoalAtom, Location, Model, Process, Reset, Sync
from swa.search import Counters, Limits, astar, dfs
from swa.semantics import Semantics

FAST = settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def reference(model):
    """Uniform cost, no bound, no reduction, time dominance, on the pure-Python engine."""
    return check(model, optimal=True, algorithm="astar", use_automatic_bound=False, reduce=False,
                 clock_dominance=False, compiled=False)


def member(model) -> tuple[bool, str]:
    sem = Semantics(model)
    found = left_shift_class(sem, sem.compile_goal(model.goal))
    return found.member, found.reason


@pytest.mark.slow
@FAST
@given(left_shift_models())
def test_clock_dominance_keeps_the_optimum_of_random_networks_of_the_class(model):
    assert member(model)[0]
    plain = reference(model)
    for algorithm in ("dfs", "astar"):
        for strong in (True, False):
            result = check(model, optimal=True, algorithm=algorithm, use_automatic_bound=strong, reduce=strong)
            assert result.stats.dominance == "clock"
            assert (result.status, result.time) == (plain.status, plain.time), (algorithm, strong)


@pytest.mark.slow
def test_job_shops_are_in_the_class_and_dominance_prunes_them():
    """Dominance prunes where the automatic bounds leave states to prune: ft06 by astar with its declared
    bounds only (with the resource bound's busy machines it explores about as many states either way),
    a 5 x 5 by dfs with every bound."""
    for jobs, algorithm, automatic, factor in ((FT06, "astar", False, 1.5), (random_jobshop(5, 5, 1), "dfs", True, 2)):
        model = jobshop_model(jobs, bounds=not automatic)
        assert member(model) == (True, "left-shift class")
        strong = check(model, optimal=True, algorithm=algorithm, use_automatic_bound=automatic)
        weak = check(model, optimal=True, algorithm=algorithm, clock_dominance=False, use_automatic_bound=automatic)
        assert strong.time == weak.time and strong.stats.dominance == "clock" and weak.stats.dominance == "time"
        assert strong.stats.states_explored * factor < weak.stats.states_explored
    assert check(jobshop_model(FT06, bounds=False), optimal=True, algorithm="dfs").time == 55


def _job(name: str, d: int, sync: Sync | None = None, reset_first: bool = True) -> Process:
    """``idle -> run (x <= d) -> done``: a timed location between two passive ones."""
    x = f"{name}.x"
    return Process(name, clocks=(x,), locations=(
        Location("idle", initial=True, stopped=(x,)), Location("run", invariant=(Atom(x, "<=", Fraction(d)),)),
        Location("done", stopped=(x,))), edges=(
        Edge("idle", "run", resets=(Reset(x, Fraction(0)),) if reset_first else ()),
        Edge("run", "done", guard=(Atom(x, ">=", Fraction(d)),), sync=sync)))


def _forced(model, algorithm=dfs):
    """The search with the clock relation imposed, whatever the class check says."""
    sem = Semantics(model)
    goal = sem.compile_goal(model.goal)
    used = frozenset(range(len(sem.clocks)))
    return algorithm(sem, goal, lambda s: 0, Limits(None, None, None), Counters(), store=ClockStore(sem, used))


def test_a_handshake_at_the_end_of_a_timed_location_needs_a_lease():
    """P ends its 3-unit activity with ``a!``; Q receives ``a`` only after R's ``b!`` at 4, so P must
    start at 1 (T's event point), not at 0. The relation calls the start at 0 better; condition 4
    (such a handshake only as a lease release) keeps this network out of the class."""
    p = _job("P", 3, Sync("a", True))
    r = Process("R", clocks=("R.y",), locations=(
        Location("wait", initial=True, invariant=(Atom("R.y", "<=", Fraction(4)),)),
        Location("sent", stopped=("R.y",))),
        edges=(Edge("wait", "sent", guard=(Atom("R.y", ">=", Fraction(4)),), sync=Sync("b", True)),))
    t = Process("T", clocks=("T.z",), locations=(
        Location("run", initial=True, invariant=(Atom("T.z", "<=", Fraction(1)),)), Location("done", stopped=("T.z",))),
        edges=(Edge("run", "done", guard=(Atom("T.z", ">=", Fraction(1)),)),))
    q = Process("Q", locations=(Location("q0", initial=True), Location("q1"), Location("q2")),
                edges=(Edge("q0", "q1", sync=Sync("b", False)), Edge("q1", "q2", sync=Sync("a", False))))
    model = Model("lease", events=("a", "b"), processes=(p, r, t, q), goal=(GoalAtom("P", "done"),))
    assert member(model) == (False, "P.run: a handshake out of it that is no lease release")
    assert reference(model).time == 4
    assert check(model, optimal=True).time == 4
    assert _forced(model).time == 7  # the imposed relation prunes the start at 1: a wrong optimum


def test_a_goal_on_a_timed_location_is_outside_the_class():
    """Goal ``P.run && Q.done``: Q is done at 2; P must still run then, so it cannot start too early
    (condition 5)."""
    p = _job("P", 1)
    q = _job("Q", 2)
    # P may start only after a first wait of 1/2 in a timed location (so starts differ by path)
    model = Model("goal", processes=(p, q), goal=(GoalAtom("P", "run"), GoalAtom("Q", "done")))
    found, reason = member(model)
    assert not found and reason == "P.run: a goal atom names a timed location"
    assert check(model, optimal=True).time == reference(model).time == 2


def test_a_delay_successor_is_never_dominated_by_its_predecessor():
    """The relation holds between a state and its own delay successor (same starts, later time);
    the stores apply it to discrete successors only, else a lone job would never finish."""
    model = Model("lone", processes=(_job("P", 3),), goal=(GoalAtom("P", "done"),))
    assert member(model)[0]
    sem = Semantics(model)
    store = ClockStore(sem, frozenset({0}))
    running, _ = sem.apply(sem.initial(), ((0, 0),))
    later, delay = sem.apply(running, None)
    store.add(running, 0)
    assert store.covers(later, delay, discrete=True) and not store.covers(later, delay, discrete=False)
    assert check(model, optimal=True, algorithm="dfs").time == 3


def test_time_store_is_plain_time_dominance():
    store = TimeStore()
    state = ((0,), (0,), ())
    store.add(state, 5)
    assert store.covers(state, 5) and store.covers(state, 6) and not store.covers(state, 4)
    assert store.current(state, 5) and len(store) == 1


def test_clock_store_keeps_the_pareto_front():
    model = Model("two", processes=(_job("P", 3), _job("Q", 3)), goal=(GoalAtom("P", "done"),))
    sem = Semantics(model)
    store = ClockStore(sem, frozenset({0, 1}))
    locs, chans = (1, 1), ()
    a, b, c, d = ((locs, v, chans) for v in ((2, 1), (1, 2), (2, 2), (1, 1)))
    store.add(a, 5)  # starts (3, 4)
    store.add(b, 5)  # starts (4, 3): neither dominates the other
    assert len(store) == 2
    assert store.covers(d, 5) and not store.covers(d, 4)  # (4, 4) at 5 is dominated, at 4 not
    assert not store.covers(c, 5)  # (3, 3) started earlier than both
    store.add(c, 5)  # and dominates both: they are dropped
    assert len(store) == 1 and not store.current(a, 5) and store.current(c, 5)


def test_outside_the_class_the_search_uses_time_dominance():
    model = Model("cyclic", processes=(Process("P", clocks=("P.x",), locations=(
        Location("a", initial=True, invariant=(Atom("P.x", "<=", Fraction(1)),)), Location("b")), edges=(
        Edge("a", "b", guard=(Atom("P.x", ">=", Fraction(1)),)),
        Edge("b", "a", resets=(Reset("P.x", Fraction(0)),)))),),
        goal=(GoalAtom("P", "b"),))
    assert not member(model)[0]
    assert check(model, optimal=True).stats.dominance == "time"
    assert _forced(model, astar).time == reference(model).time == 1
