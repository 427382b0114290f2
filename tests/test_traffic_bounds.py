"""The compiler's conditional wait bounds are admissible and do not change the optimum."""

from __future__ import annotations

from dataclasses import replace

import pytest

from swa.bounds import combined_bound
from swa.check import check
from swa.search import Counters, Limits, dfs
from swa.semantics import Semantics
from traffic.compile import compile_scenario
from traffic.random_instances import random_instances
from traffic.scenario import load

INSTANCES = random_instances(load("models/traffic/paper.yaml"), 11, seed=3)
PLAIN_PROVES = {1, 2, 4, 5, 7, 8, 9, 10}
"""Instances that the plain bound (largest remaining distance) also proves, in well under a second;
on 0, 3 and 6 it does not within a minute, and the wait bounds prove them in about 0.05 s."""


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
    result = check(model, optimal=True, algorithm="dfs", timeout=20)
    assert result.optimal
    if index in PLAIN_PROVES:
        sem = Semantics(plain)
        goal = sem.compile_goal(plain.goal)
        reference = dfs(sem, goal, combined_bound(sem, goal), Limits(20, None, None), Counters())
        assert reference.complete and result.time == sem.fraction(reference.time)
    full = Semantics(model)
    bound = combined_bound(full, full.compile_goal(model.goal))
    for step in (result.initial, *result.trace):  # never above the time still needed on this optimal trace
        assert bound(_state(full, step)) <= (result.time - step.time) * full.scale
