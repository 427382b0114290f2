"""SUMO in (issue 23): a SUMO network (``.net.xml``) and its routes (``.rou.xml``) as scenario YAML.

Read with sumolib; the mapping onto the single-lane model of docs/traffic.md ("SUMO"): junctions
-> nodes (their coordinates), one-lane edges -> sections, one each, driven forward only (the two
opposite edges of a street are two sections, as they are two lanes in SUMO), routes -> paths
(section lists), vehicles -> cars (``departPos`` on the first edge, ``arrivalPos`` on the last).
What has no counterpart is refused with a :class:`SumoError` naming the element: internal junction
lanes, more than one lane, a route that does not follow connected edges, a U-turn, trips and flows,
a departure after time 0. The ids are made identifiers by :func:`sumo_name`, which
:mod:`traffic.sumo_replay` applies to the same network to find each section's edge again.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import TYPE_CHECKING

from traffic.scenario import ScenarioError
from traffic.scenario_yaml import parse

if TYPE_CHECKING:
    import sumolib


class SumoError(Exception):
    """A SUMO file that cannot be mapped onto a scenario; the message names the file and the element."""


def sumo_name(sumo_id: str) -> str:
    """A SUMO id as a scenario identifier: other characters become ``_``, a leading digit gets ``_``."""
    name = re.sub(r"[^A-Za-z0-9_]", "_", sumo_id)
    return name if re.match(r"[A-Za-z_]", name) else "_" + name


def car_name(sumo_id: str) -> str:
    """A SUMO vehicle id as a car id (letters, digits and ``_``)."""
    return re.sub(r"[^A-Za-z0-9_]", "_", sumo_id) or "_"


def read_net(path: str | Path) -> sumolib.net.Net:
    """The network with its internal edges (so they can be refused); :class:`SumoError` if unreadable."""
    import sumolib  # only for SUMO files: it takes a third of a second to import

    if not Path(path).is_file():
        raise SumoError(f"{path}: no such file")
    try:
        return sumolib.net.readNet(str(path), withInternal=True)
    except Exception as exc:  # sumolib raises the SAX parser's errors and plain ones
        raise SumoError(f"{path}: not a SUMO network: {exc}") from None


def edge_table(net: sumolib.net.Net) -> dict[str, sumolib.net.edge.Edge]:
    """Section name -> the SUMO edge it was imported from (normal edges only)."""
    return {sumo_name(e.getID()): e for e in net.getEdges(withInternal=False)}


@dataclass(frozen=True)
class _Car:
    id: str
    route: str
    edges: tuple[str, ...]
    start: Fraction
    arrival: Fraction | None
    speed: Fraction | None


def import_sumo(net_path: str | Path, routes_path: str | Path, params: dict[str, str] | None = None) -> str:
    """The scenario YAML text of a SUMO network and routes; checked by traffic's reader."""
    net = read_net(net_path)
    sections = _sections(net, net_path)
    cars = _read_routes(routes_path, net)
    lengths = {edge_id: length for edge_id, _, _, length in sections}
    lines = [f"# Imported from {Path(net_path).name} and {Path(routes_path).name} by `traffic import`.",
             f"name: {sumo_name(Path(net_path).name.split('.')[0])}"]
    if params:
        lines.append("params:")
        lines += [f"  {key}: {value}" for key, value in params.items()]
    used = sorted({n for _, a, b, _ in sections for n in (a, b)})
    lines.append("nodes:")
    for node in net.getNodes():
        name = sumo_name(node.getID())
        if name in used:
            x, y = node.getCoord()[:2]
            lines.append(f"  {name}: {{x: {_decimal(x)}, y: {_decimal(y)}}}")
    lines.append("sections:")
    lines += [f"  - {{name: {sumo_name(edge_id)}, from: {a}, to: {b}, length: {_decimal(length)}}}"
              for edge_id, a, b, length in sections]
    paths: dict[str, tuple[str, ...]] = {}
    for car in cars:
        if paths.setdefault(car.route, car.edges) != car.edges:
            raise SumoError(f"{routes_path}: route {car.route}: two routes with this name")
    if not cars:
        raise SumoError(f"{routes_path}: no vehicles (expected at least one)")
    lines.append("paths:")
    for route, edges in paths.items():
        lines.append(f"  {route}: {{sections: [{', '.join(sumo_name(e) for e in edges)}]}}")
    lines.append("cars:")
    for car in cars:
        before_last = sum((lengths[e] for e in car.edges[:-1]), Fraction(0))
        goal = before_last + (lengths[car.edges[-1]] if car.arrival is None else car.arrival)
        speed = "" if car.speed is None else f", speed: {car.speed}"
        lines.append(f"  - {{id: {car.id}, path: {car.route}, start: {car.start}, goal: {goal}{speed}}}")
    text = "\n".join(lines) + "\n"
    try:
        parse(text, str(net_path))
    except ScenarioError as exc:  # e.g. two vehicles closer than e: the reader's rules at time 0
        raise SumoError(f"{routes_path}: the scenario it makes is refused: "
                        + "; ".join(d.message for d in exc.diagnostics)) from None
    return text


def _decimal(value: float | Fraction) -> str:
    """A number as exact YAML text: SUMO's decimals as written (the shortest repr of the float)."""
    if isinstance(value, Fraction):
        return str(value)
    text = repr(float(value))
    return text[:-2] if text.endswith(".0") else text


def _exact(value: float) -> Fraction:
    return Fraction(repr(float(value)))


def _sections(net: sumolib.net.Net, source: str | Path) -> list[tuple[str, str, str, Fraction]]:
    """(SUMO edge id, from, to, length) per section: one per one-lane edge."""
    for edge in net.getEdges(withInternal=True):
        if edge.getFunction() == "internal":
            junction = edge.getID()[1:].rsplit("_", 1)[0]
            raise SumoError(f"{source}: junction {junction} has internal lanes (edge {edge.getID()}): our nodes"
                            " are points; build the network with `netconvert --no-internal-links`")
        if edge.getFunction() not in ("", "normal"):
            raise SumoError(f"{source}: edge {edge.getID()} is a {edge.getFunction()} (expected roads only)")
    out = []
    named: dict[str, str] = {}
    for edge in net.getEdges(withInternal=False):
        a, b = edge.getFromNode().getID(), edge.getToNode().getID()
        if edge.getLaneNumber() != 1:
            raise SumoError(f"{source}: edge {edge.getID()} has {edge.getLaneNumber()} lanes (expected one lane"
                            " per direction: a section of ours is a single lane)")
        if a == b:
            raise SumoError(f"{source}: edge {edge.getID()} starts and ends at junction {a} (a loop)")
        name = sumo_name(edge.getID())
        if named.setdefault(name, edge.getID()) != edge.getID():
            raise SumoError(f"{source}: edges {named[name]} and {edge.getID()} both become section {name}"
                            " (expected edge ids that differ in letters, digits or _)")
        out.append((edge.getID(), sumo_name(a), sumo_name(b), _exact(edge.getLanes()[0].getLength())))
    return out


def _read_routes(path: str | Path, net: sumolib.net.Net) -> list[_Car]:
    """The vehicles of a routes file with their routes, checked against the network."""
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as exc:
        raise SumoError(f"{path}: cannot read the routes: {exc}") from None
    named = {r.get("id"): r.get("edges", "") for r in root.findall("route")}
    cars = []
    for element in root:
        tag, ident = element.tag, element.get("id", "?")
        if tag in ("route", "vType"):
            continue
        if tag != "vehicle":
            raise SumoError(f"{path}: {tag} {ident}: expected vehicles with a fixed route"
                            " (trips, flows and distributions have no counterpart)")
        if _number(element, "depart", "0", path) != 0:
            raise SumoError(f"{path}: vehicle {ident} departs at {element.get('depart')} (every car of a scenario"
                            " starts at time 0)")
        nested = element.find("route")
        if nested is not None:
            route, edges = sumo_name(ident) + "_route", nested.get("edges", "")
        elif element.get("route") in named:
            route, edges = sumo_name(element.get("route")), named[element.get("route")]
        else:
            raise SumoError(f"{path}: vehicle {ident}: unknown route {element.get('route')!r}")
        checked = _check_route(edges.split(), net, f"{path}: vehicle {ident}")
        start = _number(element, "departPos", "0", path)
        arrival = element.get("arrivalPos")
        speed = _number(element, "departSpeed", "0", path)
        cars.append(_Car(car_name(ident), route, checked, start,
                         None if arrival is None else _number(element, "arrivalPos", "0", path),
                         speed if speed else None))
    return cars


def _number(element: ET.Element, key: str, default: str, path: str | Path) -> Fraction:
    text = element.get(key, default)
    try:
        value = Fraction(text)
    except ValueError:
        value = Fraction(-1)
    if value < 0:
        raise SumoError(f"{path}: {element.tag} {element.get('id', '?')}: {key}={text!r} (expected a number"
                        " >= 0; SUMO's keywords such as random, free, max or base have no counterpart)")
    return value


def _check_route(edges: list[str], net: sumolib.net.Net, where: str) -> tuple[str, ...]:
    """The route's edges, refused unless they are known, connected, without U-turns and repeats."""
    if not edges:
        raise SumoError(f"{where}: empty route")
    for edge in edges:
        if not net.hasEdge(edge) or net.getEdge(edge).getFunction() == "internal":
            raise SumoError(f"{where}: unknown edge {edge!r}")
    roads: set[frozenset[str]] = set()
    for i, edge_id in enumerate(edges):
        edge = net.getEdge(edge_id)
        road = frozenset((edge.getFromNode().getID(), edge.getToNode().getID()))
        if road in roads:
            raise SumoError(f"{where}: edge {edge_id} drives the road between {' and '.join(sorted(road))} a second"
                            " time (expected a simple path)")
        roads.add(road)
        if i + 1 == len(edges):
            break
        following = net.getEdge(edges[i + 1])
        if following.getFromNode() != edge.getToNode():
            raise SumoError(f"{where}: edge {edge_id} ends at junction {edge.getToNode().getID()} but the next edge"
                            f" {following.getID()} starts at {following.getFromNode().getID()}")
        if following.getToNode() == edge.getFromNode():
            raise SumoError(f"{where}: U-turn from edge {edge_id} to {following.getID()} (our model has none)")
        if following not in edge.getOutgoing():
            raise SumoError(f"{where}: the network has no connection from edge {edge_id} to {following.getID()}")
    return tuple(edges)
