"""The gridlock bound's cache (traffic/deadlock.py, "Cache") answers every state as the test computed
afresh does: the same verdict for the same locations and channels, the too-late races decided by
each state's own clocks (docs/traffic.md, "Gridlock")."""

from __future__ import annotations

import pytest
from traffic._deadlock import Verdicts

from swa.bounds import INF
from swa.check import check
from swa.semantics import Semantics
from traffic.compile import compile_scenario
from traffic.deadlock import CACHE_SIZE, GRIDLOCK, Gridlock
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


def _compiled_model(name: str, tight: bool = False):
    scenario = load(f"models/traffic/{name}.yaml")
    network = subdivide(scenario)
    geometry = analyse(scenario, network, tight)
    return geometry, compile_scenario(scenario, network, geometry)


@pytest.mark.parametrize("name, tight, max_states, kinds", [
    ("queue", False, None, {"race", "free"}), ("column", True, 300, {"race", "free"}),
    ("column", False, 300, {"race", "free"}), ("merge", False, None, {"race", "free"}),
    ("grid", False, 1500, {"gridlock", "free"}), ("no_passing", False, None, {"gridlock"}),
])
def test_the_compiled_test_gives_the_python_verdicts(name, tight, max_states, kinds):
    """traffic._deadlock against Gridlock._verdict, the reference, on every state a search bounds:
    the same gridlocks and the same races, in the same order."""
    geometry, model = _compiled_model(name, tight)
    gridlock = Gridlock(geometry, Semantics(model))
    assert gridlock.bound is not gridlock  # the compiled test is built and holds the tables
    seen: dict[tuple, object] = {}

    def bound(state):
        compiled, reference = gridlock.verdict(state[0], state[2]), gridlock._verdict(state[0], state[2])
        assert compiled == reference and (compiled is GRIDLOCK) == (reference is GRIDLOCK)
        seen[state[0], state[2]] = reference
        value = gridlock.bound(state)
        assert value == gridlock(state)
        return value

    check(model, optimal=True, algorithm="dfs", max_states=max_states, bound=bound)
    for key in reversed(seen):  # another order: nothing of one verdict stays for the next
        assert gridlock.verdict(*key) == seen[key]
    assert {"gridlock" if v is GRIDLOCK else "race" if v else "free" for v in seen.values()} == kinds


def test_the_python_test_runs_where_the_compiled_one_cannot_hold_the_tables():
    """A table's integer at 2**62 (or more than 64 cars): the Python verdicts, the same answers."""
    geometry, model = _compiled_model("queue")
    big = Gridlock(geometry, Semantics(model))
    car = next(iter(big.at))
    big.at = {**big.at, car: (2**62,) * len(big.at[car])}
    with pytest.raises(OverflowError):
        Verdicts(big, CACHE_SIZE)
    reference = Gridlock(geometry, Semantics(model), compiled=False)
    assert reference.verdict == reference._verdict and reference.bound is reference
    assert check(model, optimal=True, bound=reference).time == check(model, optimal=True).time
