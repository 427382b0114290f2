"""The compiler's conditional wait bounds are admissible and do not change the optimum (issue 10:
point, held-point, stretch and held-stretch bounds of the sound construction)."""

from __future__ import annotations

from dataclasses import replace

import pytest

from swa.bounds import combined_bound
from swa.check import check
from swa.search import Counters, Limits, dfs
from swa.semantics import Semantics
from traffic.compile import compile_scenario
from traffic.random_instances import random_instances
from traffic.scenario_yaml import load

INSTANCES = random_instances(load("models/traffic/paper.yaml"), 11, seed=3)
PLAIN_PROVES = {2, 4, 5, 7, 8, 9, 10}
"""Instances that the plain bound (largest remaining distance) also proves, in well under a second;
on 0, 3 and 6 it does not within 10 s, and the wait bounds prove them in about 0.1 s."""
UNPROVEN = {1}
"""Proven by neither within 20 s (2026-12-15): its best plan found is checked for admissibility only
(a lower bound is below the time still needed along any plan, optimal or not)."""


def _state(sem: Semantics, step):
    locs = tuple(sem.location_index[i][step.locations[p.name]] for i, p in enumerate(sem.processes))
    vals = tuple(sem._cap(i, int(step.clocks[c] * sem.scale)) for i, c in enumerate(sem.clocks))
    chans = tuple(tuple(ch.symbols.index(s) for s in step.channels[ch.name]) for ch in sem.channels)
    return locs, vals, chans


@pytest.mark.parametrize("index", range(len(INSTANCES)))
def test_wait_bounds_are_admissible_and_keep_the_optimum(index):
    model = compile_scenario(INSTANCES[index])
    assert any(r.when for r in model.remaining)
    plain = replace(model, remaining=tuple(r for r in model.remaining if not r.when))
    result = check(model, optimal=True, algorithm="dfs", timeout=2 if index in UNPROVEN else 20)
    assert result.optimal or index in UNPROVEN and result.trace
    if index in PLAIN_PROVES:
        sem = Semantics(plain)
        goal = sem.compile_goal(plain.goal)
        reference = dfs(sem, goal, combined_bound(sem, goal), Limits(20, None, None), Counters())
        assert reference.complete and result.time == sem.fraction(reference.time)
    full = Semantics(model)
    bound = combined_bound(full, full.compile_goal(model.goal))
    for step in (result.initial, *result.trace):  # never above the time still needed on this trace
        assert bound(_state(full, step)) <= (result.time - step.time) * full.scale


@pytest.mark.parametrize("name", ["merge", "opposite_start", "single_lane", "four_way",
                                  pytest.param("paper", marks=pytest.mark.slow)])
def test_wait_bounds_on_shipped_scenarios(name):
    """Held points (merge: car 2 at its start), held stretches (opposite_start: C inside p_q),
    stretches and points: the optimum with the bounds is the plain one, and no bound is above the
    time still needed along the optimal trace."""
    model = compile_scenario(load(f"models/traffic/{name}.yaml"))
    states = {s for r in model.remaining for when in r.when[1:] for s in when.locations}
    counted = {"at_p_q_2", "on_p_q_2"}  # opposite_start: C, counted in p_q from time 0, keeps B out
    assert {"merge": {"held_1"}, "opposite_start": {"held_1", *counted}}.get(name, set()) <= states
    result = check(model, optimal=True, algorithm="dfs", timeout=20)
    plain = replace(model, remaining=tuple(r for r in model.remaining if not r.when))
    assert result.optimal and check(plain, optimal=True, algorithm="astar", timeout=60).time == result.time
    full = Semantics(model)
    bound = combined_bound(full, full.compile_goal(model.goal))
    for step in (result.initial, *result.trace):
        assert bound(_state(full, step)) <= (result.time - step.time) * full.scale
