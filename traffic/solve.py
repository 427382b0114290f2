"""End to end (paper, sections 4 and 5): compile, time-optimal plan, refinement, validation.

What ``traffic solve`` runs (its command line: :mod:`traffic.cli`). Status ``solved`` (exit 0),
``infeasible`` (exit 1: no refinement of the optimal plan within the episode limit, or no plan and
no trajectory of the free crossing order either, below), ``timeout`` (exit 3), ``invalid`` (exit 70:
the plan or the trajectory failed its independent checker, a bug). The JSON form is a documented
contract (docs/traffic.md, "Solve JSON").

*No plan* (the plan search proves that the automata have none): the abstraction is conservative
(its point controllers let one car pass a point at a time, e apart, where rule 2 only asks the two
cars' distances to sum to e; docs/traffic.md, "Semantics", point 8), so a safe motion may exist
without a plan. :func:`solve` then runs the refinement with the crossing order left free
(:func:`traffic.refine.free_order_trajectory`, no plan, every car at its goal by the episode limit)
in the time left; a trajectory it finds is validated like any other and makes the status
``solved`` (with no plan: ``plan_time`` null). Only when it finds none is the answer ``infeasible``.

*Anytime* (``anytime=True``, what ``traffic solve --timeout`` does): the plan search gets at most
:data:`PLAN_SHARE` of the time limit, and when it stops at the limit with a plan, that best plan (not
proven optimal) is checked, refined in the time left (:func:`traffic.refine.refine_anytime`: a
trajectory that follows the plan's timeline, not the fewest steps) and validated like an optimal one. The status
stays ``timeout`` (exit 3: nothing is proven), with a validated trajectory. Refining a plan that is
not optimal and failing proves nothing either: that is ``timeout`` too, never ``infeasible``.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, fields, replace
from fractions import Fraction
from typing import Any

from swa.check import Stats
from swa.console import EXIT_INTERNAL, EXIT_LIMIT, EXIT_NEGATIVE, EXIT_OK
from traffic.plan import Plan, find_plan, plan_problems
from traffic.plan import to_json as plan_json
from traffic.plan import to_text as plan_text
from traffic.refine import Refinement, free_order_trajectory, refine, refine_anytime
from traffic.refine.bounds import lower_bound
from traffic.refine.deadline import Deadline
from traffic.refine.tasks import car_tasks
from traffic.scenario import Scenario
from traffic.trajectory import Trajectory
from traffic.validate import Violation, validate

EXIT = {"solved": EXIT_OK, "infeasible": EXIT_NEGATIVE, "timeout": EXIT_LIMIT, "invalid": EXIT_INTERNAL}

PLAN_SHARE = 0.5
"""The share of an anytime run's time limit the plan search may take; the refinement gets the rest."""


@dataclass(frozen=True)
class Solution:
    status: str
    """``solved``, ``infeasible``, ``timeout`` or ``invalid`` (see the module docstring); ``refined``
    only from :func:`plan_and_refine`: a trajectory not yet validated (no exit code). A ``timeout``
    may carry a validated trajectory of the best plan found (anytime): then :attr:`validated`."""
    scenario: Scenario
    plan: Plan
    refinement: Refinement | None
    problems: tuple[str, ...]
    """What the plan checker or the validator found wrong (empty unless ``invalid``)."""
    violations: tuple[Violation, ...]
    plan_seconds: float
    validate_seconds: float

    @property
    def trajectory(self) -> Trajectory | None:
        return self.refinement.trajectory if self.refinement is not None else None

    @property
    def exit_code(self) -> int:
        return EXIT[self.status]

    @property
    def validated(self) -> bool:
        """A trajectory that passed the validator: ``solved``, or ``timeout`` with the best plan's."""
        return self.status in ("solved", "timeout") and self.trajectory is not None


def solve(scenario: Scenario, *, algorithm: str = "dfs", timeout: float | None = None, max_states: int | None = None,
          margin: Fraction = Fraction(0), progress: Callable[[Stats], None] | None = None,
          phase: Callable[[str], None] | None = None, anytime: bool = False, cpu_time: bool = False,
          queues: str = "tight") -> Solution:
    """The pipeline: :func:`plan_and_refine` (same arguments), with no plan the free crossing order
    (module docstring), then the independent validator on the trajectory (status ``solved``, or
    ``timeout`` for the best plan of an anytime run, or ``invalid``)."""
    deadline = Deadline.after(timeout, cpu_time)
    solution = plan_and_refine(scenario, algorithm=algorithm, timeout=timeout, max_states=max_states, margin=margin,
                               progress=progress, phase=phase, anytime=anytime, cpu_time=cpu_time, queues=queues)
    if solution.status == "infeasible" and solution.plan.status == "unreachable":
        solution = _free_order(solution, deadline, phase)
    if solution.status != "refined":
        return solution
    if phase is not None:
        phase("refined; validating")
    began = time.perf_counter()
    violations = tuple(validate(scenario, solution.trajectory))
    validate_s = time.perf_counter() - began
    status = "invalid" if violations else "timeout" if solution.plan.status == "limit" else "solved"
    return replace(solution, status=status, problems=tuple(map(str, violations)), violations=violations,
                   validate_seconds=validate_s)


def _free_order(solution: Solution, deadline: Deadline | None, phase: Callable[[str], None] | None) -> Solution:
    """A solution without a plan: the free crossing order's trajectory within the time left (status
    ``refined``), or ``solution`` itself when z3 finds none (module docstring)."""
    scenario = solution.scenario
    left = None if deadline is None else deadline.left()
    if left is not None and left <= 0:
        return solution
    if phase is not None:
        phase("no plan; refining with the crossing order free")
    began = time.perf_counter()
    trajectory = free_order_trajectory(scenario, scenario.params.episode_steps, left,
                                       cpu_time=deadline is not None and deadline.cpu)
    if trajectory is None:
        return solution
    bound = lower_bound(car_tasks(scenario, None), scenario.params)
    refinement = Refinement("solved", trajectory, None, bound, (), 0.0, time.perf_counter() - began)
    return replace(solution, status="refined", refinement=refinement)


def plan_and_refine(scenario: Scenario, *, algorithm: str = "dfs", timeout: float | None = None,
                    max_states: int | None = None, margin: Fraction = Fraction(0),
                    progress: Callable[[Stats], None] | None = None, phase: Callable[[str], None] | None = None,
                    anytime: bool = False, cpu_time: bool = False, queues: str = "tight") -> Solution:
    """The pipeline up to the validator: the plan, its check, its refinement (status ``refined``
    when it has a trajectory, for a caller that validates the trajectory it keeps, e.g. one solved
    again: learn.data.solver). ``timeout`` (seconds) covers plan and refinement together:
    wall-clock seconds, or CPU seconds of the calling thread with ``cpu_time``
    (:mod:`traffic.refine.deadline`); ``max_states`` bounds the plan search.
    ``progress`` gets the plan search's statistics (``swa.check``), ``phase`` the name of each later
    phase as it starts. On a timeout in the plan search the solution keeps the best plan found
    (``plan.status`` ``limit``): unrefined, or with ``anytime`` refined (the module docstring).
    ``queues``: how lanes count their cars (:data:`traffic.plan.QUEUES`, :func:`traffic.plan.find_plan`)."""
    began, deadline = time.perf_counter(), Deadline.after(timeout, cpu_time)
    plan_timeout = timeout * PLAN_SHARE if anytime and timeout is not None else timeout
    plan = find_plan(scenario, algorithm=algorithm, timeout=plan_timeout, max_states=max_states, progress=progress,
                     cpu_time=cpu_time, queues=queues)
    plan_s = time.perf_counter() - began
    problems = tuple(plan_problems(scenario, plan)) if plan.cars else ()
    if problems:
        return Solution("invalid", scenario, plan, None, problems, (), plan_s, 0)
    best_at_limit = anytime and plan.status == "limit" and bool(plan.cars)
    if plan.status != "reached" and not best_at_limit:
        return Solution("timeout" if plan.status == "limit" else "infeasible", scenario, plan, None, (), (), plan_s, 0)
    left = None if deadline is None else max(0.001, deadline.left())
    if phase is not None:
        found = "best plan at the limit" if best_at_limit else "plan found"
        phase(f"{found} ({plan.stats.states_explored} states); refining with z3")
    refiner = refine_anytime if best_at_limit else refine
    refinement = refiner(scenario, plan, margin=margin, timeout=left, cpu_time=cpu_time)
    status = "refined" if refinement.trajectory is not None else "timeout" if best_at_limit else refinement.status
    return Solution(status, scenario, plan, refinement, (), (), plan_s, 0)


# --- output --------------------------------------------------------------------------------------


def _exact(value: Fraction | None) -> str | None:
    return None if value is None else str(value)


def path_sections(scenario: Scenario, car_id: str) -> list[dict[str, str]]:
    """The car's path as the YAML's sections, in driving order (``from`` -> ``to``)."""
    out = []
    for step in scenario.path(scenario.car(car_id).path).steps:
        sec = scenario.section(step.section)
        ends = (sec.start, sec.end) if step.forward else (sec.end, sec.start)
        out.append({"section": sec.name, "from": ends[0], "to": ends[1], "length": str(sec.length)})
    return out


def to_json(solution: Solution) -> dict[str, Any]:
    """The documented contract; numbers are exact rationals as strings (``"53033/1250"``)."""
    sc, ref, traj = solution.scenario, solution.refinement, solution.trajectory
    params: dict[str, Any] = {f.name: getattr(sc.params, f.name) for f in fields(sc.params)}
    params = {k: v if isinstance(v, int) else str(v) for k, v in params.items()}
    if traj is not None:
        params["timing_tolerance"] = _exact(ref.tolerance)
    return {
        "status": solution.status,
        "steps": None if traj is None else traj.steps,
        "parameters": params,
        "plan_time": _exact(solution.plan.time),
        "plan_proven_optimal": solution.plan.proven_optimal,
        "plan": plan_json(solution.plan),
        "cars": [
            {
                "id": car.id,
                "path": path_sections(sc, car.id),
                "start": str(car.start),
                "goal": str(car.goal),
                "positions": [] if traj is None else [str(p) for p in traj.positions[car.id]],
                "speeds": [] if traj is None else [str(v) for v in traj.speeds[car.id]],
            }
            for car in sc.cars
        ],
        "valid": solution.validated,
        "problems": list(solution.problems),
        "stats": {
            "plan_seconds": round(solution.plan_seconds, 6),
            "refine_seconds": None if ref is None else round(ref.encode_seconds + ref.solve_seconds, 6),
            "encode_seconds": None if ref is None else round(ref.encode_seconds, 6),
            "z3_seconds": None if ref is None else round(ref.solve_seconds, 6),
            "validate_seconds": round(solution.validate_seconds, 6),
            "lower_bound": None if ref is None else ref.lower_bound,
            "horizons_tried": [] if ref is None else [
                {"tolerance": _exact(a.tolerance), "horizon": a.horizon, "result": a.result,
                 "seconds": round(a.seconds, 6), "speed_up": _exact(a.speed_up)}
                for a in ref.attempts
            ],
        },
    }


def _num(value: Fraction) -> str:
    return str(value) if value.denominator == 1 else f"{float(value):.2f}"


def to_text(solution: Solution) -> str:
    """A summary, then per step the position (and speed) of every car; exact values: ``--json``."""
    sc, ref, traj = solution.scenario, solution.refinement, solution.trajectory
    plan = "no plan" if solution.plan.time is None else f"plan time {_num(solution.plan.time)}"
    if solution.plan.time is None and traj is not None:
        plan = "no plan (the crossing order chosen by z3, docs/traffic.md)"
    if solution.plan.status == "limit" and solution.plan.time is not None:
        plan += " (best found, NOT proven optimal)"
    timing = f"{solution.plan_seconds:.2f} s plan"
    if ref is not None:
        tried = ", ".join(f"{a.horizon}:{a.result}" for a in ref.attempts)
        timing += f", {ref.encode_seconds + ref.solve_seconds:.2f} s refinement " + (
            f"(horizons {tried})" if tried else "(the free crossing order)")
    if not solution.validated:
        what = {"infeasible": "no refinement of the optimal plan within the episode limit" if solution.plan.cars
                else "no plan, and no trajectory of the free crossing order within the episode limit",
                "timeout": "time limit hit", "invalid": "INTERNAL ERROR: a check failed"}[solution.status]
        text = f"{solution.status}: {what}; {plan}; {timing}\n"
        if solution.plan.status == "limit" and solution.plan.cars:
            refined = "unrefined" if traj is None else "its trajectory failed the validator"
            text += f"the best plan found before the limit ({refined}):\n" + plan_text(solution.plan)
        return text
    tolerance = "dropped" if ref.tolerance is None else _num(ref.tolerance)
    verdict = "solved" if solution.status == "solved" else "timeout: the best plan found, refined"
    lines = [
        f"{verdict}: {traj.steps} steps of {_num(traj.time_step)} ({_num(traj.steps * traj.time_step)} time units);"
        f" {plan}; timing tolerance {tolerance}; {timing}",
        "validated: rules of section 2 at every instant, speed and acceleration bounds, initial state, goals",
        "position (speed) of each car per step; a car at its goal has left the road (--)",
    ]
    ids = [c.id for c in sc.cars]
    lines.append(f"{'step':>4} {'time':>6}  " + " ".join(f"{'car ' + c:>13}" for c in ids))
    for k in range(traj.steps + 1):
        cells = []
        for car in sc.cars:
            p, v = traj.positions[car.id][k], traj.speeds[car.id][k]
            arrived = k > 0 and traj.positions[car.id][k - 1] >= car.goal
            cells.append(f"{'--':>13}" if arrived else f"{float(p):7.2f} ({float(v):.2f})")
        lines.append(f"{k:>4} {_num(k * traj.time_step):>6}  " + " ".join(cells))
    return "\n".join(lines) + "\n"
