"""The refinement's search (paper, section 5): the fewest steps of a refinement of the plan.

The horizon is searched from a kinematic lower bound (the paper's advice, instead of z3's
optimiser; bisection once a solution bounds it from above); when a tolerance admits no solution up
to its largest useful horizon, it is relaxed (:func:`tolerances`), up to no timing constraint at
all and a horizon of ``episode_steps``. Details and deviations: docs/traffic.md, "Refinement".
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from fractions import Fraction
from functools import partial
from math import floor

import z3

from traffic.params import Params
from traffic.plan import Plan
from traffic.refine.bounds import lower_bound
from traffic.refine.checks import Attempt, check_horizon
from traffic.refine.deadline import Deadline
from traffic.refine.encoding import Encoding, encode, trajectory_of
from traffic.refine.tasks import CarTask, car_tasks
from traffic.scenario import Scenario
from traffic.trajectory import Trajectory


def tolerances(params: Params) -> tuple[Fraction | None, ...]:
    """The relaxation schedule: the given tolerance, twice and four times it (one and two steps'
    worth when it is 0), then no approximate timing at all (None)."""
    base = params.timing_tolerance or params.time_step
    levels = (params.timing_tolerance, 2 * base, 4 * base)
    return (*dict.fromkeys(levels), None)


def horizon_cap(tasks: tuple[CarTask, ...], params: Params, tolerance: Fraction | None) -> int:
    """The largest useful horizon: beyond it, approximate timing already forces every goal."""
    if tolerance is None:
        return params.episode_steps
    forced = max(floor((t.events[-1][1] + tolerance) / params.time_step) for t in tasks)
    return min(params.episode_steps, forced)


@dataclass(frozen=True)
class Refinement:
    status: str
    """``solved``, ``infeasible`` (no refinement of this plan within the episode limit) or ``timeout``."""
    trajectory: Trajectory | None
    tolerance: Fraction | None
    """The approximate-timing tolerance of the solution (None: dropped)."""
    lower_bound: int
    attempts: tuple[Attempt, ...]
    encode_seconds: float
    """Python time spent building constraints."""
    solve_seconds: float
    """Time spent inside z3."""


def refine(scenario: Scenario, plan: Plan, *, margin: Fraction = Fraction(0),
           timeout: float | None = None, cpu_time: bool = False) -> Refinement:
    """The fastest refinement of ``plan`` at the first tolerance of :func:`tolerances` that has one.

    When the given tolerance has none, one check of the loosest problem (no approximate timing, the
    episode limit) tells whether relaxing can help at all: every tighter problem implies it, so
    ``unsat`` there proves the plan infeasible at once. ``timeout``: wall-clock seconds, or CPU
    seconds of the calling thread with ``cpu_time`` (:mod:`traffic.refine.deadline`)."""
    params = scenario.params
    tasks = car_tasks(scenario, plan)
    bound = lower_bound(tasks, params)
    deadline = Deadline.after(timeout, cpu_time)
    attempts: list[Attempt] = []
    encode_s = 0.0
    status, trajectory, tolerance = "infeasible", None, None

    def solver_for(tolerance: Fraction | None, cap: int) -> tuple[z3.Solver, Encoding]:
        nonlocal encode_s
        began = time.perf_counter()
        enc = encode(tasks, params, cap, tolerance, margin)
        solver = solver_of(enc)
        encode_s += time.perf_counter() - began
        return solver, enc

    levels = tolerances(params)
    for tolerance in levels:
        cap = horizon_cap(tasks, params, tolerance)
        if cap < bound:
            continue
        status, trajectory = _search(partial(solver_for, tolerance), cap, bound, deadline, attempts, params.time_step)
        if status != "infeasible" or tolerance is None:
            break
        if tolerance == levels[0] and params.episode_steps >= bound:
            loosest, enc = solver_for(None, params.episode_steps)
            attempts.append(check_horizon(loosest, enc, bound, deadline))  # first: z3 learns from it for the next
            if attempts[-1].result == "unsat" and params.episode_steps > bound:  # equal: that was the limit
                attempts.append(check_horizon(loosest, enc, params.episode_steps, deadline))
            if attempts[-1].result != "sat":
                status = "timeout" if attempts[-1].result == "unknown" else "infeasible"
                break
    return Refinement(status, trajectory, tolerance if trajectory else None, bound, tuple(attempts), encode_s,
                      sum(a.seconds for a in attempts))


def refine_anytime(scenario: Scenario, plan: Plan, *, margin: Fraction = Fraction(0),
                   timeout: float | None = None, cpu_time: bool = False) -> Refinement:
    """A refinement of a plan that is not proven optimal (``traffic solve --timeout``'s best plan at
    the limit): *a* trajectory fast, not the fewest steps (whose search does not finish on large
    plans: docs/traffic.md, "Size limits").

    The plan's timeline is followed, sped up: its events at plan time ``t`` happen at ``t / s`` for a
    speed-up ``s`` from ``max_speed / nominal_speed`` down to 1 (:func:`speed_ups`). Replayed ``s``
    times faster, the plan's motions keep every configuration of the cars, so the rules of section 2
    hold along them as along the plan; the refinement tracks that timeline within the acceleration
    bounds: no event before ``t / s`` (``early`` 0 of :func:`traffic.refine.encoding.encode`, which
    also keeps the problem small: two cars that pass a place far apart in time get no constraint
    there) and none later than ``t / s + tolerance`` (so at most ``t + tolerance``: the paper's
    approximate timing holds as for :func:`refine`). One check per (tolerance, speed-up) at the
    largest useful horizon, the tolerances of :func:`tolerances` in order and for each the fastest
    speed-up first; z3's first model, cut at the first step with every car at its goal. Status
    ``infeasible`` here proves nothing about the plan (the restriction may be what rules it out)."""
    params = scenario.params
    tasks = car_tasks(scenario, plan)
    deadline = Deadline.after(timeout, cpu_time)
    attempts: list[Attempt] = []
    encode_s, status, trajectory, tolerance = 0.0, "infeasible", None, None
    for tolerance, speed_up in ((t, s) for t in tolerances(params) for s in speed_ups(params)):
        began = time.perf_counter()
        timeline = tuple(replace(t, events=tuple((at, when / speed_up) for at, when in t.events)) for t in tasks)
        enc = encode(timeline, params, horizon_cap(timeline, params, tolerance), tolerance, margin, early=Fraction(0))
        solver = solver_of(enc)
        encode_s += time.perf_counter() - began
        attempts.append(replace(check_horizon(solver, enc, enc.horizon, deadline), speed_up=speed_up))
        if attempts[-1].result != "unsat":
            status = "solved" if attempts[-1].result == "sat" else "timeout"
            trajectory = trajectory_of(enc, solver.model(), params.time_step) if status == "solved" else None
            break
    return Refinement(status, trajectory, tolerance if trajectory else None, lower_bound(tasks, params),
                      tuple(attempts), encode_s, sum(a.seconds for a in attempts))


def solver_of(enc: Encoding) -> z3.Solver:
    """A z3 solver holding ``enc``'s problem (parsed from its SMT-LIB text)."""
    solver = z3.Solver()
    solver.from_string(enc.script())
    return solver


def speed_ups(params: Params) -> tuple[Fraction, ...]:
    """The speed-ups of :func:`refine_anytime`, fastest first: ``max_speed / nominal_speed`` (at least
    1), then two thirds and one third of the way down to 1, then 1."""
    top = max(Fraction(1), params.max_speed / params.nominal_speed)
    return tuple(dict.fromkeys(1 + (top - 1) * Fraction(k, 3) for k in (3, 2, 1, 0)))


def _search(solver_for, cap: int, bound: int, deadline: Deadline | None, attempts: list[Attempt],
            time_step: Fraction) -> tuple[str, Trajectory | None]:
    """The fewest steps from ``bound`` up to ``cap``. The bound first, then one step more (together
    the answer of most instances: docs/benchmarks.md, refinement), on the problem encoded up to
    ``bound + 1`` only (smaller, so faster to parse and to check; a solution there is one of the
    larger problem: the steps after it only hold cars at their goals or beyond); if both are
    unsat, the problem up to ``cap``, checked at ``cap``: unsat there means no horizon helps (relax
    at once), sat gives a model whose arrival step bounds the answer from above; then bisection
    between the two, which finds the same minimal horizon as the paper's linear search (a
    solution at N is one at N + 1: cars at their goals stay there) with fewer checks.
    ``solver_for(horizon)`` builds a solver and its encoding."""
    solver, enc = solver_for(min(cap, bound + 1))

    def check(horizon: int) -> str:
        attempts.append(check_horizon(solver, enc, horizon, deadline))
        return attempts[-1].result

    for horizon in (bound, bound + 1):
        verdict = check(horizon)
        if verdict == "sat":
            return "solved", trajectory_of(enc, solver.model(), time_step)
        if verdict == "unknown" or horizon == cap:
            return ("timeout" if verdict == "unknown" else "infeasible"), None
    solver, enc = solver_for(cap)
    verdict = check(cap)
    if verdict != "sat":
        return ("timeout" if verdict == "unknown" else "infeasible"), None
    best = trajectory_of(enc, solver.model(), time_step)
    low = bound + 1  # unsat
    while best.steps - low > 1:
        middle = (low + best.steps) // 2
        verdict = check(middle)
        if verdict == "unknown":
            return "timeout", None
        if verdict == "sat":
            best = trajectory_of(enc, solver.model(), time_step)
        else:
            low = middle
    return "solved", best
