"""The search algorithms cross-check each other; bounds are admissible; traces replay."""

from __future__ import annotations

import itertools
from dataclasses import replace
from fractions import Fraction

import pytest
from hypothesis import HealthCheck, given, settings
from random_models import jobshop_model, models

from swa.bounds import INF, automatic_bound, combined_bound
from swa.check import check
from swa.model import Atom, BoundTerm, Edge, GoalAtom, Location, LocationSet, Model, Process, Remaining, Reset
from swa.search import Counters, Limits, astar
from swa.semantics import Semantics
from swa.trace import Step, TraceError, replay

FAST = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def brute_force_makespan(jobs: list[list[tuple[int, int]]]) -> int:
    """Optimal non-preemptive makespan by enumerating the operation order on every machine."""
    machines = sorted({m for ops in jobs for m, _ in ops})
    per_machine = {m: [(j, i) for j, ops in enumerate(jobs) for i, (mm, _) in enumerate(ops) if mm == m]
                   for m in machines}
    best = None
    for orders in itertools.product(*(itertools.permutations(per_machine[m]) for m in machines)):
        rank = {op: k for m, order in zip(machines, orders, strict=True) for k, op in enumerate(order)}
        finish: dict[tuple[int, int], int] = {}
        machine_free = dict.fromkeys(machines, 0)
        pending = sorted(rank, key=lambda op: rank[op])
        progress = True
        while pending and progress:
            progress = False
            for m, order in zip(machines, orders, strict=True):
                for op in order:
                    if op in finish:
                        continue
                    j, i = op
                    if i > 0 and (j, i - 1) not in finish:
                        break
                    start = max(machine_free[m], finish.get((j, i - 1), 0))
                    finish[op] = start + jobs[j][i][1]
                    machine_free[m] = finish[op]
                    progress = True
            pending = [op for op in pending if op not in finish]
        if pending:
            continue  # this combination of orders deadlocks
        makespan = max(finish.values())
        best = makespan if best is None else min(best, makespan)
    return best


JOBS = [
    [[(0, 3), (1, 2)], [(1, 4), (0, 1)], [(0, 2), (1, 3)]],
    [[(0, 2), (1, 5), (2, 1)], [(2, 3), (0, 2)], [(1, 2), (2, 2), (0, 4)]],
    [[(0, 1)], [(0, 1)], [(0, 3)]],
]


@pytest.mark.parametrize("jobs", JOBS)
def test_jobshop_optimum_matches_brute_force(jobs):
    model = jobshop_model(jobs)
    expected = brute_force_makespan(jobs)
    for algorithm in ("dfs", "astar"):
        result = check(model, optimal=True, algorithm=algorithm)
        assert result.status == "reached" and result.optimal
        assert result.time == expected
        assert result.trace[-1].time == expected


def test_bfs_reaches_but_does_not_claim_optimality():
    result = check(jobshop_model(JOBS[0]), algorithm="bfs")
    assert result.reachable and not result.optimal and result.status == "reached"
    assert result.time >= brute_force_makespan(JOBS[0])


def _ucs(model: Model):
    return check(model, optimal=True, algorithm="astar", use_automatic_bound=False)


@pytest.mark.slow
@FAST
@given(models())
def test_all_algorithms_agree_on_random_models(model):
    dfs = check(model, optimal=True, algorithm="dfs")
    ast = check(model, optimal=True, algorithm="astar")
    ucs = _ucs(model)
    bfs = check(model, algorithm="bfs")
    assert dfs.status == ast.status == ucs.status == bfs.status
    assert dfs.time == ast.time == ucs.time
    if bfs.reachable:
        assert bfs.time >= ast.time
    for r in (dfs, ast, ucs, bfs):
        replay(model, r.trace)  # check() replays already; this pins that the trace is returned whole


class _From(Semantics):
    """Semantics whose initial state is a given one (to measure the true remaining time)."""

    def __init__(self, model: Model, state) -> None:
        super().__init__(model)
        self._start = state

    def initial(self):
        return self._start


def _encode(sem: Semantics, step: Step):
    locs = tuple(sem.location_index[i][step.locations[p.name]] for i, p in enumerate(sem.processes))
    vals = tuple(sem._cap(i, int(step.clocks[c] * sem.scale)) for i, c in enumerate(sem.clocks))
    chans = tuple(tuple(ch.symbols.index(s) for s in step.channels[ch.name]) for ch in sem.channels)
    return locs, vals, chans


@pytest.mark.slow
@FAST
@given(models())
def test_automatic_bound_is_admissible_along_optimal_traces(model):
    result = _ucs(model)
    if result.status != "reached":
        return
    sem = Semantics(model)
    goal = sem.compile_goal(model.goal)
    bound = automatic_bound(sem, goal)
    for step in (result.initial, *result.trace):
        state = _encode(sem, step)
        here = _From(model, state)
        found = astar(here, goal, lambda s: 0, Limits(None, None, None), Counters())
        assert found.time is not None  # the rest of the optimal trace is a witness
        assert bound(state) <= found.time
        assert found.time <= (result.time - step.time) * sem.scale


def test_bound_prunes_states_that_cannot_reach_the_goal():
    p = Process("P", locations=(Location("a", initial=True), Location("b"), Location("dead")),
                edges=(Edge("a", "dead"), Edge("dead", "dead")))
    model = Model("m", processes=(p,), goal=(GoalAtom("P", "b"),))
    sem = Semantics(model)
    bound = automatic_bound(sem, sem.compile_goal(model.goal))
    assert bound(sem.initial()) == INF
    result = check(model, optimal=True, algorithm="dfs")
    assert result.status == "unreachable" and result.stats.states_explored == 0


def test_automatic_bound_sums_operations_of_a_job():
    model = jobshop_model([[(0, 3), (1, 2), (0, 4)]])
    sem = Semantics(model)
    bound = automatic_bound(sem, sem.compile_goal(model.goal))
    assert bound(sem.initial()) == 9 * sem.scale


def test_declared_bound_is_used_and_combined():
    x = "P.x"
    p = Process("P", clocks=(x,), locations=(Location("a", initial=True), Location("b")),
                edges=(Edge("a", "b", guard=(Atom(x, ">=", Fraction(5)),)),))
    model = Model("m", processes=(p,), goal=(GoalAtom("P", "b"),))
    declared = replace(model, remaining=(Remaining((BoundTerm(Fraction(7), x),)),))
    sem = Semantics(declared)
    goal = sem.compile_goal(declared.goal)
    assert combined_bound(sem, goal)(sem.initial()) == 7
    assert combined_bound(sem, goal, use_automatic=False)(sem.initial()) == 7
    assert automatic_bound(sem, goal)(sem.initial()) == 5


def test_conditional_declared_bounds_apply_only_where_their_condition_holds():
    x = "P.x"
    p = Process("P", clocks=(x,), locations=(Location("a", initial=True), Location("b"), Location("c")),
                edges=(Edge("a", "b", guard=(Atom(x, ">=", Fraction(1)),)),
                       Edge("b", "c", guard=(Atom(x, ">=", Fraction(5)),))))
    model = Model("m", processes=(p,), goal=(GoalAtom("P", "c"),), remaining=(
        Remaining((BoundTerm(Fraction(3), x),), Fraction(1, 2), (LocationSet("P", ("a",)),)),
        Remaining((BoundTerm(Fraction(2)),), Fraction(0), (LocationSet("P", ("b", "c")),)),
    ))
    sem = Semantics(model)
    bound = combined_bound(sem, sem.compile_goal(model.goal), use_automatic=False)
    a, b = sem.location_index[0]["a"], sem.location_index[0]["b"]
    assert bound(((a,), (0,), ())) == Fraction(7, 2) * sem.scale  # max(0, 3 - 0) + 1/2
    assert bound(((a,), (4 * sem.scale,), ())) == Fraction(1, 2) * sem.scale  # the term is negative: 0 + 1/2
    assert bound(((b,), (0,), ())) == 2 * sem.scale
    assert check(model, optimal=True, algorithm="dfs").time == 5


def test_extrapolation_makes_an_unbounded_clock_finite():
    """x is never reset and grows forever; capping it above its largest constant ends the search."""
    x, y = "P.x", "P.y"
    p = Process("P", clocks=(x, y), locations=(Location("a", initial=True), Location("b"), Location("goal")),
                edges=(Edge("a", "b", guard=(Atom(y, ">=", Fraction(1)),), resets=(Reset(y, Fraction(0)),)),
                       Edge("b", "a", guard=(Atom(y, ">=", Fraction(1)),), resets=(Reset(y, Fraction(0)),)),
                       Edge("b", "goal", guard=(Atom(x, "<=", Fraction(2)), Atom(y, "==", Fraction(3))))))
    model = Model("m", processes=(p,), goal=(GoalAtom("P", "goal"),))
    for algorithm in ("bfs", "dfs", "astar"):
        result = check(model, optimal=algorithm != "bfs", algorithm=algorithm, max_states=10_000)
        assert result.status == "unreachable", algorithm
        assert result.stats.states_stored < 50


@pytest.mark.slow
@FAST
@given(models())
def test_extrapolation_preserves_the_optimum(model):
    exact = Semantics(model, extrapolate=False)
    goal = exact.compile_goal(model.goal)
    found = astar(exact, goal, lambda s: 0, Limits(None, 3000, None), Counters())
    if not found.complete:
        return  # infinite without extrapolation: nothing to compare
    result = check(model, optimal=True)
    assert result.time == (None if found.time is None else Fraction(found.time, exact.scale))


def test_limits_stop_cleanly_with_best_so_far():
    model = jobshop_model(JOBS[1])
    result = check(model, optimal=True, algorithm="dfs", max_states=8)
    assert result.status == "limit" and result.exit_code == 3 and not result.optimal
    assert result.limit == "max-states"
    if result.time is not None:
        assert result.time >= brute_force_makespan(JOBS[1])
    timed = check(model, optimal=True, algorithm="astar", timeout=0)
    assert timed.status == "limit" and timed.limit == "timeout"


def test_replay_rejects_a_tampered_trace():
    model = jobshop_model(JOBS[0])
    trace = check(model, optimal=True).trace
    bad_delay = (replace(trace[2], delay=trace[2].delay + 1, time=trace[2].time + 1),) + trace[3:]
    with pytest.raises(TraceError):
        replay(model, trace[:2] + bad_delay)
    early = replace(trace[2], delay=Fraction(1, 2), time=trace[1].time + Fraction(1, 2))
    with pytest.raises(TraceError):
        replay(model, trace[:2] + (early,) + trace[3:])
    wrong_clock = replace(trace[0], clocks={**trace[0].clocks, "J0.x": Fraction(1)})
    with pytest.raises(TraceError):
        replay(model, (wrong_clock,) + trace[1:])


@pytest.mark.parametrize("algorithm", ["dfs", "astar"])
def test_a_callers_bound_is_used_and_an_infinite_one_drops_the_state(algorithm):
    """``check(..., bound=)``: a bound of 0 changes no answer; ``INF`` on a state drops it (here the
    initial state: no goal is reachable then)."""
    model = jobshop_model([[(0, 3), (1, 2)], [(1, 3), (0, 2)]])
    plain = check(model, optimal=True, algorithm=algorithm)
    assert check(model, optimal=True, algorithm=algorithm, bound=lambda s: 0).time == plain.time == 5
    none = check(model, optimal=True, algorithm=algorithm, bound=lambda s: INF)
    assert none.status == "unreachable" and none.time is None
