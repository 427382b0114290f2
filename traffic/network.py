"""The subdivided network: start and goal positions become nodes cutting sections (section 2,
"Running example": "additional nodes dedicated to the initial and goal positions").

After subdivision every car starts and ends on a node, its route is a list of whole pieces, and
the rules of section 2 are stated on pieces (as the paper's implementation and its MDP with 24
sections do).
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass
from fractions import Fraction

from traffic.scenario import Scenario


@dataclass(frozen=True)
class Piece:
    """A section of the subdivided network; ``start -> end`` is the forward direction."""

    name: str
    section: str
    """The scenario section it was cut from."""
    start: str
    end: str
    length: Fraction


@dataclass(frozen=True)
class Leg:
    """One directed piece of a car's route; ``offset`` is the distance driven before it."""

    piece: str
    forward: bool
    offset: Fraction
    length: Fraction

    @property
    def direction(self) -> str:
        return "fwd" if self.forward else "bwd"


@dataclass(frozen=True)
class Network:
    pieces: tuple[Piece, ...]
    routes: dict[str, tuple[Leg, ...]]
    """Car id -> the legs from its start node to its goal node."""
    behind: dict[str, tuple[str, bool]]
    """Car id -> the directed piece ending where the car starts, when it starts strictly inside
    a scenario section: the car stands at that piece's exit, ahead of anyone driving it."""

    def piece(self, name: str) -> Piece:
        return next(p for p in self.pieces if p.name == name)

    def users(self, piece: str) -> dict[bool, list[str]]:
        """forward? -> ids of the cars driving ``piece`` in that direction (scenario order)."""
        out: dict[bool, list[str]] = {True: [], False: []}
        for car, legs in self.routes.items():
            for leg in legs:
                if leg.piece == piece:
                    out[leg.forward].append(car)
        return out


def subdivide(scenario: Scenario) -> Network:
    """Cut every section at the start and goal positions strictly inside it."""
    cuts: dict[str, set[Fraction]] = defaultdict(set)
    for car in scenario.cars:
        for position in (car.start, car.goal):
            step, along = scenario.locate(car.path, position)
            if 0 < along < scenario.section(step.section).length:
                cuts[step.section].add(along)
    pieces: list[Piece] = []
    by_section: dict[str, list[Piece]] = {}
    for sec in scenario.sections:
        points = [Fraction(0), *sorted(cuts[sec.name]), sec.length]
        names = [sec.start, *(f"{sec.name}_n{i}" for i in range(1, len(points) - 1)), sec.end]
        own = [
            Piece(sec.name if len(points) == 2 else f"{sec.name}_{i + 1}", sec.name, names[i], names[i + 1],
                  points[i + 1] - points[i])
            for i in range(len(points) - 1)
        ]
        by_section[sec.name] = own
        pieces.extend(own)
    routes: dict[str, tuple[Leg, ...]] = {}
    behind: dict[str, tuple[str, bool]] = {}
    for car in scenario.cars:
        legs: list[Leg] = []
        offset = Fraction(0)
        previous: tuple[str, bool] | None = None
        for step in scenario.path(car.path).steps:
            ordered = by_section[step.section] if step.forward else by_section[step.section][::-1]
            for piece in ordered:
                if car.start <= offset and offset + piece.length <= car.goal:
                    legs.append(Leg(piece.name, step.forward, offset - car.start, piece.length))
                elif offset + piece.length == car.start and offset + piece.length != _section_end(
                    scenario, car.path, offset + piece.length
                ):
                    previous = (piece.name, step.forward)
                offset += piece.length
        routes[car.id] = tuple(legs)
        if previous is not None:
            behind[car.id] = previous
    return Network(tuple(pieces), routes, behind)


def _section_end(scenario: Scenario, path: str, position: Fraction) -> Fraction:
    """The path position of the end of the scenario section holding ``position``'s left side."""
    offset = Fraction(0)
    for step in scenario.path(path).steps:
        offset += scenario.section(step.section).length
        if offset >= position:
            return offset
    return offset
