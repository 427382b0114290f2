"""The refinement's problem again, with positions kept clear of given boundaries (paper, section 5;
docs/dataset.md, "Float rounding").

A refinement is exact; a float replay of it (the MDP of appendix D) drifts by a little, and a car
exactly on a boundary where other rules apply, or exactly at its goal, could land on the other
side. :func:`refine_with_clearance` solves the refinement's problem again at the tolerance it was
solved at, with every position after step 1 (fixed by the initial state) at least ``clearance``
away from each boundary of its car, at the refinement's horizon, else up to ``extra_steps`` later,
and returns the model of an objective (:data:`traffic.refine.objectives.OBJECTIVES`).
"""

from __future__ import annotations

from collections.abc import Mapping
from fractions import Fraction

import z3

from traffic.plan import Plan
from traffic.refine.deadline import Deadline, bounded
from traffic.refine.encoding import encode, trajectory_of
from traffic.refine.horizon import Refinement
from traffic.refine.objectives import OBJECTIVES, chosen, goal_at
from traffic.refine.tasks import car_tasks
from traffic.refine.terms import num
from traffic.scenario import Scenario
from traffic.trajectory import Trajectory


def refine_with_clearance(scenario: Scenario, plan: Plan, refinement: Refinement, *, margin: Fraction,
                          boundaries: Mapping[str, tuple[Fraction, ...]], clearance: Fraction, extra_steps: int,
                          objective: str, timeout: float, cpu_time: bool = False) -> tuple[Trajectory | None, str]:
    """The trajectory of ``objective``'s model (one of :data:`~traffic.refine.objectives.OBJECTIVES`)
    of the problem of ``refinement`` (a solved refinement of ``plan`` with security distance plus
    ``margin``) with every position after step 1 of each car outside ``(b - clearance, b +
    clearance)`` for each of its ``boundaries`` b, at the refinement's horizon, else the first of the
    ``extra_steps`` steps after it (within the episode limit) that has one; and the last verdict
    (``sat``, ``unsat``: none, ``unknown``: out of the ``timeout`` seconds, wall-clock or CPU
    seconds of the calling thread with ``cpu_time``). ``slack`` solves the slack encoding with a
    largest slack of the security distance."""
    if objective not in OBJECTIVES:
        raise ValueError(f"objective {objective!r}: expected one of {', '.join(OBJECTIVES)}")
    deadline = Deadline.after(timeout, cpu_time)
    params, steps = scenario.params, refinement.trajectory.steps
    horizon = min(params.episode_steps, steps + extra_steps)
    enc = encode(car_tasks(scenario, plan), params, horizon, refinement.tolerance, margin,
                 slack=params.security_distance if objective == "slack" else None)
    solver = z3.Solver()
    clear = []
    for car, cuts in boundaries.items():
        for term in enc.positions[car][2:]:  # p[1] = p[0] + dt * v[0] is fixed by the initial state
            clear += [f"(assert (or (<= {term} {num(b - clearance)}) (>= {term} {num(b + clearance)})))" for b in cuts]
    solver.from_string(enc.script() + "\n".join(clear))
    verdict = "unsat"
    for k in range(steps, horizon + 1):
        if deadline.left() <= 0:
            return None, "unknown"
        with bounded(solver, deadline):
            verdict = str(solver.check(goal_at(enc, k)))
        if verdict == "sat":
            model = chosen(objective, solver, enc, k, solver.model(), deadline)
            return trajectory_of(enc, model, params.time_step), verdict
        if verdict == "unknown":
            break
    return None, verdict
