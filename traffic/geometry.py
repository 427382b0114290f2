"""Where cars may stand and what must be kept apart in the plan abstraction (docs/traffic.md,
"The automata" and "Soundness"; issue 10).

Computed from the subdivided network, used by the compiler (:mod:`traffic.compile`) and by the
realisation of a plan as motions (:mod:`traffic.realize`):

* **points**: the nodes of the subdivided network (YAML nodes and the cut nodes of starts and
  goals). Two cars pass a point at least e apart in time when a *point controller* guards it:
  every point used by two or more cars (the ends of a two-way stretch included). A car *uses* a point when it
  starts, crosses or ends there, and when it starts or ends less than e before or after it on
  its path (it is then too close to it for anyone else to pass).
* **holders**: a car standing at or less than e from a point at time 0 holds that point's
  controller until it passes it (or, for a point behind it, until it departs, the controller
  clock then set to the distance already covered). Of several holders, those past the point
  depart first; two before it can never pass (any move brings them closer than e through it).
* **stretches**: maximal chains of sections driven in both directions, joined at nodes where
  no other section is used (nobody can wait aside). One counting controller per stretch keeps the
  two directions apart (the cars inside it, all one way); inside it the pieces are lanes like any
  other, where cars stand and queue; a car starting inside one is counted from time 0.
* **standing places**: a car waiting to pass point w stands e, 2e, ... before w on the piece
  that ends at w, never less than e from a point another car uses and never on the piece's entry
  point (a car standing there has not left the point its plan says it passed: issue 23);
  ``capacity`` is how many fit.
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass, field
from fractions import Fraction

from traffic.network import Leg, Network
from traffic.scenario import Scenario

Lane = tuple[str, bool]
"""(piece, forward)."""


class GeometryError(Exception):
    """A scenario this construction does not support (reported as bad input)."""


@dataclass(frozen=True)
class Hold:
    car: str
    passage: int
    """Which passage of the car releases it: leg index entered (0: departure), or len(legs): goal."""
    reset: Fraction
    """Controller clock value at release: distance the car is past the point then (0 or delta)."""


@dataclass(frozen=True)
class Stretch:
    name: str
    sections: tuple[str, ...]
    starters: tuple[tuple[str, int, bool], ...] = ()
    """Cars counted in it from time 0, all one way: (car, passage that enters it (0: it starts
    inside), orientation)."""


@dataclass(frozen=True)
class Geometry:
    scenario: Scenario
    network: Network
    points: dict[str, dict[str, Fraction]]
    """car -> point -> path position, for every point on the car's whole path."""
    route_points: dict[str, tuple[str, ...]]
    """car -> the points of its route: entry of each leg, then its goal point."""
    users: dict[str, set[str]]
    controlled: set[str]
    holds: dict[str, tuple[Hold, ...]]
    """point -> its holders: those past it (they depart first, any order), then at most one before it."""
    goal_near: dict[str, tuple[str, ...]]
    """car -> points less than e beyond its goal: its arrival passes them too."""
    stretch_of: dict[str, Stretch]
    """section -> its two-way stretch (sections driven in one direction only: absent)."""
    lanes: dict[Lane, list[str]] = field(default_factory=dict)
    """directed piece -> cars that drive it or start at its exit (scenario order)."""
    capacity: dict[Lane, int] = field(default_factory=dict)
    """directed piece -> how many cars may stand on it (places e, 2e, ... before its exit)."""
    start_lane: dict[str, Lane] = field(default_factory=dict)
    """car -> the directed piece ending at its start (the car stands at its exit)."""
    tight: bool = False
    """Whether lanes count only the cars that stand or will stand on them (:meth:`crowded`): a car
    entering a crowded lane whose stand count is full may then take the count of a counted car
    still driving it (without ``tight``, inside a stretch, a car is counted exactly when there is room)."""

    def direction(self, leg: Leg) -> str:
        """``fwd`` or ``bwd``: how ``leg`` drives its stretch (from the stretch's first node or not)."""
        st = self.in_stretch(leg)
        return "fwd" if _orientation(self.scenario, self.network, leg, set(st.sections)) else "bwd"

    def in_stretch(self, leg: Leg) -> Stretch | None:
        return self.stretch_of.get(self.network.piece(leg.piece).section)

    def may_wait(self, car: str, index: int) -> bool:
        """Whether ``car`` may stand before its passage ``index`` (0: at its start, always;
        len(legs): before its goal)."""
        if index == 0:
            return True
        prev = self.network.routes[car][index - 1]
        return self.capacity.get((prev.piece, prev.forward), 0) >= 1

    def fifo(self, lane: Lane) -> bool:
        """Whether the lane needs a queue: two or more cars drive it and may stand on it. (A car
        standing at its exit at time 0 holds that point: nobody passes it before it departs.)"""
        return len(self.drivers(lane)) >= 2 and self.capacity.get(lane, 0) >= 1

    def crowded(self, lane: Lane | None) -> bool:
        """Whether the lane needs a stand count besides its queue: more cars drive it than can
        stand on it, with ``tight`` or inside a two-way stretch. Only the cars that stand or may
        stand on it are counted then; the others drive it through without waiting before its
        exit (docs/traffic.md, "Tight queues" and "Counting stretches")."""
        return (lane is not None and (self.tight or self.network.piece(lane[0]).section in self.stretch_of)
                and self.fifo(lane) and self.capacity[lane] < len(self.drivers(lane)))

    def drivers(self, lane: Lane) -> list[str]:
        return [c for c in self.lanes.get(lane, []) if self.start_lane.get(c) != lane]


def analyse(scenario: Scenario, network: Network, tight: bool = False) -> Geometry:
    """The geometry of ``scenario``; ``tight``: lanes count only the cars that stand (:meth:`Geometry.crowded`)."""
    e = scenario.params.security_distance
    pieces_of: dict[str, list] = defaultdict(list)
    for p in network.pieces:
        pieces_of[p.section].append(p)
    points: dict[str, dict[str, Fraction]] = {}
    start_lane: dict[str, Lane] = {}
    for car in scenario.cars:
        pos, offset = {}, Fraction(0)
        first = True
        for step in scenario.path(car.path).steps:
            ordered = pieces_of[step.section] if step.forward else pieces_of[step.section][::-1]
            for piece in ordered:
                entry, exit_ = (piece.start, piece.end) if step.forward else (piece.end, piece.start)
                if first:
                    pos.setdefault(entry, offset)
                    first = False
                offset += piece.length
                pos.setdefault(exit_, offset)
                if offset == car.start:
                    start_lane[car.id] = (piece.name, step.forward)
        points[car.id] = pos
    route_points = {}
    for car in scenario.cars:
        legs = network.routes[car.id]
        names = [_entry(network, leg) for leg in legs] + [_exit(network, legs[-1])]
        route_points[car.id] = tuple(names)
    users: dict[str, set[str]] = defaultdict(set)
    near: dict[str, list[tuple[str, Fraction]]] = defaultdict(list)
    goal_near: dict[str, tuple[str, ...]] = {}
    for car in scenario.cars:
        for name in route_points[car.id]:
            users[name].add(car.id)
        beyond = []
        for name, p in points[car.id].items():
            if 0 < abs(p - car.start) < e:
                users[name].add(car.id)
                near[name].append((car.id, p - car.start))
            if 0 < p - car.goal < e:
                users[name].add(car.id)
                beyond.append(name)
        goal_near[car.id] = tuple(beyond)
    holds: dict[str, list[Hold]] = {}
    for car in scenario.cars:
        legs = network.routes[car.id]
        rp = route_points[car.id]
        candidates = [(rp[0], 0, Fraction(0))]
        for name, pairs in near.items():
            for holder, d in pairs:
                if holder != car.id:
                    continue
                if d < 0:
                    candidates.append((name, 0, -d))
                elif name in rp:
                    candidates.append((name, rp.index(name), Fraction(0)))
                else:
                    candidates.append((name, len(legs), Fraction(0)))
        for name, passage, reset in candidates:
            holds.setdefault(name, []).append(Hold(car.id, passage, reset))
    for name, hs in holds.items():
        before = [h for h in hs if h.reset == 0]
        hs.sort(key=lambda h: h.reset == 0)
        if len(before) >= 2 and any(h.passage == len(network.routes[h.car]) for h in before):
            raise GeometryError(
                f"cars {', '.join(h.car for h in before)} start less than the security distance {e} before"
                f" point {name} and one of them ends before it (not supported)")
    stretch_of = _stretches(scenario, network, holds)
    controlled = {name for name, who in users.items() if len(who) >= 2}
    holds = {n: tuple(h) for n, h in holds.items() if n in controlled}
    geometry = Geometry(scenario, network, points, route_points, dict(users), controlled, holds, goal_near, stretch_of,
                        start_lane=start_lane, tight=tight)
    _queues(scenario, geometry)
    return geometry


def _entry(network: Network, leg: Leg) -> str:
    piece = network.piece(leg.piece)
    return piece.start if leg.forward else piece.end


def _exit(network: Network, leg: Leg) -> str:
    piece = network.piece(leg.piece)
    return piece.end if leg.forward else piece.start


def _stretches(scenario: Scenario, network: Network, holds) -> dict[str, Stretch]:
    directions: dict[str, set[bool]] = defaultdict(set)
    for legs in network.routes.values():
        for leg in legs:
            directions[network.piece(leg.piece).section].add(leg.forward)
    two_way = {s for s, d in directions.items() if len(d) == 2}
    used_at: dict[str, set[str]] = defaultdict(set)
    for s in directions:
        sec = scenario.section(s)
        used_at[sec.start].add(s)
        used_at[sec.end].add(s)
    parent = {s: s for s in two_way}

    def find(s: str) -> str:
        while parent[s] != s:
            s = parent[s]
        return s

    for used in used_at.values():
        if len(used) == 2 and used <= two_way:
            a, b = sorted(used)
            parent[find(a)] = find(b)
    groups: dict[str, list[str]] = defaultdict(list)
    for s in sorted(two_way):
        groups[find(s)].append(s)
    out: dict[str, Stretch] = {}
    for members in groups.values():
        parts = [members]
        inside = [s for s in _starters(scenario, network, set(members), holds) if s[1] == 0]
        if len({fwd for _, _, fwd in inside}) > 1:  # cars inside both ways: keep the sections apart
            parts = [[s] for s in members]
        for part in parts:
            stretch = Stretch("_".join(part), tuple(part), _holders(_starters(scenario, network, set(part), holds)))
            for s in part:
                out[s] = stretch
    return out


def _holders(starters: list) -> tuple:
    """The cars counted in a stretch from time 0, one direction only: those inside it at time 0
    (all one way: two ways are split apart, or rejected on one section), else those holding the
    point where they enter it when they all go one way. The others enter it as anyone does:
    counting them from time 0 only spares the search dead ends (a car coming the other way could
    not leave the stretch at their point before they pass it)."""
    inside = [s for s in starters if s[1] == 0]
    ways = {fwd for _, _, fwd in (inside or starters)}
    if len(ways) != 1:
        return ()
    (way,) = ways
    return tuple(s for s in starters if s[2] == way)


def _starters(scenario, network, sections: set[str], holds) -> list:
    """(car, passage, direction) of the cars that may be counted in the stretch from time 0: those
    whose first leg is inside ``sections``, and those holding the point where they enter it (nobody
    coming the other way could leave the stretch there before they pass). The direction is the
    orientation along the stretch's chain (:func:`_orientation`)."""
    held = {(h.car, h.passage) for hs in holds.values() for h in hs}
    out = []
    for car, legs in network.routes.items():
        first = next((i for i, leg in enumerate(legs) if network.piece(leg.piece).section in sections), None)
        if first is not None and (first == 0 or (car, first) in held):
            out.append((car, first, _orientation(scenario, network, legs[first], sections)))
    return out


def _orientation(scenario, network, leg: Leg, sections: set[str]) -> bool:
    """Whether ``leg`` drives its stretch from the stretch's first node (an orientation fixed by
    the chain of ``sections``: walk from the lowest-named section)."""
    order = _chain(scenario, sections)
    sec = network.piece(leg.piece).section
    for name, forward in order:
        if name == sec:
            return leg.forward == forward
    raise AssertionError(sec)


def _chain(scenario, sections: set[str]) -> list[tuple[str, bool]]:
    """The stretch as a chain of (section, orientation) from one end."""
    secs = {s: scenario.section(s) for s in sections}
    degree: dict[str, int] = defaultdict(int)
    for s in secs.values():
        degree[s.start] += 1
        degree[s.end] += 1
    ends = sorted(n for n, d in degree.items() if d == 1)
    node = ends[0] if ends else secs[min(secs)].start
    out, left = [], dict(secs)
    while left:
        nxt = next((s for s in sorted(left) if node in (left[s].start, left[s].end)), None)
        if nxt is None:
            break
        sec = left.pop(nxt)
        forward = sec.start == node
        out.append((nxt, forward))
        node = sec.end if forward else sec.start
    return out


def _queues(scenario: Scenario, g: Geometry) -> None:
    """Lanes (directed pieces), their members and standing capacity."""
    e = scenario.params.security_distance
    network = g.network
    for car, legs in network.routes.items():
        for leg in legs:
            g.lanes.setdefault((leg.piece, leg.forward), []).append(car)
    for car, lane in g.start_lane.items():
        g.lanes.setdefault(lane, []).append(car)
    for lane in list(g.lanes):
        piece = network.piece(lane[0])
        sec = scenario.section(piece.section)
        cut = [p for p in network.pieces if p.section == piece.section]
        ordered = cut if lane[1] else cut[::-1]
        along, entry_along = Fraction(0), None
        for p in ordered:
            if p.name == piece.name:
                entry_along = along
            along += p.length
        behind = [(Fraction(0), sec.start if lane[1] else sec.end)]
        along = Fraction(0)
        for p in ordered:
            if p.name == piece.name:
                break
            along += p.length
            behind.append((along, p.end if lane[1] else p.start))
        lower = max([entry_along] + [a + e for a, point in behind[:-1] if len(g.users.get(point, ())) >= 2]
                    + ([e] if entry_along == 0 and len(g.users.get(behind[0][1], ())) >= 2 else []))
        exit_along = entry_along + piece.length
        places = int((exit_along - lower) // e) if exit_along - lower >= e else 0
        if places and lower == entry_along and (exit_along - lower) % e == 0:
            places -= 1  # the last place would be the entry point itself (module docstring)
        g.capacity[lane] = places
