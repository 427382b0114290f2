"""What the refinement needs of each car (paper, section 5): its route between start and goal in
path coordinates, and the plan's events on it (docs/traffic.md, "Refinement")."""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

from traffic.network import subdivide
from traffic.plan import Event, Plan
from traffic.scenario import Car, Scenario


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
    nodes: dict[str, Fraction]
    """The nodes at the ends of its stretches -> their path positions."""
    passes: dict[str, tuple[int, Fraction, int]]
    """Node -> when the plan has the car pass it, as a sort key: ``(0, 0, i)`` behind its start,
    ``(1, t, i)`` at plan time t (its departure from a node it stands at), ``(2, 0, i)`` beyond its
    goal (never); ``i`` is the car's index in the scenario, which breaks ties."""

    def occupies(self, s: Stretch) -> tuple[Fraction, Fraction]:
        """``[lo, hi)``: the positions at which the car is on ``s`` (it leaves the road at its goal)."""
        return max(s.entry, self.start), min(s.exit, self.goal)


def driven_stretches(scenario: Scenario, car: Car) -> tuple[Stretch, ...]:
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


def car_tasks(scenario: Scenario, plan: Plan | None) -> tuple[CarTask, ...]:
    """Per car of the scenario, its route and the plan's events in path coordinates. Without a
    plan (``None``: for :func:`traffic.refine.encoding.encode` with ``free_order``) the events are
    empty and every time 0."""
    network = subdivide(scenario)
    section_of = {p.name: p.section for p in network.pieces}
    plans = {} if plan is None else {c.id: c.events for c in plan.cars}
    arrivals = {} if plan is None else {c.id: c.done for c in plan.cars}
    """When each car reaches its goal: ``done``, after the cars ahead of it there, not the end of its
    last piece (a car queued behind one standing at the goal node gets there later)."""
    tasks = []
    for index, car in enumerate(scenario.cars):
        legs = network.routes[car.id]
        events = plans.get(car.id) or tuple(Event("", "", Fraction(0), Fraction(0)) for _ in legs)
        first_on: dict[str, Fraction] = {}
        for leg, event in zip(legs, events, strict=True):
            first_on.setdefault(section_of[leg.piece], event.enter)
        stretches = driven_stretches(scenario, car)
        entered = tuple(Fraction(0) if s.entry <= car.start else first_on[s.section] for s in stretches)
        timed = [(car.start + leg.offset, event.enter) for leg, event in zip(legs, events, strict=True)]
        timed.append((car.goal, arrivals.get(car.id, events[-1].leave)))
        departures = dict(timed)
        nodes = {node: at for s in stretches for node, at in ((s.entry_node, s.entry), (s.exit_node, s.exit))}
        passes = {node: (0, Fraction(0), index) if at < car.start else (2, Fraction(0), index) if at > car.goal
                  else (1, departures[at], index) for node, at in nodes.items()}
        events_timed = () if plan is None else tuple((pos, t) for pos, t in timed if pos > car.start)
        tasks.append(CarTask(car.id, car.start, car.goal, car.speed or Fraction(0), stretches, events_timed,
                             entered, nodes, passes))
    return tuple(tasks)

