"""One small model per bug found (tests/regression/), each with its expected answer in a comment.

A model's ``// expect: reached T`` or ``// expect: unreachable`` line is the answer worked out by
hand from the model's text; every algorithm must give it, through the API and through the CLI.
A scenario ``plan_*.yaml`` (issue 23: plans the automaton admitted that cannot be driven) has a
``# expect:`` line: both plan searches give that answer and the plan checker accepts their plans.
A scenario ``solve_*.yaml`` (a solution that failed its validation) has ``# expect: solved N plan T``:
``traffic solve`` gives a validated solution of N steps of the plan of time T; ``# expect: solved plan
none``: the automata have no plan and ``traffic solve`` gives a validated solution of the free crossing
order (its steps are z3's choice, within the episode limit).
"""

from __future__ import annotations

import json
import re
from fractions import Fraction
from pathlib import Path

import pytest
from in_process import run_command

from swa import cli
from swa.check import check
from swa.parser import load
from traffic.plan import find_plan, plan_problems
from traffic.scenario_yaml import load as load_scenario
from traffic.solve import solve

ROOT = Path(__file__).resolve().parent.parent
CASES = sorted((ROOT / "tests" / "regression").glob("*.swa"))
PLANS = sorted((ROOT / "tests" / "regression").glob("plan_*.yaml"))
SOLVES = sorted((ROOT / "tests" / "regression").glob("solve_*.yaml"))


def expected(path: Path) -> tuple[str, Fraction | None]:
    match = re.search(r"^(?://|#) expect: (reached (\S+)|unreachable)$", path.read_text(), re.MULTILINE)
    assert match, f"{path.name} has no '// expect:' line"
    return ("reached", Fraction(match.group(2))) if match.group(2) else ("unreachable", None)


def test_there_are_regression_cases():
    assert len(CASES) >= 5


@pytest.mark.parametrize("path", CASES, ids=lambda p: p.stem)
def test_regression_api(path):
    status, time = expected(path)
    model = load(path)
    for algorithm in ("dfs", "astar"):
        result = check(model, optimal=True, algorithm=algorithm)
        assert (result.status, result.time) == (status, time), algorithm
        if time is not None:
            assert result.trace[-1].time == time
    plain = check(model, algorithm="bfs")
    assert plain.status == status
    if time is not None:
        assert plain.time >= time


@pytest.mark.parametrize("path", CASES, ids=lambda p: p.stem)
def test_regression_cli(path):
    status, time = expected(path)
    done = run_command(cli.main, ["check", str(path), "--optimal", "--json"], ROOT)
    assert done.returncode == (0 if status == "reached" else 1), done.stderr
    doc = json.loads(done.stdout)
    assert doc["status"] == status
    assert doc["time"] == (None if time is None else str(time))


@pytest.mark.parametrize("path", PLANS, ids=lambda p: p.stem)
def test_regression_plans(path):
    status, time = expected(path)
    scenario = load_scenario(path)
    for algorithm in ("dfs", "astar"):
        plan = find_plan(scenario, algorithm=algorithm, timeout=30)
        assert (plan.status, plan.time, plan.proven_optimal) == (status, time, True), algorithm
        assert plan_problems(scenario, plan) == [], algorithm


@pytest.mark.parametrize("path", [pytest.param(p, marks=pytest.mark.slow) if "plan none" in p.read_text() else p
                                  for p in SOLVES], ids=lambda p: p.stem)  # z3's free order: seconds
def test_regression_solves(path):
    expected = re.search(r"^# expect: (solved (\d+) plan (\S+)|solved plan none|infeasible)$", path.read_text(),
                         re.MULTILINE)
    solution = solve(load_scenario(path), timeout=30)
    if expected.group(1) == "infeasible":
        assert (solution.status, solution.trajectory) == ("infeasible", None)
        return
    assert (solution.status, solution.problems) == ("solved", ())
    if expected.group(1) == "solved plan none":
        assert (solution.plan.status, solution.plan.cars) == ("unreachable", ())
        assert solution.trajectory.steps <= solution.scenario.params.episode_steps
        return
    assert (solution.trajectory.steps, solution.plan.time) == (int(expected.group(2)), Fraction(expected.group(3)))
