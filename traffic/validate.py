"""An independent check of a refined trajectory (paper, sections 2 and 5) and of any motions.

It shares no code with the encoder (``traffic.refine``) or the compiler: it reads the scenario's
sections, paths and cars and the trajectory's numbers, and checks with exact rationals

* shape: one position and one speed per step 0..N for every car, N <= episode_steps, the
  scenario's time step;
* initial: ``p[0]`` is the car's start, ``v[0]`` its initial speed (0 when none is given);
* dynamics: ``p[k + 1] = p[k] + time_step * v[k]`` (the MDP step of appendix D);
* speed: ``0 <= v[k] <= max_speed``; acceleration: ``-dec * dt <= v[k + 1] - v[k] <= acc * dt``;
* goal: every car at or past its goal at step N;
* the three rules of section 2 at *every instant* of [0, N * dt] (:func:`check_motions`, the
  continuous-time semantics of docs/traffic.md, "Semantics"): a car moves linearly within a
  step, is on the road until the instant it reaches its goal, and two cars on the road obey, on
  the scenario's sections, same-section (same direction, at least e apart along it), opposite
  (never on one section in opposite directions) and neighbouring (on two sections sharing a
  node, the distances of the two cars to that node add up to at least e; this contains rule 2
  of the paper, and also covers merges, diverges and crossings).

The continuous check is exact: between two consecutive critical instants (breakpoints of a
motion, a car reaching a section boundary or its goal) every car stays on one section (or off
the road) and every distance is linear in time, so each pair is checked at every critical
instant and on every open interval between two of them by the limits of its gap at the ends
(plus, for two cars on one section, a sign change of their difference: they pass each other).
"""

from __future__ import annotations

from bisect import bisect_left, bisect_right
from collections.abc import Mapping
from dataclasses import dataclass, replace
from fractions import Fraction
from itertools import combinations, pairwise

from traffic.scenario import Car, Scenario
from traffic.trajectory import Trajectory

Motion = tuple[tuple[Fraction, Fraction], ...]
"""(time, path position) breakpoints: times strictly increasing from 0, positions nondecreasing,
linear in between; after its last breakpoint a car stands still."""


def show(x: Fraction) -> str:
    """A rational exactly, and as a decimal when it is not an integer: ``135/4 (33.75)``."""
    return str(x) if x.denominator == 1 else f"{x} ({float(x):.6g})"


@dataclass(frozen=True)
class Violation:
    rule: str
    step: int | None
    cars: tuple[str, ...]
    message: str
    time: Fraction | None = None
    """The instant of the violation (for the rules: where the gap is smallest); None for the
    checks that are not about an instant (shape)."""

    def __str__(self) -> str:
        where = [] if self.time is None else [f"t = {show(self.time)}"]
        where += [] if self.step is None else [f"step {self.step}"]
        prefix = f"{', '.join(where)}: " if where else ""
        return f"{prefix}{self.rule}: car{'s' if len(self.cars) > 1 else ''} {', '.join(self.cars)}: {self.message}"


def validate(scenario: Scenario, trajectory: Trajectory) -> list[Violation]:
    """Every violation found (empty when the trajectory is a valid solution)."""
    shape = _shape(scenario, trajectory)
    if shape:
        return shape
    out: list[Violation] = []
    for car in scenario.cars:
        out += _kinematics(scenario, car, trajectory)
    dt = trajectory.time_step
    series = {car.id: trajectory.positions[car.id] for car in scenario.cars}
    if all(p[0] >= 0 and all(a <= b for a, b in pairwise(p)) for p in series.values()):
        # (otherwise a speed or initial violation above already says why it is not a motion)
        motions = {c: tuple((k * dt, x) for k, x in enumerate(p)) for c, p in series.items()}
        for v in check_motions(scenario, motions):
            out.append(replace(v, step=min(int(v.time // dt), trajectory.steps)))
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
    p, v, dt = t.positions[car.id], t.speeds[car.id], t.time_step
    out = []
    initial_speed = car.speed if car.speed is not None else Fraction(0)
    if p[0] != car.start:
        out.append(Violation("initial", 0, c, f"position {p[0]} (the car starts at {car.start})", Fraction(0)))
    if v[0] != initial_speed:
        out.append(Violation("initial", 0, c, f"speed {v[0]} (the car's initial speed is {initial_speed})",
                             Fraction(0)))
    up, down = params.max_acceleration * dt, params.max_deceleration * dt
    for k in range(t.steps + 1):
        if not 0 <= v[k] <= params.max_speed:
            out.append(Violation("speed", k, c, f"speed {v[k]} outside [0, {params.max_speed}]", k * dt))
        if k == t.steps:
            break
        if p[k + 1] != p[k] + dt * v[k]:
            out.append(Violation("dynamics", k + 1, c, f"position {p[k + 1]} != {p[k]} + {dt} * {v[k]}",
                                 (k + 1) * dt))
        if not -down <= v[k + 1] - v[k] <= up:
            out.append(Violation("acceleration", k + 1, c,
                                 f"speed change {v[k + 1] - v[k]} outside [-{down}, {up}] per step", (k + 1) * dt))
    if p[t.steps] < car.goal:
        out.append(Violation("goal", t.steps, c, f"at {p[t.steps]}, short of its goal {car.goal}", t.steps * dt))
    return out


# --- the rules at every instant ---------------------------------------------------------------


@dataclass(frozen=True)
class _Place:
    """A section of a car's path: its YAML section, direction, nodes and offset on the path."""

    section: str
    forward: bool
    entry: str
    exit: str
    offset: Fraction
    length: Fraction

    def to_node(self, node: str, along: Fraction) -> Fraction:
        """The distance to ``node`` (the entry or the exit) of a car ``along`` the section from its entry."""
        return self.length - along if node == self.exit else along


class _Driven:
    """One car's motion on its path: position at any instant, section at a position."""

    def __init__(self, scenario: Scenario, car: Car, motion: Motion) -> None:
        self.car = car
        self.times = [t for t, _ in motion]
        self.positions = [p for _, p in motion]
        self.places: list[_Place] = []
        offset = Fraction(0)
        for step in scenario.path(car.path).steps:
            sec = scenario.section(step.section)
            entry, exit_ = (sec.start, sec.end) if step.forward else (sec.end, sec.start)
            self.places.append(_Place(sec.name, step.forward, entry, exit_, offset, sec.length))
            offset += sec.length
        self.offsets = [p.offset for p in self.places]
        self.boundaries = sorted({p.offset for p in self.places[1:]} | {car.goal})

    def at(self, t: Fraction) -> Fraction:
        if t >= self.times[-1]:
            return self.positions[-1]
        i = bisect_right(self.times, t) - 1
        t0, t1, p0, p1 = self.times[i], self.times[i + 1], self.positions[i], self.positions[i + 1]
        if p0 == p1 or t == t0:  # standing, or at the breakpoint: the interpolation's value, without it
            return p0
        return p0 + (p1 - p0) * (t - t0) / (t1 - t0)

    def critical(self) -> set[Fraction]:
        """Breakpoints and the instants the car reaches a section boundary or its goal."""
        out = set(self.times)
        for (t0, p0), (t1, p1) in pairwise(zip(self.times, self.positions, strict=True)):
            for c in self.boundaries[bisect_right(self.boundaries, p0):bisect_left(self.boundaries, p1)]:
                out.add(t0 + (c - p0) * (t1 - t0) / (p1 - p0))
        return out

    def place(self, position: Fraction) -> _Place | None:
        """The section holding ``position`` (half-open: a node belongs to the section it starts);
        None once the car has reached its goal (positions never decrease: left for good)."""
        if position >= self.car.goal:
            return None
        return self.places[bisect_right(self.offsets, position) - 1]


def _checked(scenario: Scenario, car_id: str, motion: Motion) -> Motion:
    if car_id not in {c.id for c in scenario.cars}:
        raise ValueError(f"motion of {car_id!r}, not a car of the scenario")
    if not motion or motion[0][0] != 0:
        raise ValueError(f"car {car_id}: a motion starts at time 0")
    for (t0, p0), (t1, p1) in pairwise(motion):
        if not t0 < t1 or not p0 <= p1:
            raise ValueError(f"car {car_id}: breakpoints ({t0}, {p0}), ({t1}, {p1}): times must increase"
                             " strictly, positions must not decrease")
    if motion[0][1] < 0:
        raise ValueError(f"car {car_id}: position {motion[0][1]} before the start of its path")
    return tuple((Fraction(t), Fraction(p)) for t, p in motion)


@dataclass(frozen=True)
class _Cell:
    """An instant (``lo == hi``) or the open interval (lo, hi) between two critical instants,
    with each car's place (constant on it) and how far along it each car is at (the limits at) the
    cell's two ends (None off the road)."""

    lo: Fraction
    hi: Fraction
    places: tuple[_Place | None, ...]
    left: tuple[Fraction | None, ...]
    right: tuple[Fraction | None, ...]


def _cell(lo: Fraction, hi: Fraction, places: tuple[_Place | None, ...], left: tuple[Fraction, ...],
          right: tuple[Fraction, ...]) -> _Cell:
    """The cell with the path positions ``left`` and ``right`` at its ends made distances along the places."""
    return _Cell(lo, hi, places, *(tuple(None if place is None else p - place.offset
                                         for place, p in zip(places, ends, strict=True)) for ends in (left, right)))


@dataclass
class _Run:
    """Consecutive cells where one pair breaks one rule the same way: where it is worst."""

    key: tuple
    start: Fraction
    end: Fraction
    gap: Fraction | None
    time: Fraction
    attained: bool
    sections: tuple[str, str]


def check_motions(scenario: Scenario, motions: Mapping[str, Motion]) -> list[Violation]:
    """The three rules (docs/traffic.md, "Semantics") at every instant of [0, last breakpoint]
    between every two of the given cars on the road (a motion that ends earlier stands still).

    One violation per pair, rule (with its section, or its node for neighbouring) and maximal
    stretch of time it is broken, at the instant where the gap is smallest, ordered by time.
    Raises ValueError for a car not in the scenario or a motion that breaks :data:`Motion`."""
    e = scenario.params.security_distance
    checked = {c: _checked(scenario, c, m) for c, m in motions.items()}
    driven = [_Driven(scenario, scenario.car(c), m) for c, m in checked.items()]
    if not driven:
        return []
    instants = sorted(set().union(*(d.critical() for d in driven)))
    positions = [tuple(d.at(t) for d in driven) for t in instants]
    cells = []
    for i, t in enumerate(instants):
        at = positions[i]
        cells.append(_cell(t, t, tuple(d.place(p) for d, p in zip(driven, at, strict=True)), at, at))
        if i + 1 < len(instants):
            hi = instants[i + 1]
            middle = tuple(d.place(d.at((t + hi) / 2)) for d in driven)
            cells.append(_cell(t, hi, middle, at, positions[i + 1]))
    out = []
    for i, j in combinations(range(len(driven)), 2):
        cars = (driven[i].car.id, driven[j].car.id)
        runs: dict[tuple, _Run] = {}
        for cell in cells:
            found = _broken(cell, i, j, e)
            for key in [k for k in runs if k not in found]:
                out.append(_violation(cars, runs.pop(key), e))
            for key, (gap, time, attained, begin, end) in found.items():
                sections = (cell.places[i].section, cell.places[j].section)
                run = runs.get(key)
                if run is None:
                    runs[key] = _Run(key, begin, end, gap, time, attained, sections)
                    continue
                run.end = end
                if gap is not None and (gap < run.gap or gap == run.gap and time == run.time and attained):
                    run.gap, run.time, run.attained, run.sections = gap, time, attained, sections
        out += [_violation(cars, run, e) for run in runs.values()]
    return sorted(out, key=lambda v: (v.time, v.cars, v.rule))


def _broken(cell: _Cell, i: int, j: int, e: Fraction) -> dict[tuple, tuple]:
    """The rules cars ``i`` and ``j`` break on the cell: key -> (smallest gap, where, attained
    there, start, end of the stretch below e); the gap of ``opposite`` is None."""
    a, b = cell.places[i], cell.places[j]
    if a is None or b is None:
        return {}
    if a.section == b.section:
        if a.forward != b.forward:
            return {("opposite", a.section): (None, cell.lo, True, cell.lo, cell.hi)}
        d_lo = cell.left[i] - cell.left[j]
        d_hi = cell.right[i] - cell.right[j]
        key = ("same-section", a.section)
        if d_lo * d_hi < 0:  # they pass each other inside the interval
            low = (Fraction(0), cell.lo + (cell.hi - cell.lo) * d_lo / (d_lo - d_hi), True)
        else:
            low = _lowest(cell, abs(d_lo), abs(d_hi), e)
        if low is None:
            return {}
        ahead, behind = _under(cell, d_lo, d_hi, e), _under(cell, -d_lo, -d_hi, e)
        return {key: (*low, max(ahead[0], behind[0]), min(ahead[1], behind[1]))}
    out = {}
    for node in sorted({a.entry, a.exit} & {b.entry, b.exit}):
        g_lo = a.to_node(node, cell.left[i]) + b.to_node(node, cell.left[j])
        g_hi = a.to_node(node, cell.right[i]) + b.to_node(node, cell.right[j])
        low = _lowest(cell, g_lo, g_hi, e)
        if low is not None:
            out[("neighbouring", node)] = (*low, *_under(cell, g_lo, g_hi, e))
    return out


def _lowest(cell: _Cell, g_lo: Fraction, g_hi: Fraction, e: Fraction) -> tuple[Fraction, Fraction, bool] | None:
    """A linear gap's infimum on the cell if below e: (gap, where, attained there). On an open
    interval the infimum is the smaller of the limits at the ends, attained only if constant."""
    gap, time = (g_lo, cell.lo) if g_lo <= g_hi else (g_hi, cell.hi)
    return (gap, time, cell.lo == cell.hi or g_lo == g_hi) if gap < e else None


def _under(cell: _Cell, g_lo: Fraction, g_hi: Fraction, e: Fraction) -> tuple[Fraction, Fraction]:
    """The ends of the stretch of the cell where a linear gap is below e (or the whole cell)."""
    if g_lo == g_hi:
        return cell.lo, cell.hi
    cross = cell.lo + (cell.hi - cell.lo) * (e - g_lo) / (g_hi - g_lo)
    return (cell.lo if g_lo < e else cross), (cell.hi if g_hi < e else cross)


def _violation(cars: tuple[str, str], run: _Run, e: Fraction) -> Violation:
    rule = run.key[0]
    if rule == "opposite":
        what = f"both on {run.key[1]} in opposite directions"
    elif rule == "same-section":
        what = f"{show(run.gap)} apart on {run.key[1]} (security distance {e})"
    else:
        what = f"{show(run.gap)} apart through node {run.key[1]} ({', '.join(run.sections)}; security distance {e})"
    if not run.attained:
        what += f", as the limit at t = {show(run.time)}"
    span = "" if run.start == run.end else f", from t = {show(run.start)} to t = {show(run.end)}"
    return Violation(rule, None, cars, what + span, run.time)
