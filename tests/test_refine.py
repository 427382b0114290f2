"""The refinement (section 5): hand-checked fastest trajectories, relaxation, infeasibility, margin;
solved again clear of boundaries; the only owner of the SMT problem (learn gives it values)."""

import ast
import time
from dataclasses import replace
from fractions import Fraction as F
from math import floor
from pathlib import Path

import pytest
import z3

from traffic.plan import find_plan
from traffic.random_instances import random_instances
from traffic.refine import OBJECTIVES, car_tasks, encode, refine, refine_anytime, refine_with_clearance, tolerances
from traffic.refine.bounds import lower_bound, min_steps
from traffic.refine.deadline import Deadline, bounded
from traffic.refine.horizon import speed_ups
from traffic.scenario_yaml import load, parse
from traffic.validate import validate


def line(length, cars, params="{}"):
    """A one-section scenario a -> b with the given cars (YAML flow mappings)."""
    return parse(f"""
name: line
params: {params}
nodes: {{a: {{x: 0, y: 0}}, b: {{x: 1, y: 0}}}}
sections: [{{from: a, to: b, length: {length}}}]
paths: {{P: [a, b]}}
cars: [{", ".join(cars)}]
""", "line.yaml")


UNIT = "{time_step: 1, max_acceleration: 1, max_deceleration: 1, max_speed: 2}"
ROOT = Path(__file__).resolve().parent.parent


def dt3(scenario):
    """The scenario in the units before issue 10 (steps of 3 time units, speeds up to 2): the hand
    derivations of the tests that use it are written in those units."""
    return replace(scenario, params=replace(scenario.params, time_step=F(3), max_speed=F(2)))


def refined(scenario, **options):
    result = refine(scenario, find_plan(scenario, timeout=30), **options)
    if result.trajectory is not None:
        assert validate(scenario, result.trajectory) == []
    return result


def test_one_car_from_rest_is_as_fast_as_the_bounds_allow():
    # By hand (dt = 1, acc 1, max speed 2): v = 0, 1, 2, 2 -> p = 0, 0, 1, 3, 5: 4 steps for 5.
    scenario = line(5, ["{id: A, path: P, start: 0, goal: 5}"], UNIT)
    result = refined(scenario)
    assert result.status == "solved" and result.lower_bound == 4
    t = result.trajectory
    assert t.steps == 4 and t.positions["A"] == (0, 0, 1, 3, 5) and t.speeds["A"][:4] == (0, 1, 2, 2)
    assert [(a.horizon, a.result) for a in result.attempts] == [(4, "sat")]


def test_initial_speed_is_the_speed_of_the_first_step():
    # Speed 2 from the start: p = 0, 2, then at most 4 < 5, at most 6: 3 steps.
    scenario = line(5, ["{id: A, path: P, start: 0, goal: 5, speed: 2}"], UNIT)
    result = refined(scenario)
    assert result.trajectory.steps == 3 and result.trajectory.positions["A"][1] == 2


@pytest.mark.slow
def test_default_units_from_rest():
    # dt = 1, acc 1/2 per step, max speed 9/4: v = 0, 1/2, 1, 3/2, 2, 9/4, ... so p = 0, 0, 1/2,
    # 3/2, 3, 5, 29/4 at step 6, then + 9/4 per step. The paper's car 1 drives 150.4264:
    # 29/4 + 9/4 * 63 = 149 < 150.4264 <= 151.25, so 6 + 64 = 70 steps; car 9 drives 138:
    # 29/4 + 9/4 * 58 = 137.75 < 138 <= 140, so 65.
    scenario = load("models/traffic/paper.yaml")
    tasks = {t.id: t for t in car_tasks(scenario, find_plan(scenario))}
    assert min_steps(tasks["1"], scenario.params) == 70
    assert min_steps(tasks["9"], scenario.params) == 65
    assert lower_bound(tuple(tasks.values()), scenario.params) == 70
    # The former units (dt = 3, max speed 2): acc 1.5 per step, 6 per step at full speed:
    # p = 0, 0, 4.5, 10.5, then +6; 10.5 + 6 * 23 = 148.5 < 150.4264 <= 154.5, so 3 + 24 = 27.
    assert min_steps(tasks["1"], dt3(scenario).params) == 27


def test_opposite_directions_cost_exactly_what_the_rules_force():
    # The plan sends A first through p_q (positions 5..25 of A, 8..28 of B). A at full speed is at
    # 22.5 at step 5 and 28.5 at step 6: it crosses q at t = 16.25, and at that instant B must be
    # at least e = 3 from q (rule 2 at every instant), at most at 5. With B at p5 and speed v5 at
    # step 5, p5 + 1.25 v5 <= 5; from there B drives at most 3 (v5 + min(2, v5 + 1.5) + 2 + 2 + 2)
    # by step 10, which stays below 33 for every v5 in [0, 2] (best 32.5 at v5 = 2, p5 = 2.5): B
    # arrives at step 11. Checking rule 2 only at the steps gave 10 (B 0.5 before q at step 5,
    # while A drives through q 1.25 later).
    # (In the units of dt3, where the derivation is written.)
    result = refined(dt3(load("models/traffic/opposite.yaml")))
    assert result.status == "solved" and result.lower_bound == 7 and result.trajectory.steps == 11
    assert ("10", "unsat") in {(str(a.horizon), a.result) for a in result.attempts}


@pytest.mark.slow
def test_the_paper_example_keeps_27_steps_safe_at_every_instant():
    # Issue 10: with the step of 3 time units the rules at every instant cost no step.
    result = refined(dt3(load("models/traffic/paper.yaml")))
    assert result.status == "solved" and result.trajectory.steps == result.lower_bound == 27


@pytest.mark.slow
def test_the_paper_example_at_the_default_parameters():
    # One step above the slowest car's bound (70, test_default_units_from_rest): the search proves
    # 70 steps impossible for the plan's order at the given tolerance, then finds 71 at once.
    result = refined(load("models/traffic/paper.yaml"))
    assert result.status == "solved" and result.lower_bound == 70 and result.trajectory.steps == 71
    assert [(a.horizon, a.tolerance, a.result) for a in result.attempts] == [(70, 6, "unsat"), (71, 6, "sat")]


@pytest.mark.slow
def test_random_instances_are_safe_at_every_instant():
    # Every refined trajectory passes the exact continuous validator (refined() asserts it); the
    # step-only encoding failed it on most solved instances (issue 10). Six instances: the plan of
    # the eighth takes long (docs/benchmarks.md).
    base = load("models/traffic/paper.yaml")
    solved = 0
    for instance in random_instances(base, 6, seed=0):
        p = find_plan(instance, timeout=20)
        if p.status != "reached":
            continue
        result = refine(instance, p, timeout=30)
        if result.trajectory is not None:
            solved += 1
            assert validate(instance, result.trajectory) == []  # the rules at every instant
    assert solved >= 5


def test_relaxation_of_the_timing_tolerance():
    # Car 1 enters the piece cut at 4 (car 2's start) at plan time 4; with tolerance 0 it must be
    # there at step floor(4 / 1) = 4, but from rest it is at most at 0 + 0 + 1/2 + 1 = 3/2 + ...
    # p = 0, 0, 1/2, 3/2, 3 < 4 at step 4: relax to 2 * dt = 2 (at step 6 it can be at 29/4).
    scenario = line(30, ["{id: '1', path: P, start: 0, goal: 12}", "{id: '2', path: P, start: 4, goal: 30}"],
                    "{timing_tolerance: 0}")
    assert tolerances(scenario.params) == (0, 2, 4, None)
    result = refined(scenario)
    assert result.status == "solved" and result.tolerance == 2
    assert [a.tolerance for a in result.attempts][0] == 0 and result.attempts[0].result == "unsat"


def test_infeasible_when_the_first_step_collides():
    # The first step is driven at the initial speeds: car 1 (9/4) closes from 5 to 11/4 < e behind
    # car 2 (at rest).
    scenario = parse("""
nodes: {m: , n: , o: }
sections: [{from: m, to: n, length: 30}, {from: n, to: o, length: 30}]
paths: {P: [m, n, o]}
cars: [{id: '1', path: P, start: 20, speed: 2.25, goal: 40}, {id: '2', path: P, start: 25, goal: 60}]
""", "bad.yaml")
    result = refined(scenario)
    assert result.status == "infeasible" and result.trajectory is None
    assert [a.tolerance for a in result.attempts][-1] is None  # the loosest problem was checked
    assert max(a.horizon for a in result.attempts) == scenario.params.episode_steps


def test_margin_is_kept_on_top_of_the_security_distance():
    scenario = load("models/traffic/crossing.yaml")
    result = refined(scenario, margin=F(2))
    wider = replace(scenario, params=replace(scenario.params, security_distance=scenario.params.security_distance + 2))
    assert result.status == "solved" and validate(wider, result.trajectory) == []


def test_timeout_is_reported():
    scenario = load("models/traffic/merge.yaml")
    assert refine(scenario, find_plan(scenario), timeout=0).status == "timeout"
    assert refine(scenario, find_plan(scenario, cpu_time=True), timeout=0, cpu_time=True).status == "timeout"


def pigeonhole(holes: int) -> z3.Solver:
    """holes + 1 pigeons in ``holes`` holes: unsat, and hard for z3 from about 10 holes."""
    solver = z3.Solver()
    p = [[z3.Bool(f"p{i}_{j}") for j in range(holes)] for i in range(holes + 1)]
    solver.add([z3.Or(row) for row in p])
    solver.add([z3.Or(z3.Not(p[i][j]), z3.Not(p[k][j])) for j in range(holes) for i in range(holes + 1)
                for k in range(i + 1, holes + 1)])
    return solver


def test_a_cpu_deadline_interrupts_z3_mid_check():
    """learn's budgets are CPU seconds of the solving thread; z3's own timeout is wall-clock, so
    traffic.refine.deadline interrupts the check from a watchdog on the thread's CPU clock."""
    solver = pigeonhole(11)
    began = time.thread_time()
    with bounded(solver, Deadline.after(0.2, cpu=True)):
        verdict = solver.check()
    used = time.thread_time() - began
    assert verdict == z3.unknown and solver.reason_unknown() == "interrupted"
    assert 0.2 <= used < 1.0, used
    with bounded(solver, Deadline.after(60, cpu=True)):  # no interrupt left over for the next check
        assert pigeonhole(4).check() == z3.unsat


@pytest.mark.parametrize("name", ["crossing", "merge"])
def test_one_step_less_is_unsat(name):
    scenario = load(f"models/traffic/{name}.yaml")
    p = find_plan(scenario)
    result = refine(scenario, p)
    tasks = car_tasks(scenario, p)
    assert result.status == "solved"
    steps = result.trajectory.steps
    solver = z3.Solver()
    solver.from_string(encode(tasks, scenario.params, steps - 1, scenario.params.timing_tolerance).script())
    assert solver.check() == z3.unsat


def again(extra_steps: int, objective: str = "first"):
    """The one-car line solved again with positions kept 1/2 away from 3 (traffic.refine.clearance)."""
    scenario = line(5, ["{id: A, path: P, start: 0, goal: 5}"], UNIT)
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


def test_anytime_refinement_follows_the_plans_timeline_sped_up():
    """refine_anytime (what `traffic solve --timeout` does with the best plan at its limit): every plan
    event at plan time t happens between t / s and t / s + tolerance (s: the speed-up, the fastest of
    speed_ups that has a solution), on a trajectory the validator accepts."""
    scenario = load("models/traffic/four_way.yaml")
    plan = find_plan(scenario)
    result = refine_anytime(scenario, plan)
    assert result.status == "solved" and validate(scenario, result.trajectory) == []
    speed_up, dt = result.attempts[-1].speed_up, scenario.params.time_step
    assert speed_up == F(9, 4) and [a.result for a in result.attempts] == ["sat"]
    for task in car_tasks(scenario, plan):
        p = result.trajectory.positions[task.id]
        for at, when in task.events:
            assert all(p[k] <= at for k in range(len(p)) if k * dt < when / speed_up)
            assert p[min(len(p) - 1, floor((when / speed_up + result.tolerance) / dt))] >= at
    assert speed_ups(scenario.params) == (F(9, 4), F(11, 6), F(17, 12), 1)
    assert speed_ups(replace(scenario.params, max_speed=F(1))) == (1,)
