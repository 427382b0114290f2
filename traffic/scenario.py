"""Traffic scenarios (paper, section 2): a road network, the cars' fixed routes and the cars.

The domain model, frozen dataclasses with exact rational numbers; read from YAML by
:mod:`traffic.scenario_yaml` (the format: docs/traffic.md). :func:`spacing_conflicts` checks an
initial state against the security distance.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

from swa.errors import Diagnostic
from traffic.params import Params


class ScenarioError(Exception):
    """A scenario that cannot be used; ``diagnostics`` lists the problems found."""

    def __init__(self, diagnostics: list[Diagnostic]) -> None:
        self.diagnostics = list(diagnostics)
        super().__init__("\n".join(str(d) for d in self.diagnostics))


@dataclass(frozen=True)
class Node:
    name: str
    x: Fraction | None = None
    y: Fraction | None = None
    """Coordinates for drawing only."""


@dataclass(frozen=True)
class Section:
    """A road between two nodes (section 2); ``start -> end`` is its forward direction."""

    name: str
    start: str
    end: str
    length: Fraction


@dataclass(frozen=True)
class Step:
    """A directed section of a path: ``section`` driven forward (start -> end) or backward."""

    section: str
    forward: bool


@dataclass(frozen=True)
class Route:
    """A car's route, a path of the YAML: a list of directed sections, each a successor of the
    previous one (section 2)."""

    name: str
    steps: tuple[Step, ...]


@dataclass(frozen=True)
class Car:
    """A car on a fixed path; ``start`` and ``goal`` are distances from the path's first node."""

    id: str
    path: str
    start: Fraction
    goal: Fraction
    speed: Fraction | None = None
    """Initial speed for the refinement; None means standing still."""


@dataclass(frozen=True)
class Scenario:
    name: str
    source: str
    """The file it was read from (for messages)."""
    params: Params
    nodes: tuple[Node, ...]
    sections: tuple[Section, ...]
    paths: tuple[Route, ...]
    cars: tuple[Car, ...]

    def section(self, name: str) -> Section:
        return next(s for s in self.sections if s.name == name)

    def path(self, name: str) -> Route:
        return next(p for p in self.paths if p.name == name)

    def car(self, car_id: str) -> Car:
        return next(c for c in self.cars if c.id == car_id)

    def path_nodes(self, name: str) -> tuple[str, ...]:
        """The nodes a path visits, in order."""
        steps = self.path(name).steps
        first = self.section(steps[0].section)
        nodes = [first.start if steps[0].forward else first.end]
        for step in steps:
            sec = self.section(step.section)
            nodes.append(sec.end if step.forward else sec.start)
        return tuple(nodes)

    def path_length(self, name: str) -> Fraction:
        return sum((self.section(s.section).length for s in self.path(name).steps), Fraction(0))

    def node_offset(self, path: str, node: str) -> Fraction:
        """Distance from the first node of ``path`` to the first visit of ``node``."""
        offset = Fraction(0)
        steps = self.path(path).steps
        for visited, step in zip(self.path_nodes(path), steps + (None,), strict=True):
            if visited == node:
                return offset
            if step is not None:
                offset += self.section(step.section).length
        raise KeyError(node)

    def locate(self, path: str, position: Fraction) -> tuple[Step, Fraction]:
        """The directed section holding ``position`` (a node belongs to the section it starts,
        except the path's end) and the distance from that section's *start node*."""
        offset = Fraction(0)
        steps = self.path(path).steps
        for i, step in enumerate(steps):
            length = self.section(step.section).length
            if position < offset + length or i == len(steps) - 1:
                along = position - offset
                return step, along if step.forward else length - along
            offset += length
        raise ValueError(position)


def spacing_conflicts(scenario: Scenario) -> list[tuple[Car, Car, str]]:
    """Pairs of cars whose initial positions break the security distance (section 2 at time 0).

    Two cars on the same section must be at least e apart along it and drive the same way
    (rule 3); cars on different sections must not stand on the same node, and on two sections
    meeting at a node their distances to that node must add up to at least e (rule 2, taken
    through any shared node as the validator does: merges and diverges included).
    """
    e = scenario.params.security_distance
    placed = []
    for car in scenario.cars:
        step, along = scenario.locate(car.path, car.start)
        sec = scenario.section(step.section)
        node = sec.start if along == 0 else sec.end if along == sec.length else None
        placed.append((car, step, along, node))
    out = []
    for i, (a, sa, pa, na) in enumerate(placed):
        for b, sb, pb, nb in placed[i + 1:]:
            near = _gap_through_node(scenario, sa, pa, sb, pb)
            if sa.section == sb.section and abs(pa - pb) < e:
                out.append((a, b, f"car {b.id} starts {abs(pa - pb)} from car {a.id} on section {sa.section}"
                                  f" (expected at least the security distance {e})"))
            elif na is not None and na == nb:
                out.append((a, b, f"cars {a.id} and {b.id} both start on node {na}"))
            elif sa.section == sb.section and sa.forward != sb.forward:
                out.append((a, b, f"cars {a.id} and {b.id} start on section {sa.section} in opposite"
                                  " directions (rule 3: expected one direction per section)"))
            elif near is not None and near[1] < e:
                out.append((a, b, f"cars {a.id} and {b.id} start {near[1]} apart through node {near[0]}"
                                  f" (rule 2: expected at least the security distance {e})"))
    return out


def _gap_through_node(scenario: Scenario, sa: Step, pa: Fraction, sb: Step, pb: Fraction):
    """(node, distance) through the nearest node shared by two different sections, else None.

    ``pa`` and ``pb`` are measured from their section's start node (``Scenario.locate``).
    """
    if sa.section == sb.section:
        return None
    a, b = scenario.section(sa.section), scenario.section(sb.section)

    def to_node(sec: Section, along: Fraction, node: str) -> Fraction:
        return along if node == sec.start else sec.length - along

    gaps = [(to_node(a, pa, n) + to_node(b, pb, n), n) for n in sorted({a.start, a.end} & {b.start, b.end})]
    return (min(gaps)[1], min(gaps)[0]) if gaps else None
