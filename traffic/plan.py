"""The high-level plan (section 4): solve the compiled model time-optimally and read, per car,
when it enters and leaves each piece and where it waits, and its motion at nominal speed with
the waits where the car really stands (:mod:`traffic.realize`). The JSON form is a documented
contract (docs/traffic.md, "Plan JSON").
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from fractions import Fraction
from typing import Any

import swa
from swa.check import Stats
from swa.console import EXIT_LIMIT, EXIT_NEGATIVE, EXIT_OK
from swa.errors import Diagnostic
from swa.semantics import Semantics
from traffic.compile import car_process, compile_scenario, driven_piece
from traffic.deadlock import Gridlock
from traffic.geometry import analyse
from traffic.network import Network, subdivide
from traffic.realize import Motion, realize
from traffic.scenario import Scenario, ScenarioError
from traffic.shared_bound import SharedBound, combined


@dataclass(frozen=True)
class Event:
    section: str
    direction: str
    """``fwd`` (from the section's ``from`` node to its ``to`` node) or ``bwd``."""
    enter: Fraction
    leave: Fraction


@dataclass(frozen=True)
class Wait:
    section: str
    """The piece the car waits to enter, standing at its entry node."""
    start: Fraction
    end: Fraction


@dataclass(frozen=True)
class CarPlan:
    id: str
    path: tuple[str, ...]
    events: tuple[Event, ...]
    waits: tuple[Wait, ...]
    done: Fraction
    """When the car reaches its goal (after the cars ahead of it there: ``done`` location)."""
    motion: Motion = ()
    """(time, path position) breakpoints at nominal speed or standing, from 0 to ``done``."""


@dataclass(frozen=True)
class Plan:
    status: str
    """``reached``, ``unreachable`` (no collision-free plan) or ``limit``."""
    time: Fraction | None
    proven_optimal: bool
    cars: tuple[CarPlan, ...]
    stats: Stats

    @property
    def exit_code(self) -> int:
        return {"reached": EXIT_OK, "unreachable": EXIT_NEGATIVE, "limit": EXIT_LIMIT}[self.status]


ENGINE_LIMIT = 2**56
"""Largest constant, in the engine's integer units (every constant times their common denominator),
that a plan is searched with: swa marks "no bound" with 2**61 and 2**62, so a larger constant would
be read as infinite. A scenario beyond it is refused (:class:`ScenarioError`) rather than answered."""


QUEUES = ("tight", "counting", "tight-only")
"""How lanes count their cars (docs/traffic.md, "Tight queues"): ``counting``, every car on a lane up
to its standing places; ``tight-only``, the tight construction alone (only the cars that stand or
will stand); ``tight`` (the default), the counting construction's plan first and then the tight
construction's search for a better one (:func:`find_plan`)."""


def find_plan(
    scenario: Scenario, *, algorithm: str = "dfs", timeout: float | None = None, max_states: int | None = None,
    progress: Callable[[Stats], None] | None = None, cpu_time: bool = False, queues: str = "tight",
) -> Plan:
    """The time-optimal plan of ``scenario`` with the paper's DFS (default) or A*. On a limit the plan
    is the best one found so far (``status`` ``limit``, not proven optimal), or none. ``timeout``:
    wall-clock seconds, or CPU seconds of the calling thread with ``cpu_time`` (``time.thread_time``:
    the search's ``clock``, :class:`swa.search.Limits`). ``queues``: one of :data:`QUEUES`.

    With ``tight`` two searches run. The counting construction's, whose lanes are fewer and whose
    many-car bound is stronger, runs first within the limits and usually proves its optimum ``D``
    fast; the tight construction's then searches only for plans below ``D`` (``swa.check(...,
    below=D)``) in what is left of them (at a limit, the first search's best stays the answer, as
    with ``counting`` alone). Every plan of the counting construction is one of the tight
    construction (a car counted at every entry: docs/traffic.md, "Tight queues"), so the tight
    optimum is at most ``D``; when the second search proves that no plan is below ``D``, the first
    plan is optimal for the tight construction (proven), else the better plan is kept. Both
    constructions are sound, so either plan can be driven."""
    if queues not in QUEUES:
        raise ValueError(f"unknown queues {queues!r}; expected one of {', '.join(QUEUES)}")
    network = subdivide(scenario)
    options = dict(algorithm=algorithm, progress=progress, cpu_time=cpu_time)
    if queues != "tight":
        return _search(scenario, network, queues == "tight-only", timeout=timeout, max_states=max_states, **options)
    first = _search(scenario, network, False, timeout=timeout, max_states=max_states, **options)
    states_left = None if max_states is None else max_states - first.stats.states_explored
    time_left = None if timeout is None else timeout - first.stats.seconds
    if first.status == "limit" or (states_left is not None and states_left < 1) or (time_left is not None
                                                                                      and time_left <= 0):
        return first
    def both(later: Stats) -> Stats:
        """The statistics of the two searches together."""
        return Stats(algorithm, first.stats.states_explored + later.states_explored,
                     first.stats.states_stored + later.states_stored, first.stats.seconds + later.seconds)

    if progress is not None:  # the second search's progress counts on from the first's
        options["progress"] = lambda later: progress(both(later))
    second = _search(scenario, network, True, timeout=time_left, max_states=states_left, below=first.time, **options)
    stats = both(second.stats)
    if second.time is not None:
        return replace(second, stats=stats)  # below the first's: better, proven when complete
    complete = second.status != "limit"  # the first was complete: proven optimal, or no plan at all
    if first.time is None:
        return replace(first, status="unreachable" if complete else "limit", stats=stats)
    return replace(first, status="reached" if complete else "limit", proven_optimal=complete, stats=stats)


def _search(scenario: Scenario, network: Network, tight: bool, *, algorithm: str, timeout: float | None,
            max_states: int | None, progress: Callable[[Stats], None] | None, cpu_time: bool,
            below: Fraction | None = None) -> Plan:
    """One construction's plan (``tight``: lanes count only the cars that stand), or with ``below``
    only a plan faster than that (none, status ``unreachable``, when the search proves there is none)."""
    geometry = analyse(scenario, network, tight)
    model = compile_scenario(scenario, network, geometry)
    sem = Semantics(model)
    _check_engine_range(scenario, sem)
    result = swa.check(model, optimal=True, algorithm=algorithm, timeout=timeout, max_states=max_states,
                       progress=progress, clock=time.thread_time if cpu_time else time.perf_counter,
                       bound=combined(Gridlock(geometry, sem).bound, SharedBound(geometry, sem).bound), below=below)
    cars = plan_cars(network, result.trace) if result.time is not None else ()
    if cars:
        params = scenario.params
        motions = realize(geometry, cars, params.security_distance, params.nominal_speed)
        cars = tuple(replace(c, motion=motions[c.id]) for c in cars)
    return Plan(result.status, result.time, result.optimal, cars, result.stats)


def _check_engine_range(scenario: Scenario, sem: Semantics) -> None:
    largest = max(sem.max_const, default=0)
    if largest > ENGINE_LIMIT:
        key, value = _size_culprit(scenario, fine=sem.scale ** 2 > largest)
        raise ScenarioError([Diagnostic(scenario.source, 0, 0,
                                        f"{key}: {value} makes its numbers too large or too finely divided for the"
                                        f" plan search: with the common denominator {sem.scale} of all distances"
                                        f" the largest becomes {largest:.3e} units (expected at most 2**56); use"
                                        " fewer decimals or shorter lengths")])


def _size_culprit(scenario: Scenario, fine: bool) -> tuple[str, Fraction]:
    """The YAML key (docs/traffic.md, "Input format") behind a model beyond :data:`ENGINE_LIMIT`: with
    ``fine`` (the common denominator is the larger factor) the most finely divided distance, or the
    nominal speed when dividing by it divides more finely still; else the longest section (or e)."""
    params = scenario.params
    distances = {"params.security_distance": params.security_distance,
                 **{f"sections[{i}].length": sec.length for i, sec in enumerate(scenario.sections)},
                 **{f"cars[{i}].{end}": getattr(car, end) for i, car in enumerate(scenario.cars)
                    for end in ("start", "goal")}}
    if not fine:  # a path position is at most the sum of its sections' lengths
        key = max((k for k in distances if not k.startswith("cars")), key=lambda k: distances[k])
        return key, distances[key]
    key = max(distances, key=lambda k: distances[k].denominator)
    if params.nominal_speed.numerator > distances[key].denominator:
        return "params.nominal_speed", params.nominal_speed
    return key, distances[key]


def plan_cars(network: Network, trace: tuple[swa.Step, ...]) -> tuple[CarPlan, ...]:
    """Entry and exit times of every car from the moves of a trace."""
    enter: dict[tuple[str, str], Fraction] = {}
    leave: dict[tuple[str, str], Fraction] = {}
    done: dict[str, Fraction] = {}
    for step in trace:
        for move in step.moves:
            piece = driven_piece(move.source)
            if piece is not None and piece == driven_piece(move.target):
                continue  # driving on: a car that gives up its stand count (``on_p`` -> ``by_p``)
            if driven_piece(move.target):
                enter[move.process, driven_piece(move.target)] = step.time
            if driven_piece(move.source):
                leave[move.process, driven_piece(move.source)] = step.time
            if move.target == "done":
                done[move.process] = step.time
    out = []
    for car_id, legs in network.routes.items():
        proc = car_process(car_id)
        events = tuple(
            Event(leg.piece, leg.direction, enter[proc, leg.piece], leave[proc, leg.piece]) for leg in legs
        )
        arrivals = [Fraction(0)] + [ev.leave for ev in events[:-1]]
        waits = tuple(
            Wait(ev.section, arrived, ev.enter) for ev, arrived in zip(events, arrivals, strict=True)
            if ev.enter > arrived
        )
        out.append(CarPlan(car_id, tuple(leg.piece for leg in legs), events, waits, done[proc]))
    return tuple(out)


def exact(value: Fraction) -> str:
    return str(value)


def to_json(plan: Plan) -> dict[str, Any]:
    """The documented JSON contract; times are exact rationals as strings (``"191783/1250"``)."""
    return {
        "status": plan.status,
        "optimal_time": None if plan.time is None else exact(plan.time),
        "proven_optimal": plan.proven_optimal,
        "cars": [
            {
                "id": car.id,
                "path": list(car.path),
                "events": [
                    {"section": e.section, "direction": e.direction, "enter": exact(e.enter), "leave": exact(e.leave)}
                    for e in car.events
                ],
                "waits": [{"section": w.section, "from": exact(w.start), "to": exact(w.end)} for w in car.waits],
                "done": exact(car.done),
                "motion": [[exact(t), exact(p)] for t, p in car.motion],
            }
            for car in plan.cars
        ],
        "stats": {
            "algorithm": plan.stats.algorithm,
            "states_explored": plan.stats.states_explored,
            "states_stored": plan.stats.states_stored,
            "seconds": round(plan.stats.seconds, 6),
        },
    }


def _t(value: Fraction) -> str:
    return str(value) if value.denominator == 1 else f"{float(value):.4f}"


def to_text(plan: Plan) -> str:
    """Per car: entry and exit time of each piece, then its waits (times rounded to 4 places)."""
    if plan.time is None:
        verdict = "no collision-free plan exists" if plan.status == "unreachable" else "search limit hit, no plan found"
        return f"{verdict} ({plan.stats.states_explored} states, {plan.stats.seconds:.2f} s)\n"
    if plan.status == "limit":
        head = f"search limit hit; best plan found: time {_t(plan.time)} ({plan.time}), NOT proven optimal"
    else:
        proven = "proven optimal" if plan.proven_optimal else "not proven optimal"
        head = f"optimal time {_t(plan.time)} ({plan.time}), {proven}"
    lines = [f"{head}; {plan.stats.states_explored} states, {plan.stats.seconds:.2f} s ({plan.stats.algorithm})"]
    for car in plan.cars:
        lines.append(f"car {car.id}: done at {_t(car.done)}")
        for e in car.events:
            lines.append(f"  {e.section:<14} {e.direction}  enter {_t(e.enter):>9}  leave {_t(e.leave):>9}")
        for w in car.waits:
            lines.append(f"  waits before {w.section} from {_t(w.start)} to {_t(w.end)} ({_t(w.end - w.start)})")
    return "\n".join(lines) + "\n"


def plan_problems(scenario: Scenario, plan: Plan) -> list[str]:
    """What the independent plan checker (:mod:`traffic.plan_check`) finds wrong with ``plan``,
    motions included (empty: sound)."""
    from traffic.plan_check import check_plan  # the checker and the validator: only when checking

    behind = {car: (piece, "fwd" if fwd else "bwd") for car, (piece, fwd) in subdivide(scenario).behind.items()}
    return check_plan(to_json(plan), scenario.params.security_distance / scenario.params.nominal_speed, behind,
                      scenario=scenario)
