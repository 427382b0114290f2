"""The refinement solved again with positions kept clear of boundaries (traffic.refine.clearance):
hand-checked on one car, and the only owner of the SMT problem (learn gives it values)."""

import ast
from fractions import Fraction as F
from pathlib import Path

import pytest

from traffic.plan import find_plan
from traffic.refine import OBJECTIVES, refine, refine_with_clearance
from traffic.scenario_yaml import parse
from traffic.validate import validate

ROOT = Path(__file__).resolve().parent.parent

LINE = """
name: line
params: {time_step: 1, max_acceleration: 1, max_deceleration: 1, max_speed: 2}
nodes: {a: {x: 0, y: 0}, b: {x: 1, y: 0}}
sections: [{from: a, to: b, length: 5}]
paths: {P: [a, b]}
cars: [{id: A, path: P, start: 0, goal: 5}]
"""


def again(extra_steps: int, objective: str = "first"):
    scenario = parse(LINE, "line.yaml")
    plan = find_plan(scenario, timeout=30)
    refinement = refine(scenario, plan)
    assert refinement.trajectory.positions["A"] == (0, 0, 1, 3, 5)  # the fastest: 4 steps
    found = refine_with_clearance(scenario, plan, refinement, margin=F(0), boundaries={"A": (F(3),)},
                                  clearance=F(1, 2), extra_steps=extra_steps, objective=objective, timeout=30)
    return scenario, found


def test_a_boundary_in_the_way_costs_a_step():
    # By hand (dt 1, acc 1, max speed 2, from rest): p[3] <= 3, so keeping 1/2 away from 3 means
    # p[3] <= 5/2 and then p[4] <= 9/2 < 5: no trajectory in 4 steps; one more step suffices.
    _, (trajectory, verdict) = again(extra_steps=0)
    assert (trajectory, verdict) == (None, "unsat")
    scenario, (trajectory, verdict) = again(extra_steps=1)
    assert verdict == "sat" and trajectory.steps == 5 and validate(scenario, trajectory) == []
    assert all(abs(p - 3) >= F(1, 2) for p in trajectory.positions["A"][2:])


@pytest.mark.parametrize("objective", OBJECTIVES)
def test_every_objective_keeps_the_clearance(objective):
    scenario, (trajectory, verdict) = again(extra_steps=1, objective=objective)
    assert verdict == "sat" and trajectory.steps == 5 and validate(scenario, trajectory) == []
    assert all(abs(p - 3) >= F(1, 2) for p in trajectory.positions["A"][2:])


def test_an_unknown_objective_is_refused():
    with pytest.raises(ValueError, match="expected one of first, greedy, slack"):
        again(extra_steps=1, objective="best")


def test_learn_builds_no_smt_problem():
    """learn.data.solver asks traffic.refine for the robust solve: no z3, no SMT-LIB text of its own."""
    tree = ast.parse((ROOT / "learn/data/solver.py").read_text())
    imported = {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    imported |= {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
    assert not any(m == "z3" or m.startswith("z3.") or m.startswith("traffic.refine.") for m in imported)
    texts = [n.value for n in ast.walk(tree) if isinstance(n, ast.Constant) and isinstance(n.value, str)]
    assert not any("(assert" in t or "declare-fun" in t for t in texts)
