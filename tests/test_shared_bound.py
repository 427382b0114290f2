"""The many-car bound (traffic/shared_bound.py; docs/traffic.md, "What limits the size"): the same proven
optimum with and without it, dfs = astar, never above the time still needed along a plan, the compiled
values the Python reference's, and as strong as the hand analysis of three scenarios says."""

from __future__ import annotations

import time
from fractions import Fraction

import pytest
from traffic._shared_bound import encode

import swa
from swa.bounds import INF
from swa.semantics import Semantics
from traffic.compile import compile_scenario
from traffic.deadlock import Gridlock
from traffic.geometry import GeometryError, analyse
from traffic.network import subdivide
from traffic.plan import find_plan
from traffic.random_instances import random_instances
from traffic.random_networks import random_scenarios
from traffic.scenario_yaml import load
from traffic.shared_bound import SharedBound, chain, combined, one_machine, two_ways

PAPER = load("models/traffic/paper.yaml")
HARD = random_instances(PAPER, 100, seed=0)
"""bench/traffic_bench.py's instances: 7, 13 and 83 were proven by neither search within 10 CPU s before."""


def _built(scenario, tight: bool = False):
    network = subdivide(scenario)
    geometry = analyse(scenario, network, tight)
    model = compile_scenario(scenario, network, geometry)
    return geometry, model, Semantics(model)


def _optimum(scenario, algorithm: str, shared: bool):
    geometry, model, sem = _built(scenario)
    bound = Gridlock(geometry, sem).bound
    if shared:
        bound = combined(bound, SharedBound(geometry, sem).bound)
    result = swa.check(model, optimal=True, algorithm=algorithm, timeout=10, bound=bound, clock=time.thread_time)
    assert result.status != "limit", scenario.name
    return result.status, result.time


def test_one_machine_and_two_ways_by_hand():
    # two jobs from 0 and 1, 3 each, tails 5 and 4: the set of both, 0 + 6 + 4 = 10
    assert one_machine([(0, 3, 5), (1, 3, 4)]) == 10
    assert one_machine([(0, 3, 5), (1, 3, 4)], machines=2) == 7  # 0 + 6 // 2 + 4
    assert one_machine([(0, 4, 0), (0, 4, 0)], machines=2) == 4
    # one car each way, 10 and 20 long from 0: whoever goes second starts when the first has left
    assert two_ways([(0, 10, 0, False)], [(0, 20, 0, False)]) == 30
    # a car already inside keeps the other direction out: it goes first
    assert two_ways([(5, 10, 0, False)], [(0, 20, 0, True)]) == 30
    # a car at a point at 2 (holding it e = 3, 12 to go in all) and another there at 0 (3, then 7 more):
    # the other first (the car 1 late: 13) or the car first (the other from 5: 5 + 3 + 7 = 15)
    assert chain([(2, 2, 3, 12, [(0, 3, 7, 0, 0, False)])], 0) == 13
    # the same when the other, going first, must be e = 3 ahead of it (one point): 6 + 3 + 3 + 3 = 15 either way
    assert chain([(2, 2, 3, 12, [(0, 3, 7, 3, 0, False)])], 0) == 15
    # with nothing left after it, the other can go second (2 + 3 + 3 + 0 = 8, the car's own 12), unless it
    # holds the resource now: it goes first, and the car is 1 late
    assert chain([(2, 2, 3, 12, [(0, 3, 0, 0, 0, False)])], 0) == 12
    assert chain([(2, 2, 3, 12, [(0, 3, 0, 0, 0, True)])], 0) == 13


@pytest.mark.parametrize("index, root", [(7, Fraction(694, 5)), (13, Fraction(704, 5)), (83, Fraction(181533, 1250))])
def test_the_bound_at_the_start_is_the_optimum_on_three_hard_instances(index, root):
    """Instance 13: car 4 follows car 7 through a lane of one place (n5_n8_1); 83: car 7 waits for car 3,
    which holds n4, then car 4 passes n5 e after car 7; 7: car 4 waits behind car 1 on a lane of one
    place, then e behind car 7 at n5. The searches prove these optima (docs/benchmarks.md)."""
    geometry, _, sem = _built(HARD[index])
    assert sem.fraction(SharedBound(geometry, sem)(sem.initial())) == root
    assert sem.fraction(SharedBound(geometry, sem, compiled=False).bound(sem.initial())) == root


def test_dfs_proves_the_optimum_of_the_grid():
    """models/traffic/grid.yaml (12 cars): no search proved anything within 60 CPU s before the bound; its
    bound at the start is 126, the optimum (cars 3 and 4 enter the corridor g22-g12-g02 e after car 2
    has reached g22)."""
    plan = find_plan(load("models/traffic/grid.yaml"), algorithm="dfs", timeout=30, cpu_time=True)
    assert (plan.status, plan.proven_optimal, plan.time) == ("reached", True, 126)
    assert plan.stats.states_explored < 2000


def test_the_bound_of_the_running_example_at_the_start_is_its_optimum():
    geometry, _, sem = _built(PAPER)
    assert sem.fraction(SharedBound(geometry, sem).bound(sem.initial())) == Fraction(191783, 1250)


@pytest.mark.parametrize("name, tight", [("paper", False), ("opposite_start", False), ("queue", True),
                                         pytest.param("grid", False, marks=pytest.mark.slow)])
def test_the_compiled_bound_gives_the_python_values(name, tight):
    """traffic._shared_bound against the Python reference on every state a search bounds: the values,
    and the compiled structure's bytes those of the Python structure encoded."""
    geometry, model, sem = _built(load(f"models/traffic/{name}.yaml"), tight)
    reference, compiled = SharedBound(geometry, sem, compiled=False), SharedBound(geometry, sem)
    assert compiled.bound is not compiled
    seen = []

    def bound(state):
        value = reference(state)
        assert compiled.bound(state) == value
        locs, _, chans = state
        assert compiled.encoder(locs, chans) == encode(reference.structure(locs, chans), len(sem.clocks))
        seen.append(value)
        return value

    swa.check(model, optimal=True, algorithm="astar", max_states=300, bound=bound)
    assert len(seen) >= 50 and max(seen) > 0


@pytest.mark.slow
def test_the_bound_keeps_the_optimum_of_random_small_scenarios():
    """The proven answer with the bound is the one without it, for dfs and astar (bench/bound_fuzz.py
    runs 1,000: docs/benchmarks.md)."""
    compared = 0
    for scenario in random_scenarios(30, seed=22):
        try:
            answers = {(a, s): _optimum(scenario, a, s) for a in ("dfs", "astar") for s in (False, True)}
        except GeometryError:
            continue
        assert len(set(answers.values())) == 1, (scenario.name, answers)
        compared += 1
    assert compared >= 25


@pytest.mark.parametrize("index", [7, 13, 83])
def test_no_bound_above_the_time_still_needed_along_the_optimal_plan(index):
    geometry, model, sem = _built(HARD[index])
    shared = SharedBound(geometry, sem)
    result = swa.check(model, optimal=True, algorithm="dfs", timeout=10,
                       bound=combined(Gridlock(geometry, sem).bound, shared.bound), clock=time.thread_time)
    assert result.optimal
    for step in (result.initial, *result.trace):
        locs = tuple(sem.location_index[i][step.locations[p.name]] for i, p in enumerate(sem.processes))
        vals = tuple(sem._cap(i, int(step.clocks[c] * sem.scale)) for i, c in enumerate(sem.clocks))
        chans = tuple(tuple(ch.symbols.index(s) for s in step.channels[ch.name]) for ch in sem.channels)
        value = shared.bound((locs, vals, chans))
        assert value < INF and value <= (result.time - step.time) * sem.scale
