"""SUMO out (issue 23): drive a solution's refined trajectories in SUMO and collect what SUMO reports.

Every car of a ``traffic solve --json`` solution becomes a SUMO vehicle on the edges of its path
(each section is the edge of its name: :func:`traffic.sumo_import.edge_table`), inserted at time 0 at its
start with its initial speed, and driven by libsumo step by step: SUMO's step length is the
solution's time step, and before each step every car gets the speed the trajectory holds over it
(``speedMode 0``: SUMO applies it as given; Euler integration, so SUMO's position after the step
is ours). SUMO checks collisions (``--collision.action warn``, junctions included), emergency
braking (any deceleration above ``max_deceleration``) and teleports. How vehicle length, minimum
gap and e are chosen: docs/traffic.md ("SUMO").
"""

from __future__ import annotations

import tempfile
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import Any
from xml.sax.saxutils import quoteattr

from traffic.sumo_import import SumoError, edge_table, read_net, sumo_name

VEHICLE_TYPE = "DEFAULT_VEHTYPE"
EXIT_INCIDENT = 4
"""``traffic sumo``: SUMO reported a collision, an emergency brake or a teleport. Not exit 1: SUMO
computes in floating point with its own tolerances, so its report is a finding to investigate,
not a proof that the solution is unsafe (docs/traffic.md, "SUMO")."""
SUMO_TOLERANCE = 0.001
"""SUMO's NUMERICAL_EPS: it reports a collision only when a gap is below minus this much. The vehicles
are half of it longer than e: SUMO then reports cars closer than e - 0.0005, and cars exactly e apart
(floating-point positions) stay 0.0005 clear of a report (docs/traffic.md, "SUMO")."""
POSITION_TOLERANCE = 1e-6
"""Largest position difference (distance units) accepted between SUMO's car and the trajectory."""


@dataclass(frozen=True)
class _Car:
    """A car of the solution as SUMO drives it: its edges and its trajectory."""

    id: str
    edges: tuple[str, ...]
    depart: Fraction
    """The start as a position on the first edge."""
    arrival: Fraction
    """The goal as a position on the last edge."""
    start: Fraction
    """The start on the trajectory's scale (from the first node of the car's path)."""
    positions: tuple[Fraction, ...]
    speeds: tuple[Fraction, ...]


@dataclass(frozen=True)
class Replay:
    """What SUMO reported while driving a solution (the counts of ``traffic sumo --json``)."""

    steps: int
    collisions: int
    emergency_brakes: int
    teleports: int
    max_position_error: float
    """Largest distance between SUMO's position of a car and the trajectory's, over all steps."""
    incidents: tuple[str, ...]
    """SUMO's collisions, one line each."""

    @property
    def clean(self) -> bool:
        return self.collisions == self.emergency_brakes == self.teleports == 0

    @property
    def faithful(self) -> bool:
        """SUMO drove every car where the trajectory puts it (else the replay itself is wrong)."""
        return self.max_position_error <= POSITION_TOLERANCE

    def to_json(self) -> dict[str, Any]:
        return {"steps": self.steps, "collisions": self.collisions, "emergency_brakes": self.emergency_brakes,
                "teleports": self.teleports, "max_position_error": self.max_position_error,
                "incidents": list(self.incidents)}

    def to_text(self) -> str:
        verdict = "no incident" if self.clean else "INCIDENTS"
        lines = [f"SUMO: {verdict}: {self.collisions} collisions, {self.emergency_brakes} emergency brakes,"
                 f" {self.teleports} teleports over {self.steps} steps (positions within"
                 f" {self.max_position_error:.2g} of the trajectory)"]
        return "\n".join(lines + [f"  {line}" for line in self.incidents]) + "\n"


def replay(solution: dict[str, Any], net_path: str | Path, fcd: str | Path | None = None) -> Replay:
    """Drive ``solution`` (the JSON of ``traffic solve --json`` with a validated trajectory: ``valid``
    true, status ``solved``, or ``timeout`` for the best plan of a run with ``--timeout``) on the network."""
    if solution.get("valid") is not True or solution.get("status") not in ("solved", "timeout"):
        raise SumoError(f"the solution's status is {solution.get('status')!r} with no validated trajectory"
                        " (expected \"valid\": true)")
    params = {key: Fraction(value) for key, value in solution["parameters"].items() if key != "timing_tolerance"
              and value is not None}
    cars = _cars(solution, edge_table(read_net(net_path)), net_path, params["time_step"])
    import libsumo  # only when replaying: it loads SUMO's simulation library

    with tempfile.TemporaryDirectory(prefix="traffic-sumo-") as work:
        routes, stats = Path(work) / "replay.rou.xml", Path(work) / "statistics.xml"
        routes.write_text(_routes_xml(cars, params), encoding="utf-8")
        command = ["sumo", "--net-file", str(net_path), "--route-files", str(routes),
                   "--step-length", str(float(params["time_step"])), "--collision.action", "warn",
                   "--collision.check-junctions", "true", "--collision.mingap-factor", "0",
                   "--statistic-output", str(stats), "--no-step-log", "true", "--no-warnings", "true"]
        if fcd is not None:
            command += ["--fcd-output", str(fcd)]
        try:
            libsumo.start(command)
            try:
                incidents, error = _drive(libsumo, cars, int(solution["steps"]))
            finally:
                libsumo.close()
        except (libsumo.TraCIException, libsumo.FatalTraCIError) as exc:
            raise SumoError(f"{net_path}: SUMO cannot drive the solution: {exc}") from None
        collisions, brakes, teleports = _statistics(stats)
    return Replay(int(solution["steps"]), collisions, brakes, teleports, error, tuple(incidents))


def _cars(solution: dict[str, Any], edges: dict, net_path: str | Path, time_step: Fraction) -> list[_Car]:
    """Each car with the SUMO edges from the one holding its start to the one holding its goal."""
    out = []
    for car in solution["cars"]:
        start, goal = Fraction(car["start"]), Fraction(car["goal"])
        route, offset, first = [], Fraction(0), Fraction(0)
        for piece in car["path"]:
            length = Fraction(piece["length"])
            if offset + length <= start or offset >= goal:  # driven before the start or after the goal
                offset += length
                continue
            edge = edges.get(piece["section"])
            if edge is None or (sumo_name(edge.getFromNode().getID()), sumo_name(edge.getToNode().getID())) != (
                    piece["from"], piece["to"]):
                raise SumoError(f"{net_path}: car {car['id']}: no edge {piece['section']} from junction"
                                f" {piece['from']} to {piece['to']} (expected the network it was imported from)")
            if Fraction(repr(edge.getLanes()[0].getLength())) != length:
                raise SumoError(f"{net_path}: car {car['id']}: edge {edge.getID()} is {edge.getLanes()[0].getLength()}"
                                f" long, section {piece['section']} {length} (expected the network it was imported"
                                " from)")
            if not route:
                first = offset
            route.append(edge.getID())
            last = offset
            offset += length
        positions, speeds = tuple(map(Fraction, car["positions"])), tuple(map(Fraction, car["speeds"]))
        for k in range(len(positions) - 1):
            if positions[k + 1] != positions[k] + time_step * speeds[k]:
                raise SumoError(f"car {car['id']}: positions[{k + 1}] is not positions[{k}] + time_step *"
                                f" speeds[{k}] (expected the trajectory of `traffic solve --json`)")
        out.append(_Car(car["id"], tuple(route), start - first, goal - last, start, positions, speeds))
    return out


def _routes_xml(cars: list[_Car], params: dict[str, Fraction]) -> str:
    """One vehicle type (length e, no minimum gap, our acceleration bounds) and the cars at time 0."""
    e, decel = float(params["security_distance"]) + SUMO_TOLERANCE / 2, float(params["max_deceleration"])
    lines = ["<routes>",
             f'    <vType id="{VEHICLE_TYPE}" length="{e!r}" minGap="0" accel="{float(params["max_acceleration"])!r}"'
             f' decel="{decel!r}" emergencyDecel="{decel!r}" maxSpeed="{float(params["max_speed"])!r}"'
             ' speedFactor="1" sigma="0"/>']
    for car in cars:
        lines.append(f'    <vehicle id={quoteattr(car.id)} type="{VEHICLE_TYPE}" depart="0" departLane="0"'
                     f' departPos="{float(car.depart)!r}" departSpeed="{float(car.speeds[0])!r}"'
                     f' arrivalPos="{float(car.arrival)!r}" insertionChecks="none">')
        lines.append(f'        <route edges="{" ".join(car.edges)}"/>')
        lines.append("    </vehicle>")
    return "\n".join(lines + ["</routes>"]) + "\n"


def _drive(libsumo: Any, cars: list[_Car], steps: int) -> tuple[list[str], float]:
    """Step SUMO through the trajectory; SUMO's collisions (a line each) and the largest position error."""
    libsumo.simulationStep()  # inserts every car at time 0
    collisions: list[str] = []
    pairs: set[tuple[str, str]] = set()
    error = 0.0
    driving = {car.id: car for car in cars}
    missing = sorted(set(driving) - set(libsumo.vehicle.getIDList()))
    if missing:
        raise SumoError(f"SUMO did not insert car {missing[0]} at its start")
    for vehicle in libsumo.vehicle.getIDList():
        libsumo.vehicle.setSpeedMode(vehicle, 0)
    for k in range(steps):
        for car_id, car in driving.items():
            libsumo.vehicle.setSpeed(car_id, float(car.speeds[k]))
        libsumo.simulationStep()
        for c in libsumo.simulation.getCollisions():  # SUMO repeats a collision while it lasts: its first step
            if (c.collider, c.victim) not in pairs:
                pairs.add((c.collider, c.victim))
                collisions.append(f"step {k + 1}: {c.collider} hit {c.victim} ({c.type}) on {c.lane} at {c.pos:.2f}")
        present = set(libsumo.vehicle.getIDList())
        for car_id in list(driving):
            car = driving[car_id]
            if car_id not in present:
                del driving[car_id]
                continue
            sumo_at = float(car.start) + libsumo.vehicle.getDistance(car_id)
            error = max(error, abs(sumo_at - float(car.positions[k + 1])))
    return collisions, error


def _statistics(path: Path) -> tuple[int, int, int]:
    """Collisions, emergency brakes and teleports from SUMO's statistic output."""
    root = ET.parse(path).getroot()
    safety, teleports = root.find("safety"), root.find("teleports")
    return (int(safety.get("collisions", "0")), int(safety.get("emergencyBraking", "0")),
            int(teleports.get("total", "0")))
