"""An independent check of a refined trajectory (paper, sections 2 and 5).

It shares no code with the encoder (``traffic.refine``): it reads the scenario's sections, paths
and cars and the trajectory's numbers, and checks with exact rationals

* shape: one position and one speed per step 0..N for every car, N <= episode_steps, the
  scenario's time step;
* initial: ``p[0]`` is the car's start, ``v[0]`` its initial speed (0 when none is given);
* dynamics: ``p[k + 1] = p[k] + time_step * v[k]`` (the MDP step of appendix D);
* speed: ``0 <= v[k] <= max_speed``; acceleration: ``-dec * dt <= v[k + 1] - v[k] <= acc * dt``;
* goal: every car at or past its goal at step N;
* the three rules of section 2 at every step 0..N between every two cars on the road (a car at or
  past its goal has left it), on the scenario's sections:
  same-section (same direction, at least e apart along it), opposite (never on one section in
  opposite directions), neighbouring (on two sections meeting at a node, the distances of the
  two cars to that node add up to at least e; this contains rule 2 of the paper, and also covers
  two cars merging into or diverging from one node).
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from itertools import combinations

from traffic.scenario import Car, Scenario
from traffic.trajectory import Trajectory


@dataclass(frozen=True)
class Violation:
    rule: str
    step: int | None
    cars: tuple[str, ...]
    message: str

    def __str__(self) -> str:
        where = "" if self.step is None else f"step {self.step}: "
        return f"{where}{self.rule}: car{'s' if len(self.cars) > 1 else ''} {', '.join(self.cars)}: {self.message}"


@dataclass(frozen=True)
class _Spot:
    """Where a car on the road is: its section, direction, distance from the entry node."""

    section: str
    forward: bool
    along: Fraction
    length: Fraction
    entry: str
    exit: str

    def to_node(self, node: str) -> Fraction:
        return self.length - self.along if node == self.exit else self.along


def validate(scenario: Scenario, trajectory: Trajectory) -> list[Violation]:
    """Every violation found (empty when the trajectory is a valid solution)."""
    shape = _shape(scenario, trajectory)
    if shape:
        return shape
    out: list[Violation] = []
    for car in scenario.cars:
        out += _kinematics(scenario, car, trajectory)
    for k in range(trajectory.steps + 1):
        spots = {car.id: _spot(scenario, car, trajectory.positions[car.id][k]) for car in scenario.cars}
        on_road = [(c, s) for c, s in spots.items() if s is not None]
        for (a, sa), (b, sb) in combinations(on_road, 2):
            out += _rules(k, a, sa, b, sb, scenario.params.security_distance)
    return out


def _shape(scenario: Scenario, t: Trajectory) -> list[Violation]:
    params = scenario.params
    out = []
    if not 0 <= t.steps <= params.episode_steps:
        out.append(Violation("shape", None, (), f"{t.steps} steps (expected 0 to {params.episode_steps})"))
    if t.time_step != params.time_step:
        out.append(Violation("shape", None, (), f"time step {t.time_step} (expected {params.time_step})"))
    ids = {c.id for c in scenario.cars}
    for extra in sorted((set(t.positions) | set(t.speeds)) - ids):
        out.append(Violation("shape", None, (extra,), "not a car of the scenario"))
    for car in scenario.cars:
        for what, series in (("positions", t.positions), ("speeds", t.speeds)):
            if len(series.get(car.id, ())) != t.steps + 1:
                out.append(Violation("shape", None, (car.id,), f"{len(series.get(car.id, ()))} {what}"
                                     f" (expected {t.steps + 1}, steps 0..{t.steps})"))
    return out


def _kinematics(scenario: Scenario, car: Car, t: Trajectory) -> list[Violation]:
    params, c = scenario.params, (car.id,)
    p, v = t.positions[car.id], t.speeds[car.id]
    out = []
    initial_speed = car.speed if car.speed is not None else Fraction(0)
    if p[0] != car.start:
        out.append(Violation("initial", 0, c, f"position {p[0]} (the car starts at {car.start})"))
    if v[0] != initial_speed:
        out.append(Violation("initial", 0, c, f"speed {v[0]} (the car's initial speed is {initial_speed})"))
    up, down = params.max_acceleration * params.time_step, params.max_deceleration * params.time_step
    for k in range(t.steps + 1):
        if not 0 <= v[k] <= params.max_speed:
            out.append(Violation("speed", k, c, f"speed {v[k]} outside [0, {params.max_speed}]"))
        if k == t.steps:
            break
        if p[k + 1] != p[k] + params.time_step * v[k]:
            out.append(Violation("dynamics", k + 1, c, f"position {p[k + 1]} != {p[k]} + {params.time_step} * {v[k]}"))
        if not -down <= v[k + 1] - v[k] <= up:
            out.append(Violation("acceleration", k + 1, c,
                                 f"speed change {v[k + 1] - v[k]} outside [-{down}, {up}] per step"))
    if p[t.steps] < car.goal:
        out.append(Violation("goal", t.steps, c, f"at {p[t.steps]}, short of its goal {car.goal}"))
    return out


def _spot(scenario: Scenario, car: Car, position: Fraction) -> _Spot | None:
    """The car's place on its path; None once it is at or past its goal (off the road)."""
    if position >= car.goal:
        return None
    offset = Fraction(0)
    for step in scenario.path(car.path).steps:
        sec = scenario.section(step.section)
        if position < offset + sec.length:
            entry, exit_ = (sec.start, sec.end) if step.forward else (sec.end, sec.start)
            return _Spot(sec.name, step.forward, position - offset, sec.length, entry, exit_)
        offset += sec.length
    raise AssertionError("a goal lies on its path")


def _rules(k: int, a: str, sa: _Spot, b: str, sb: _Spot, e: Fraction) -> list[Violation]:
    cars = (a, b)
    if sa.section == sb.section:
        if sa.forward != sb.forward:
            return [Violation("opposite", k, cars, f"both on {sa.section} in opposite directions")]
        if abs(sa.along - sb.along) < e:
            return [Violation("same-section", k, cars,
                              f"{abs(sa.along - sb.along)} apart on {sa.section} (security distance {e})")]
        return []
    out = []
    for node in sorted({sa.entry, sa.exit} & {sb.entry, sb.exit}):
        gap = sa.to_node(node) + sb.to_node(node)
        if gap < e:
            out.append(Violation("neighbouring", k, cars,
                                 f"{gap} apart through node {node} ({sa.section}, {sb.section};"
                                 f" security distance {e})"))
    return out
