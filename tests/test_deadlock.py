"""The gridlock bound's cache (traffic/deadlock.py, "Cache") answers every state as the test computed
afresh does: the same verdict for the same locations and channels, the too-late races decided by
each state's own clocks (docs/traffic.md, "Gridlock")."""

from __future__ import annotations

import pytest

from swa.bounds import INF
from swa.check import check
from swa.semantics import Semantics
from traffic.compile import compile_scenario
from traffic.deadlock import GRIDLOCK, Gridlock
from traffic.geometry import analyse
from traffic.network import subdivide
from traffic.scenario_yaml import load


@pytest.mark.parametrize("name, max_states, kind", [
    ("queue", None, "race"),  # a car that cannot stop: won and lost races on the same locations and channels
    ("grid", 150, "gridlock"),  # cars of a group waiting for one another
])
def test_cached_verdicts_are_fresh_verdicts(name, max_states, kind):
    scenario = load(f"models/traffic/{name}.yaml")
    network = subdivide(scenario)
    geometry = analyse(scenario, network)
    model = compile_scenario(scenario, network, geometry)
    cached, fresh = Gridlock(geometry, Semantics(model)), Gridlock(geometry, Semantics(model))
    answers: dict[tuple, set[float]] = {}

    def bound(state):
        fresh.verdicts.clear()
        value = cached(state)
        assert value == fresh(state)
        answers.setdefault((state[0], state[2]), set()).add(value)
        return value

    result = check(model, optimal=True, algorithm="dfs", max_states=max_states, bound=bound)
    assert result.stats.states_explored > 0
    if kind == "race":  # one key, both answers: the cache keeps the races, not an answer
        assert result.status == "reached" and result.optimal
        assert any(values == {0, INF} for values in answers.values())
    else:
        assert any(verdict is GRIDLOCK for verdict in cached.verdicts.values())


def test_a_gridlock_at_the_start_is_dropped_at_once():
    """no_passing.yaml: the two cars wait for each other from the start; nothing is explored."""
    scenario = load("models/traffic/no_passing.yaml")
    network = subdivide(scenario)
    geometry = analyse(scenario, network)
    model = compile_scenario(scenario, network, geometry)
    result = check(model, optimal=True, algorithm="astar", bound=Gridlock(geometry, Semantics(model)))
    assert result.status == "unreachable" and result.stats.states_explored == 0
