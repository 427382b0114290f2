"""Issue 23: on random small scenarios (traffic/random_networks.py) the automaton admits only plans
that can be driven: the plan checker (motions included) accepts every plan of DFS and of A*, and
both prove the same optimum. bench/plan_fuzz.py runs the same check on 1,000 (docs/benchmarks.md)."""

from __future__ import annotations

import pytest

from traffic.geometry import GeometryError
from traffic.plan import find_plan, plan_problems
from traffic.random_networks import random_scenarios

COUNT = 200
TIGHT_COUNT = 40
"""Tight queues (docs/traffic.md, "Tight queues"): fewer here, 1,000 in bench/plan_fuzz.py --queues tight-only."""
SEED = 23


@pytest.mark.slow
@pytest.mark.parametrize("queues", ["counting", "tight-only"])
def test_every_plan_of_random_small_scenarios_can_be_driven(queues):
    """Each construction alone; with the tight one, the default (both, the second below the first's
    optimum) must give the better of the two optima, proven."""
    unsupported = 0
    answers = set()
    count = TIGHT_COUNT if queues == "tight-only" else COUNT
    for scenario in random_scenarios(count, SEED):
        try:
            plans = [find_plan(scenario, algorithm=a, timeout=10, queues=queues) for a in ("dfs", "astar")]
            if queues == "tight-only":
                counting = find_plan(scenario, timeout=10, queues="counting")
                both = find_plan(scenario, timeout=20)
        except GeometryError:  # a scenario the construction refuses (exit 2)
            unsupported += 1
            continue
        if queues == "tight-only":
            times = [p.time for p in (plans[0], counting) if p.time is not None]
            assert both.time == min(times, default=None), scenario.name
            assert both.status == ("reached" if times else "unreachable"), scenario.name
            assert not both.cars or plan_problems(scenario, both) == [], scenario.name
        for plan in plans:
            assert plan.status != "limit", scenario.name
            problems = plan_problems(scenario, plan) if plan.cars else []
            assert problems == [], (scenario.name, plan.stats.algorithm)
        dfs, astar = plans
        assert (dfs.status, dfs.time) == (astar.status, astar.time), scenario.name
        assert dfs.status == "unreachable" or dfs.proven_optimal and astar.proven_optimal, scenario.name
        answers.add(plans[0].status)
    assert unsupported <= count // 20 and answers == {"reached", "unreachable"}
