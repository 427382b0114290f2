"""The slack encoding and the widest model of the refinement (section 5): valid, maximal to the
bisection's resolution, never below z3's first model; the plain encoding's text is unchanged."""

from __future__ import annotations

import hashlib
from dataclasses import replace
from fractions import Fraction as F

import pytest
import z3

from traffic.plan import find_plan
from traffic.refine import car_tasks, encode, refine, trajectory_of, widest
from traffic.refine.checks import check_horizon
from traffic.refine.deadline import Deadline
from traffic.refine.objectives import RESOLUTION
from traffic.refine.terms import SLACK
from traffic.scenario_yaml import load
from traffic.validate import validate

PLAIN = {  # sha256 (first 16 hex digits) and length of encode(...).script() without the slack option
    # (rule 2's crossing step also accepts one car gap from the node since tests/regression/solve_stand_at_e.yaml)
    ("crossing", 20, "tau", F(0), False): ("463b1fe656e09534", 32848),
    ("crossing", 30, None, F(1, 100), False): ("416b6a778fda8f2b", 78256),
    ("crossing", 25, None, F(0), True): ("d9c5d27d81ef3899", 90524),
    ("merge", 30, None, F(1, 100), False): ("875d07d445fff49f", 263205),
    ("four_way", 20, "tau", F(0), False): ("74475bfcaee5f551", 86476),
    ("opposite", 30, None, F(1, 100), False): ("5750990d72caeea7", 69392),
}


@pytest.mark.parametrize("name, horizon, tolerance, margin, free", list(PLAIN))
def test_without_the_option_the_encoding_text_is_unchanged(name, horizon, tolerance, margin, free):
    scenario = load(f"models/traffic/{name}.yaml")
    tasks = car_tasks(scenario, None if free else find_plan(scenario, timeout=30))
    tau = scenario.params.timing_tolerance if tolerance == "tau" else None
    text = encode(tasks, scenario.params, horizon, tau, margin, free).script()
    assert (hashlib.sha256(text.encode()).hexdigest()[:16], len(text)) == PLAIN[name, horizon, tolerance, margin, free]
    assert encode(tasks, scenario.params, horizon, tau, margin, free, slack=None).script() == text
    assert SLACK not in text


def widest_of(name: str):
    """The fastest refinement's horizon k, the slack encoding there (largest slack e), its solver,
    z3's first model at k and the widest model."""
    scenario = load(f"models/traffic/{name}.yaml")
    p = find_plan(scenario, timeout=30)
    refined = refine(scenario, p)
    k = refined.trajectory.steps
    enc = encode(car_tasks(scenario, p), scenario.params, k, refined.tolerance, slack=scenario.params.security_distance)
    solver = z3.Solver()
    solver.from_string(enc.script())
    assert check_horizon(solver, enc, k, None).result == "sat"
    first = solver.model()
    return scenario, enc, k, first, widest(solver, enc, k, first, None)


def fresh(enc, k, *extra) -> z3.CheckSatResult:
    """Satisfiability of ``enc`` with every car at its goal at ``k`` and ``extra``, on a new solver."""
    solver = z3.Solver()
    solver.from_string(enc.script())
    solver.add(*(z3.Real(enc.positions[c][k]) >= z3.RealVal(g) for c, g in enc.goals.items()), *extra)
    return solver.check()


@pytest.mark.parametrize("name", ["crossing", "opposite"])
def test_widest_model_is_valid_keeps_its_slack_and_is_maximal(name):
    scenario, enc, k, first, best = widest_of(name)
    trajectory = trajectory_of(enc, best.model, scenario.params.time_step)
    assert validate(scenario, trajectory) == [] and trajectory.steps == k
    assert 0 < best.slack <= enc.slack
    # maximal: the bisection proved its upper end unsat, within the resolution (exact rationals)
    assert best.bound is not None and best.slack < best.bound <= best.slack + RESOLUTION
    assert fresh(enc, k, z3.Real(SLACK) >= best.bound) == z3.unsat
    assert fresh(enc, k, z3.Real(SLACK) >= best.slack) == z3.sat
    # the independent validator, with the security distance raised by the slack: every gap below
    # it lies within the first two steps (fixed by the initial state), none later
    wider = replace(scenario, params=replace(scenario.params, security_distance=scenario.params.security_distance
                                             + best.slack))
    assert all(v.time <= 2 * scenario.params.time_step for v in validate(wider, trajectory))


@pytest.mark.parametrize("name", ["crossing", "opposite"])
def test_widest_model_has_at_least_the_slack_the_first_model_allows(name):
    """The first model's trajectory (positions and speeds fixed) admits no slack up to the bound the
    widest proved unreachable: the widest is maximal within the bisection's resolution, so the
    first trajectory may admit a slack between the widest's and that bound (z3's first model depends
    on what the process solved before, so which one it is varies), never one at the bound."""
    _, enc, k, first, best = widest_of(name)
    fixed = [z3.Real(t) == first.eval(z3.Real(t), model_completion=True)
             for terms in (*enc.positions.values(), *enc.speeds.values()) for t in terms[1:]]
    assert fresh(enc, k, *fixed) == z3.sat
    assert best.bound is not None and best.bound <= best.slack + RESOLUTION
    assert fresh(enc, k, *fixed, z3.Real(SLACK) >= best.bound) == z3.unsat


def test_a_passed_deadline_returns_the_given_model():
    scenario = load("models/traffic/crossing.yaml")
    p = find_plan(scenario, timeout=30)
    k = refine(scenario, p).trajectory.steps
    enc = encode(car_tasks(scenario, p), scenario.params, k, scenario.params.timing_tolerance, slack=F(3))
    solver = z3.Solver()
    solver.from_string(enc.script())
    assert check_horizon(solver, enc, k, None).result == "sat"
    first = solver.model()
    cut = widest(solver, enc, k, first, deadline=Deadline.after(0.0, cpu=True))
    assert cut.model is first and cut.bound is None and [a.result for a in cut.attempts] == ["unknown"]
    assert cut.slack == first.eval(z3.Real(SLACK), model_completion=True).as_fraction()


def test_widest_needs_a_slack_encoding():
    scenario = load("models/traffic/crossing.yaml")
    enc = encode(car_tasks(scenario, find_plan(scenario, timeout=30)), scenario.params, 30, None)
    with pytest.raises(ValueError, match="slack encoding"):
        widest(z3.Solver(), enc, 30, None, None)
