"""Refinement of the high-level plan into piecewise-constant speeds, with z3 (paper, section 5).

Time is cut into steps of ``time_step`` (dt) time units. Per car and step ``k`` a real speed
``v[k]`` (held from step k to k + 1) and a position ``p[k]`` (distance from the first node of the
car's path), defined by ``p[k + 1] = p[k] + dt * v[k]``: exactly the MDP step of appendix D.
``p[0]`` is the car's start, ``v[0]`` its initial speed (0 when none is given). Constraints:

* speed and acceleration: ``0 <= v[k] <= max_speed``, ``v[k] - dec*dt <= v[k+1] <= v[k] + acc*dt``;
* goal: every car at or past its goal at the horizon; a car that reaches its goal leaves the road
  (as in the MDP) and no longer constrains anybody;
* approximate timing: a plan event (entering a piece at time t, reaching the goal) happens at the
  latest at step ``floor((t + tolerance) / dt)``;
* the three rules of section 2 on the scenario's sections, between every two cars whose routes
  share a section or a node, ordered by the plan (who enters a shared section first):
  rule 1 (same section and direction): the first stays ``gap`` ahead, enters and leaves first;
  rule 3 (opposite directions): the second may enter only once the first has left;
  rule 2 (sections meeting at a node): the two distances to the node add up to ``gap``;
  ``gap = security_distance + margin``.

Constraints are written only for the steps where both cars can be there: from the first step the
car can reach the place when accelerating as hard as allowed, to the step by which approximate
timing forces it to have passed. The horizon is searched linearly from a kinematic lower bound
(the paper's advice, instead of z3's optimiser); when a tolerance admits no solution up to its
largest useful horizon, it is relaxed (``tolerances``), up to no timing constraint at all and a
horizon of ``episode_steps``. Details and deviations: docs/traffic.md, "Refinement".
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from fractions import Fraction
from functools import cache
from itertools import combinations
from math import floor

import z3

from traffic.network import subdivide
from traffic.params import Params
from traffic.plan import Plan
from traffic.scenario import Car, Scenario
from traffic.trajectory import Trajectory


@dataclass(frozen=True)
class Stretch:
    """A scenario section on a car's route, in path coordinates (section 2, directed section)."""

    section: str
    forward: bool
    entry: Fraction
    """Path position of the node where the car enters the section."""
    exit: Fraction
    entry_node: str
    exit_node: str


@dataclass(frozen=True)
class CarTask:
    """What the refinement needs of one car: its kinematic start, route and plan events."""

    id: str
    start: Fraction
    goal: Fraction
    speed: Fraction
    stretches: tuple[Stretch, ...]
    events: tuple[tuple[Fraction, Fraction], ...]
    """(path position, plan time) of the important events: entering each piece, reaching the goal."""
    entered: tuple[Fraction, ...]
    """Per stretch, the plan time the car gets on it (0 when it starts on it)."""

    def occupies(self, s: Stretch) -> tuple[Fraction, Fraction]:
        """``[lo, hi)``: the positions at which the car is on ``s`` (it leaves the road at its goal)."""
        return max(s.entry, self.start), min(s.exit, self.goal)


def route(scenario: Scenario, car: Car) -> tuple[Stretch, ...]:
    """The sections of the car's path that it drives between its start and its goal."""
    out = []
    offset = Fraction(0)
    for step in scenario.path(car.path).steps:
        sec = scenario.section(step.section)
        ends = (sec.start, sec.end) if step.forward else (sec.end, sec.start)
        if offset + sec.length > car.start and offset < car.goal:
            out.append(Stretch(sec.name, step.forward, offset, offset + sec.length, *ends))
        offset += sec.length
    return tuple(out)


def car_tasks(scenario: Scenario, plan: Plan) -> tuple[CarTask, ...]:
    """Per car of the scenario, its route and the plan's events in path coordinates."""
    network = subdivide(scenario)
    section_of = {p.name: p.section for p in network.pieces}
    plans = {c.id: c for c in plan.cars}
    tasks = []
    for car in scenario.cars:
        legs, events = network.routes[car.id], plans[car.id].events
        first_on: dict[str, Fraction] = {}
        for leg, event in zip(legs, events, strict=True):
            first_on.setdefault(section_of[leg.piece], event.enter)
        stretches = route(scenario, car)
        entered = tuple(Fraction(0) if s.entry <= car.start else first_on[s.section] for s in stretches)
        timed = [(car.start + leg.offset, event.enter) for leg, event in zip(legs, events, strict=True)]
        timed.append((car.goal, events[-1].leave))
        tasks.append(CarTask(car.id, car.start, car.goal, car.speed or Fraction(0), stretches,
                             tuple((pos, t) for pos, t in timed if pos > car.start), entered))
    return tuple(tasks)


# --- kinematic bounds ------------------------------------------------------------------------


def fastest(start: Fraction, speed: Fraction, params: Params, steps: int) -> tuple[Fraction, ...]:
    """Positions ``p[0..steps]`` when accelerating as hard as allowed: an upper bound of any trajectory."""
    out = [start]
    for _ in range(steps):
        out.append(out[-1] + params.time_step * speed)
        speed = min(params.max_speed, speed + params.max_acceleration * params.time_step)
    return tuple(out)


def min_steps(task: CarTask, params: Params) -> int:
    """The fewest steps that bring the car from its start to its goal, alone on the road (counted up to
    one past the episode limit: beyond it no horizon is tried, and a long road would take ages)."""
    steps, position, speed = 0, task.start, task.speed
    while position < task.goal and steps <= params.episode_steps:
        position += params.time_step * speed
        speed = min(params.max_speed, speed + params.max_acceleration * params.time_step)
        steps += 1
    return steps


def lower_bound(tasks: tuple[CarTask, ...], params: Params) -> int:
    return max(min_steps(t, params) for t in tasks)


def deadlines(task: CarTask, params: Params, tolerance: Fraction | None,
              horizon: int) -> tuple[tuple[Fraction, int], ...]:
    """(position, step by which the car is at or past it): approximate timing, and the goal at the horizon."""
    timed = () if tolerance is None else tuple(
        (pos, floor((t + tolerance) / params.time_step)) for pos, t in task.events
    )
    return tuple((pos, k) for pos, k in timed if k < horizon) + ((task.goal, horizon),)


@dataclass(frozen=True)
class Reach:
    """When a car can be where: the earliest step it can reach a position, the step it must pass it."""

    fastest: tuple[Fraction, ...]
    deadlines: tuple[tuple[Fraction, int], ...]

    def earliest(self, position: Fraction) -> int:
        return next((k for k, p in enumerate(self.fastest) if p >= position), len(self.fastest))

    def latest(self, position: Fraction) -> int:
        """The step by which the car is at or past ``position`` (it can be before it only earlier)."""
        return min(k for pos, k in self.deadlines if pos >= position)


# --- the encoding (SMT-LIB 2 text: building it is far faster than z3's Python objects) ---------


@cache
def num(value: Fraction) -> str:
    """An exact SMT-LIB real numeral."""
    if value < 0:
        return f"(- {num(-value)})"
    return f"{value.numerator}.0" if value.denominator == 1 else f"(/ {value.numerator}.0 {value.denominator}.0)"


@dataclass(frozen=True)
class Encoding:
    """The SMT problem for one horizon and tolerance: every car at its goal by step ``horizon``.

    ``positions[c][k]`` and ``speeds[c][k]`` are SMT-LIB terms: numerals at step 0, the declared
    real variables ``p.<car>.<k>`` and ``v.<car>.<k>`` after.
    """

    horizon: int
    tolerance: Fraction | None
    positions: dict[str, tuple[str, ...]]
    speeds: dict[str, tuple[str, ...]]
    assertions: tuple[str, ...]
    goals: dict[str, Fraction]
    initial: dict[str, tuple[Fraction, Fraction]]
    """Car -> (start, initial speed): the values of the step-0 numerals."""

    def at_goal(self, steps: int) -> str:
        """Every car at or past its goal at step ``steps`` (<= horizon)."""
        return "(and " + " ".join(f"(>= {self.positions[c][steps]} {num(g)})" for c, g in self.goals.items()) + ")"

    def script(self) -> str:
        """Declarations and assertions (no ``check-sat``)."""
        names = [t for terms in (*self.positions.values(), *self.speeds.values()) for t in terms[1:]]
        lines = [f"(declare-fun {n} () Real)" for n in names]
        lines += [f"(assert {a})" for a in self.assertions]
        return "\n".join(lines) + "\n"


def encode(tasks: tuple[CarTask, ...], params: Params, horizon: int, tolerance: Fraction | None,
           margin: Fraction = Fraction(0)) -> Encoding:
    """Section 5's constraints for ``horizon`` steps (see the module docstring)."""
    dt = params.time_step
    up, down, top, step = (num(params.max_acceleration * dt), num(params.max_deceleration * dt),
                           num(params.max_speed), num(dt))
    out: list[str] = []
    positions: dict[str, tuple[str, ...]] = {}
    speeds: dict[str, tuple[str, ...]] = {}
    reach: dict[str, Reach] = {}
    for t in tasks:
        v = [num(t.speed), *(f"v.{t.id}.{k}" for k in range(1, horizon + 1))]
        p = [num(t.start), *(f"p.{t.id}.{k}" for k in range(1, horizon + 1))]
        for k in range(1, horizon + 1):
            out += [f"(<= 0.0 {v[k]} {top})", f"(<= (- {v[k]} {v[k - 1]}) {up})", f"(<= (- {v[k - 1]} {v[k]}) {down})",
                    f"(= {p[k]} (+ {p[k - 1]} (* {step} {v[k - 1]})))"]
        reach[t.id] = Reach(fastest(t.start, t.speed, params, horizon), deadlines(t, params, tolerance, horizon))
        out += [f"(>= {p[k]} {num(pos)})" for pos, k in reach[t.id].deadlines]
        positions[t.id], speeds[t.id] = tuple(p), tuple(v)
    gap = params.security_distance + margin
    for a, b in combinations(tasks, 2):
        out += _pair(a, b, reach, positions, gap)
    return Encoding(horizon, tolerance, positions, speeds, tuple(out), {t.id: t.goal for t in tasks},
                    {t.id: (t.start, t.speed) for t in tasks})


def _within(task: CarTask, p: str, lo: Fraction, hi: Fraction) -> str:
    """``lo <= p < hi``, dropping the lower bound when the car starts past it."""
    return f"(< {p} {num(hi)})" if lo <= task.start else f"(and (>= {p} {num(lo)}) (< {p} {num(hi)}))"


def _pair(a: CarTask, b: CarTask, reach: dict[str, Reach], pos: dict[str, tuple[str, ...]],
          gap: Fraction) -> list[str]:
    out: list[str] = []
    for ia, sa in enumerate(a.stretches):
        for ib, sb in enumerate(b.stretches):
            if sa.section == sb.section:
                (f, sf), (s, ss) = sorted(((a, ia), (b, ib)), key=lambda c: _arrival(*c))
                rule = _same_direction if sa.forward == sb.forward else _opposite
                out += rule(f, f.stretches[sf], s, s.stretches[ss], reach, pos, gap)
            else:
                for node in {sa.entry_node, sa.exit_node} & {sb.entry_node, sb.exit_node}:
                    out += _node(a, sa, b, sb, node, reach, pos, gap)
    return out


def _arrival(task: CarTask, index: int) -> tuple[Fraction, Fraction]:
    """Sort key of the cars on one section: plan time of getting on it, then the one ahead first."""
    s = task.stretches[index]
    return task.entered[index], -(max(s.entry, task.start) - s.entry)


def _steps(reach: dict[str, Reach], *spans: tuple[CarTask, Fraction, Fraction]) -> range:
    """Steps at which every car of ``spans`` (car, lo, hi) can be within its ``[lo, hi)``."""
    first = max(reach[t.id].earliest(lo) for t, lo, _ in spans)
    last = min(reach[t.id].latest(hi) for t, _, hi in spans)
    return range(first, last)


def _same_direction(f, sf, s, ss, reach, pos, gap) -> list[str]:
    """Rule 1: ``f`` (first on the section) stays ``gap`` ahead of ``s``; entries and exits in order."""
    out = []
    (flo, fhi), (slo, shi) = f.occupies(sf), s.occupies(ss)
    pf, ps = pos[f.id], pos[s.id]
    shift = num(gap + sf.entry - ss.entry)  # (pf - f's entry) - (ps - s's entry) >= gap
    for k in _steps(reach, (f, flo, fhi), (s, slo, shi)):
        both = f"(and {_within(f, pf[k], flo, fhi)} {_within(s, ps[k], slo, shi)})"
        out.append(f"(=> {both} (>= (- {pf[k]} {ps[k]}) {shift}))")
    if ss.entry > s.start and sf.entry > f.start:
        for k in range(reach[s.id].earliest(ss.entry), reach[f.id].latest(sf.entry)):
            out.append(f"(=> (>= {ps[k]} {num(ss.entry)}) (>= {pf[k]} {num(sf.entry)}))")
    if shi == ss.exit:
        for k in range(reach[s.id].earliest(shi), reach[f.id].latest(fhi)):
            out.append(f"(=> (>= {ps[k]} {num(shi)}) (>= {pf[k]} {num(fhi)}))")
    return out


def _opposite(f, sf, s, ss, reach, pos, gap) -> list[str]:
    """Rule 3: ``s`` gets on the section only once ``f`` has left it."""
    (_, fhi), (slo, _) = f.occupies(sf), s.occupies(ss)
    pf, ps = pos[f.id], pos[s.id]
    return [
        f"(=> (>= {ps[k]} {num(slo)}) (>= {pf[k]} {num(fhi)}))" if slo > s.start else f"(>= {pf[k]} {num(fhi)})"
        for k in range(reach[s.id].earliest(slo), reach[f.id].latest(fhi))
    ]


def _near(task: CarTask, s: Stretch, node: str, gap: Fraction) -> tuple[Fraction, Fraction, bool]:
    """``[lo, hi)`` where the car is on ``s`` less than ``gap`` from ``node``; whether node is the exit."""
    lo, hi = task.occupies(s)
    if node == s.exit_node:
        return max(lo, s.exit - gap), hi, True
    return lo, min(hi, s.entry + gap), False


def _node(a, sa, b, sb, node, reach, pos, gap) -> list[str]:
    """Rule 2: on two sections meeting at ``node``, the distances of the cars to it add up to ``gap``."""
    alo, ahi, a_exit = _near(a, sa, node, gap)
    blo, bhi, b_exit = _near(b, sb, node, gap)
    if alo >= ahi or blo >= bhi:
        return []
    pa, pb = pos[a.id], pos[b.id]
    # distance to the node: exit - p when the car drives towards it, p - entry when away from it
    const = (sa.exit if a_exit else -sa.entry) + (sb.exit if b_exit else -sb.entry)
    sign_a, sign_b = ("-" if a_exit else "+"), ("-" if b_exit else "+")
    out = []
    for k in _steps(reach, (a, alo, ahi), (b, blo, bhi)):
        both = f"(and {_within(a, pa[k], alo, ahi)} {_within(b, pb[k], blo, bhi)})"
        total = f"(+ {num(const)} ({sign_a} {pa[k]}) ({sign_b} {pb[k]}))"
        out.append(f"(=> {both} (>= {total} {num(gap)}))")
    return out


# --- the search ---------------------------------------------------------------------------------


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
class Attempt:
    tolerance: Fraction | None
    horizon: int
    result: str
    """``sat``, ``unsat`` or ``unknown`` (z3 gave up: time limit)."""
    seconds: float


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
           timeout: float | None = None) -> Refinement:
    """The fastest refinement of ``plan`` at the first tolerance of :func:`tolerances` that has one."""
    params = scenario.params
    tasks = car_tasks(scenario, plan)
    bound = lower_bound(tasks, params)
    deadline = None if timeout is None else time.monotonic() + timeout
    attempts: list[Attempt] = []
    encode_s = 0.0
    status, trajectory, tolerance = "infeasible", None, None
    for tolerance in tolerances(params):
        cap = horizon_cap(tasks, params, tolerance)
        if cap < bound:
            continue
        began = time.perf_counter()
        enc = encode(tasks, params, cap, tolerance, margin)
        solver = z3.Solver()
        solver.from_string(enc.script())
        encode_s += time.perf_counter() - began
        status, trajectory = _search(solver, enc, bound, deadline, attempts, params.time_step)
        if status != "infeasible":
            break
    return Refinement(status, trajectory, tolerance if trajectory else None, bound, tuple(attempts), encode_s,
                      sum(a.seconds for a in attempts))


def _search(solver: z3.Solver, enc: Encoding, bound: int, deadline: float | None, attempts: list[Attempt],
            time_step: Fraction) -> tuple[str, Trajectory | None]:
    """Linear search of the horizon from ``bound``. Right after the first unsat horizon, the cap is
    tried: unsat there means no horizon helps (relax at once); sat bounds the search from above."""
    def check(horizon: int) -> str:
        attempts.append(_check(solver, enc, horizon, deadline))
        return attempts[-1].result

    verdict = check(bound)
    if verdict == "sat":
        return "solved", _trajectory(enc, solver.model(), time_step)
    if verdict == "unknown" or bound == enc.horizon:
        return ("timeout" if verdict == "unknown" else "infeasible"), None
    verdict = check(enc.horizon)
    if verdict != "sat":
        return ("timeout" if verdict == "unknown" else "infeasible"), None
    best = _trajectory(enc, solver.model(), time_step)
    for horizon in range(bound + 1, best.steps):
        verdict = check(horizon)
        if verdict == "unknown":
            return "timeout", None
        if verdict == "sat":
            return "solved", _trajectory(enc, solver.model(), time_step)
    return "solved", best


def _check(solver: z3.Solver, enc: Encoding, horizon: int, deadline: float | None) -> Attempt:
    """Is there a solution with every car at its goal by step ``horizon``? (an assumption literal,
    so that the solver keeps what it learnt between horizons)"""
    if deadline is not None:
        left = deadline - time.monotonic()
        if left <= 0:
            return Attempt(enc.tolerance, horizon, "unknown", 0.0)
        solver.set(timeout=max(1, int(left * 1000)))
    solver.from_string(f"(declare-fun goal.{horizon} () Bool) (assert (=> goal.{horizon} {enc.at_goal(horizon)}))")
    began = time.perf_counter()
    verdict = solver.check(z3.Bool(f"goal.{horizon}"))
    return Attempt(enc.tolerance, horizon, str(verdict), time.perf_counter() - began)


def _trajectory(enc: Encoding, model: z3.ModelRef, time_step: Fraction) -> Trajectory:
    """The model's trajectory, cut at the first step where every car is at its goal."""
    def value(term: str, initial: Fraction) -> Fraction:
        return model.eval(z3.Real(term), model_completion=True).as_fraction() if term[0].isalpha() else initial

    positions = {c: tuple(value(p, enc.initial[c][0]) for p in ps) for c, ps in enc.positions.items()}
    speeds = {c: tuple(value(v, enc.initial[c][1]) for v in vs) for c, vs in enc.speeds.items()}
    steps = max(next(k for k, p in enumerate(positions[c]) if p >= g) for c, g in enc.goals.items())
    return Trajectory(steps, time_step, {c: ps[: steps + 1] for c, ps in positions.items()},
                      {c: vs[: steps + 1] for c, vs in speeds.items()})
