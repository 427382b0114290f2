"""SUMO in and out (issue 23, docs/traffic.md "SUMO"): `traffic import` and `traffic sumo` with real SUMO.

The shipped networks of models/traffic/sumo/ are made again from their README's commands, imported,
solved and driven in SUMO (libsumo) with 0 collisions; what cannot be mapped is refused with exit 2
naming the element; SUMO's collision and emergency-brake checks are shown to fire, the collision
check for cars more than 0.0005 closer than the security distance.
"""

from __future__ import annotations

import json
import random
import re
import subprocess
import xml.etree.ElementTree as ET
from fractions import Fraction
from pathlib import Path

import pytest
import sumo
from in_process import run_command

from traffic.cli import main
from traffic.random_instances import random_instance
from traffic.scenario_yaml import load, parse
from traffic.solve import solve, to_json
from traffic.sumo_import import import_sumo
from traffic.sumo_replay import EXIT_INCIDENT, replay

ROOT = Path(__file__).resolve().parent.parent
SUMO_MODELS = ROOT / "models" / "traffic" / "sumo"
NETWORKS = ("crossing", "grid3x2")
BIN = Path(sumo.SUMO_HOME) / "bin"


def traffic(*argv: str | Path, cwd: Path):
    return run_command(main, [str(a) for a in argv], cwd)


def sumo_tool(*argv: str | Path, cwd: Path) -> None:
    done = subprocess.run([str(BIN / str(argv[0])), *map(str, argv[1:])], cwd=cwd, capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 0, done.stderr


def readme_commands() -> dict[str, str]:
    """The network-making commands of models/traffic/sumo/README.md, by output file."""
    text = (SUMO_MODELS / "README.md").read_text()
    block = re.search(r"```sh\n(.*?)```", text, re.S).group(1)
    commands = [line for line in block.replace("\\\n", " ").splitlines() if line and not line.startswith("#")]
    return {re.search(r"-o (\S+)", c).group(1): c for c in commands}


def without_header(path: Path) -> str:
    return re.sub(r"<!-- generated on .*?-->", "", path.read_text(), count=1, flags=re.S)


@pytest.mark.parametrize("network", NETWORKS)
def test_readme_commands_make_the_shipped_networks(network, tmp_path):
    command = readme_commands()[f"{network}.net.xml"].split()
    for name in SUMO_MODELS.glob(f"{network}.*.xml"):
        if not name.name.endswith((".net.xml", ".rou.xml")):
            (tmp_path / name.name).write_text(name.read_text())
    sumo_tool(*command, cwd=tmp_path)
    assert without_header(tmp_path / f"{network}.net.xml") == without_header(SUMO_MODELS / f"{network}.net.xml")


def test_import_crossing(tmp_path):
    done = traffic("import", SUMO_MODELS / "crossing.net.xml", "--routes", SUMO_MODELS / "crossing.rou.xml",
                   "-o", "crossing.yaml", "--param", "security_distance=4", cwd=tmp_path)
    assert (done.returncode, done.stderr) == (0, "")
    scenario = load(tmp_path / "crossing.yaml")
    assert scenario.params.security_distance == 4
    assert {(n.name, n.x, n.y) for n in scenario.nodes} == {("C", 20, 20), ("W", 0, 20), ("E", 40, 20),
                                                            ("N", 20, 40), ("S", 20, 0)}
    assert {(s.name, s.start, s.end, s.length) for s in scenario.sections} == {
        ("WC", "W", "C", 20), ("CE", "C", "E", 20), ("SC", "S", "C", 20), ("CN", "C", "N", 20)}
    assert scenario.path_nodes("west_east") == ("W", "C", "E")
    assert [(c.id, c.path, c.start, c.goal) for c in scenario.cars] == [
        ("w1", "west_east", 5, 40), ("w2", "west_east", 0, 40), ("s1", "south_north", 4, 40)]


def test_import_grid_maps_each_edge_to_a_one_way_section():
    scenario = parse(import_sumo(SUMO_MODELS / "grid3x2.net.xml", SUMO_MODELS / "grid3x2.rou.xml"), "grid3x2")
    # 7 streets of the 3 x 2 grid, each two SUMO edges (A0A1 and A1A0 ...): one section per edge, as
    # SUMO has one lane per edge, so the two directions of a street never exclude each other
    assert len(scenario.sections) == 14
    assert {(s.name, s.start, s.end) for s in scenario.sections} >= {("A0A1", "A0", "A1"), ("A1A0", "A1", "A0")}
    assert scenario.path_nodes("east_north") == ("A0", "B0", "B1", "C1")
    assert [(step.section, step.forward) for step in scenario.path("east_north").steps] == [
        ("A0B0", True), ("B0B1", True), ("B1C1", True)]
    car = scenario.car("c")
    assert (car.start, car.goal, car.speed) == (4, 60, 1)


ROUTES = """<routes>
    <route id="r" edges="{edges}"/>
    <vehicle id="v.1" route="r" depart="{depart}" departPos="{pos}"/>
    <vehicle id="v2" route="r" depart="0" departPos="0"/>
</routes>
"""


@pytest.mark.parametrize(("edges", "depart", "pos", "expected"), [
    ("A0A1 B0B1", "0", "5", "vehicle v.1: edge A0A1 ends at junction A1 but the next edge B0B1 starts at B0"),
    ("A0A1 A1A0", "0", "5", "vehicle v.1: U-turn from edge A0A1 to A1A0"),
    ("A0A1 A1B1 B1A1", "0", "5", "vehicle v.1: U-turn from edge A1B1 to B1A1"),
    ("A0A1 X", "0", "5", "vehicle v.1: unknown edge 'X'"),
    ("A0A1", "3", "5", "vehicle v.1 departs at 3 (every car of a scenario starts at time 0)"),
    ("A0A1", "0", "random", "vehicle v.1: departPos='random'"),
    ("A0A1", "0", "2", "car v2 starts 2 from car v_1 on section A0A1"),
])
def test_import_refuses_routes_it_cannot_map(edges, depart, pos, expected, tmp_path):
    (tmp_path / "r.rou.xml").write_text(ROUTES.format(edges=edges, depart=depart, pos=pos))
    done = traffic("import", SUMO_MODELS / "grid3x2.net.xml", "--routes", "r.rou.xml", "-o", "r.yaml", cwd=tmp_path)
    assert done.returncode == 2 and expected in done.stderr, done.stderr
    assert "Traceback" not in done.stderr and not (tmp_path / "r.yaml").exists()


def test_import_refuses_flows(tmp_path):
    (tmp_path / "f.rou.xml").write_text('<routes><flow id="f1" from="A0A1" to="A1B1" number="3"/></routes>')
    done = traffic("import", SUMO_MODELS / "grid3x2.net.xml", "--routes", "f.rou.xml", "-o", "f.yaml", cwd=tmp_path)
    assert done.returncode == 2 and "flow f1: expected vehicles with a fixed route" in done.stderr


@pytest.mark.parametrize(("options", "expected"), [
    (["--default.lanenumber", "2", "--no-internal-links"], "edge A0A1 has 2 lanes (expected one lane per direction"),
    ([], "junction A0 has internal lanes (edge :A0_0): our nodes are points; build the network with"
         " `netconvert --no-internal-links`"),
])
def test_import_refuses_networks_it_cannot_map(options, expected, tmp_path):
    sumo_tool("netgenerate", "--grid", "--grid.number", "2", "--grid.length", "20", *options, "-o", "n.net.xml",
              cwd=tmp_path)
    done = traffic("import", "n.net.xml", "--routes", SUMO_MODELS / "grid3x2.rou.xml", "-o", "n.yaml", cwd=tmp_path)
    assert done.returncode == 2 and expected in done.stderr, done.stderr


def solved(network: str) -> dict:
    scenario = parse(import_sumo(SUMO_MODELS / f"{network}.net.xml", SUMO_MODELS / f"{network}.rou.xml"), network)
    solution = solve(scenario)
    assert solution.status == "solved", solution.problems
    return to_json(solution)


@pytest.mark.parametrize("network", NETWORKS)
def test_every_shipped_network_solves_and_replays_without_incident(network, tmp_path):
    net = SUMO_MODELS / f"{network}.net.xml"
    assert traffic("import", net, "--routes", SUMO_MODELS / f"{network}.rou.xml", "-o", "s.yaml",
                   cwd=tmp_path).returncode == 0
    done = traffic("solve", "s.yaml", "--json", "--no-progress", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    (tmp_path / "s.json").write_text(done.stdout)
    done = traffic("sumo", "s.json", "--net", net, "--fcd", "s.fcd.xml", "--json", cwd=tmp_path)
    assert done.returncode == 0, done.stdout + done.stderr
    report = json.loads(done.stdout)
    steps = json.loads((tmp_path / "s.json").read_text())["steps"]
    assert (report["collisions"], report["emergency_brakes"], report["teleports"], report["steps"]) == (0, 0, 0, steps)
    assert report["max_position_error"] < 1e-9
    fcd = ET.parse(tmp_path / "s.fcd.xml").getroot()
    seen = {v.get("id") for t in fcd.iter("timestep") for v in t.iter("vehicle")}
    assert seen == {c["id"] for c in json.loads((tmp_path / "s.json").read_text())["cars"]}


def test_sumo_reports_cars_closer_than_the_security_distance():
    """w2 starts 5 behind w1 on WC (e = 3); in the first step w1 stands and w2 drives d. SUMO, with
    vehicles e + 0.0005 long, reports 2.99 and 2.9994 apart, not 2.9996 nor exactly e apart."""
    base = solved("crossing")
    first = {c["id"]: (c["speeds"][0], c["positions"][:2]) for c in base["cars"]}
    assert first["w1"] == ("0", ["5", "5"]) and first["w2"] == ("0", ["0", "0"])
    collisions = {}
    for drive in ("2", "20004/10000", "20006/10000", "201/100"):
        solution = json.loads(json.dumps(base))
        solution["steps"] = 1
        for car in solution["cars"]:
            car["positions"], car["speeds"] = car["positions"][:2], car["speeds"][:2]
        solution["cars"][1]["speeds"][0] = drive
        solution["cars"][1]["positions"][1] = drive
        result = replay(solution, SUMO_MODELS / "crossing.net.xml")
        collisions[drive] = result.collisions
        if drive == "201/100":
            assert result.incidents == ("step 1: w2 hit w1 (collision) on WC_0 at 2.01",)
    assert collisions == {"2": 0, "20004/10000": 0, "20006/10000": 1, "201/100": 1}


def test_sumo_command_exits_4_on_an_incident(tmp_path):
    """A braking harder than max_deceleration (1/2): SUMO's emergency brake, exit 4."""
    solution = solved("crossing")
    speeds = solution["cars"][2]["speeds"]
    k = next(i for i in range(len(speeds) - 1) if Fraction(speeds[i]) >= 1)
    speeds[k + 1] = "0"
    positions = solution["cars"][2]["positions"]
    for i in range(len(speeds) - 1):
        positions[i + 1] = str(Fraction(positions[i]) + Fraction(speeds[i]))
    (tmp_path / "s.json").write_text(json.dumps(solution))
    done = traffic("sumo", "s.json", "--net", SUMO_MODELS / "crossing.net.xml", "--json", cwd=tmp_path)
    assert done.returncode == EXIT_INCIDENT == 4
    report = json.loads(done.stdout)
    assert report["emergency_brakes"] == 1 and report["collisions"] == 0


def test_sumo_command_refuses_what_it_cannot_replay(tmp_path):
    solution = solved("crossing")
    (tmp_path / "s.json").write_text(json.dumps(solution))
    done = traffic("sumo", "s.json", "--net", SUMO_MODELS / "grid3x2.net.xml", cwd=tmp_path)
    assert done.returncode == 2 and "car w1: no edge WC from junction W to C" in done.stderr
    grid = solved("grid3x2")
    (tmp_path / "g.json").write_text(json.dumps(grid))
    net = (SUMO_MODELS / "grid3x2.net.xml").read_text()
    (tmp_path / "cut.net.xml").write_text(re.sub(r'<connection from="A0A1" to="A1B1"[^>]*/>', "", net))
    done = traffic("sumo", "g.json", "--net", "cut.net.xml", cwd=tmp_path)
    assert done.returncode == 2, done.stderr
    assert "SUMO cannot drive the solution: Vehicle 'a' has no valid route. No connection between edge 'A0A1'" \
        in done.stderr
    solution["cars"][0]["speeds"][3] = "9/4"
    (tmp_path / "p.json").write_text(json.dumps(solution))
    done = traffic("sumo", "p.json", "--net", SUMO_MODELS / "crossing.net.xml", cwd=tmp_path)
    assert done.returncode == 2 and "car w1: positions[4] is not positions[3] + time_step * speeds[3]" in done.stderr
    (tmp_path / "u.json").write_text(json.dumps({**solution, "status": "infeasible"}))
    done = traffic("sumo", "u.json", "--net", SUMO_MODELS / "crossing.net.xml", cwd=tmp_path)
    assert done.returncode == 2 and "status is 'infeasible' with no validated trajectory" in done.stderr


@pytest.mark.slow
def test_twenty_random_instances_replay_without_incident():
    """Random starts and initial speeds on grid3x2's routes (traffic.random_instances); bench/sumo_bench.py."""
    net = SUMO_MODELS / "grid3x2.net.xml"
    base = parse(import_sumo(net, SUMO_MODELS / "grid3x2.rou.xml"), "grid3x2")
    rng = random.Random(23)
    for i in range(20):
        scenario = random_instance(base, rng, name=f"grid3x2_{i}")
        solution = solve(scenario)
        assert solution.status == "solved", (i, solution.problems)
        result = replay(to_json(solution), net)
        assert (result.collisions, result.emergency_brakes, result.teleports) == (0, 0, 0), i
        assert result.faithful, i
