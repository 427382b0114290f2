"""Compiler output, hand-computed optima, both algorithms, the plan checker on every plan (motions
safe at every instant, issue 10) and the CLI contract."""

import json
import random
import shutil
from fractions import Fraction
from pathlib import Path

import pytest

import swa
from swa.cli import main as swa_main
from traffic.cli import main
from traffic.compile import compile_scenario
from traffic.network import subdivide
from traffic.plan import find_plan, plan_problems, to_json
from traffic.plan_check import check_plan
from traffic.random_instances import random_instance, random_instances
from traffic.scenario import spacing_conflicts
from traffic.scenario_yaml import load

HAND = {"crossing": 43, "opposite": 53, "merge": 33, "single_lane": 53, "opposite_start": 53, "four_way": 49,
        "column": 20, "queue": 22}
"""Optima derived by hand in the files' header comments (issue 10: four_way, and no_passing; issue 23:
the tight queues of column and queue, the default)."""
COUNTING = {"column": 26, "queue": 23}
"""Optima with lanes that count every car on them (``queues="counting"``), by hand in the files."""
UNREACHABLE = {"no_passing"}
MEASURED = {"paper": Fraction("153.4264"), "grid": None}
"""paper: proven here (DFS, 2 s); grid: a stress scenario for the benchmarks (no plan within 20 s
since issue 10, docs/benchmarks.md)."""
KEYS = {"status", "optimal_time", "proven_optimal", "cars", "stats"}


def checked(scenario, algorithm="dfs", timeout=30, max_states=None):
    """Solve, then run the independent plan checker (motions included) on the JSON form."""
    plan = find_plan(scenario, algorithm=algorithm, timeout=timeout, max_states=max_states)
    doc = to_json(plan)
    behind = {c: (p, "fwd" if f else "bwd") for c, (p, f) in subdivide(scenario).behind.items()}
    e = scenario.params.security_distance / scenario.params.nominal_speed
    assert (plan.time is not None) == bool(doc["cars"])  # on a limit: the best plan found, if any
    assert plan.status != "unreachable" or not doc["cars"]
    if doc["cars"]:
        assert check_plan(doc, e, behind, scenario=scenario) == []
    return plan, doc


def test_every_shipped_scenario_has_an_expected_answer():
    shipped = {p.stem for p in Path("models/traffic").glob("*.yaml")}
    assert shipped == set(HAND) | UNREACHABLE | set(MEASURED)


@pytest.mark.parametrize("name", sorted(COUNTING))
@pytest.mark.parametrize("algorithm", ["dfs", "astar"])
@pytest.mark.parametrize("queues", ["tight", "tight-only", "counting"])
def test_tight_queues_reach_the_hand_optima(name, algorithm, queues):
    """column: five cars e apart drive at once, nobody waits (the lower bound); queue: a car really
    queues behind one waiting for a crossing car, and the plan is not below the hand value. Counting
    every car on a lane makes a car wait in both."""
    scenario = load(f"models/traffic/{name}.yaml")
    plan = find_plan(scenario, algorithm=algorithm, timeout=30, queues=queues)
    assert plan.proven_optimal and plan.time == (COUNTING if queues == "counting" else HAND)[name]
    assert plan_problems(scenario, plan) == []
    if name == "column" and queues != "counting":
        assert all(car.waits == () for car in plan.cars)


def test_unknown_queues_are_refused():
    with pytest.raises(ValueError, match="unknown queues 'loose'"):
        find_plan(load("models/traffic/column.yaml"), queues="loose")


@pytest.mark.parametrize("name", sorted(UNREACHABLE))
@pytest.mark.parametrize("algorithm", ["dfs", "astar"])
def test_no_passing_place_has_no_plan(name, algorithm):
    plan, doc = checked(load(f"models/traffic/{name}.yaml"), algorithm)
    assert plan.status == "unreachable" and plan.exit_code == 1 and doc["cars"] == []



def test_paper_compiles_to_24_sections_and_3_intersections():
    scenario = load("models/traffic/paper.yaml")
    network = subdivide(scenario)
    assert len(network.pieces) == 24
    text = swa.format_model(compile_scenario(scenario, network))
    model = swa.parse(text, "paper.swa")
    two_paths = {p.name for p in network.pieces
                 if len({scenario.car(c).path for cars in network.users(p.name).values() for c in cars}) >= 2}
    assert two_paths == {"n1_n3", "n4_n6", "n5_n8"}
    controllers = {p.name: p for p in model.processes if not p.name.startswith(("car", "init"))}
    counts = {(c.name, c.capacity) for c in model.channels if c.name.startswith(("in_", "out_"))}
    assert counts == {("in_n4_n6_fwd", 3), ("in_n4_n6_bwd", 3)}  # the one two-way section, counted each way
    assert {"pt_n1", "pt_n3", "pt_n5", "pt_n8"} <= set(controllers)  # merges and diverges
    assert len(model.processes) == 9 + len(controllers)
    assert "remaining >= max(" in text


def test_compiled_model_is_ordinary_swa(tmp_path):
    """The emitted text is ordinary .swa: `swa check` reads it."""
    model = tmp_path / "crossing.swa"
    assert main(["compile", "models/traffic/crossing.yaml", "-o", str(model)]) == 0
    assert swa.check(swa.load(model), optimal=True).time == HAND["crossing"]


@pytest.mark.skipif(shutil.which("dot") is None, reason="Graphviz 'dot' is not installed")
def test_compiled_model_renders_with_swa_dot(tmp_path):
    """`swa dot` draws the compiled model (needs Graphviz)."""
    model = tmp_path / "crossing.swa"
    assert main(["compile", "models/traffic/crossing.yaml", "-o", str(model)]) == 0
    svg = tmp_path / "crossing.svg"
    assert swa_main(["dot", str(model), "-o", str(svg)]) == 0
    text = svg.read_text()
    assert text.lstrip().startswith("<?xml") and "carA" in text and "on_m_n" in text


@pytest.mark.parametrize("name", sorted(HAND))
@pytest.mark.parametrize("algorithm", ["dfs", "astar"])
def test_hand_computed_optimum(name, algorithm):
    plan, doc = checked(load(f"models/traffic/{name}.yaml"), algorithm)
    assert plan.status == "reached" and plan.proven_optimal and plan.time == HAND[name]
    assert doc["optimal_time"] == str(HAND[name])


def test_crossing_waits_for_security_distance():
    plan, _ = checked(load("models/traffic/crossing.yaml"))
    b = next(c for c in plan.cars if c.id == "B")
    assert [(w.section, w.start, w.end) for w in b.waits] == [("m_n", 11, 13)]


def test_opposite_waits_for_length_plus_security_distance():
    plan, _ = checked(load("models/traffic/opposite.yaml"))
    b = next(c for c in plan.cars if c.id == "B")
    assert [(w.section, w.start, w.end) for w in b.waits] == [("p_q", 8, 28)]


@pytest.mark.slow
@pytest.mark.parametrize("algorithm", ["dfs", "astar"])
def test_paper_optimum(algorithm):
    plan, doc = checked(load("models/traffic/paper.yaml"), algorithm)
    assert plan.proven_optimal and plan.time == MEASURED["paper"]
    assert [len(c["path"]) for c in doc["cars"]] == [7, 7, 7, 7, 7, 7, 7, 7, 7]


@pytest.mark.slow
def test_plans_of_random_paper_instances_pass_the_checker():
    """Every plan of 20 random instances of the running example drives safely at every instant."""
    statuses = [checked(scenario, timeout=60, max_states=20000)[0].status
                for scenario in random_instances(load("models/traffic/paper.yaml"), 20, seed=11)]
    assert statuses.count("reached") >= 15


def test_both_algorithms_agree_on_random_instances():
    base = load("models/traffic/merge.yaml")
    for scenario in random_instances(base, 6, seed=3, presence=1.0):
        dfs, _ = checked(scenario, "dfs")
        astar, _ = checked(scenario, "astar")
        assert dfs.status == astar.status and dfs.time == astar.time
        assert dfs.status == "unreachable" or dfs.proven_optimal and astar.proven_optimal
    # instance 4: cars 1 and 3 stand 2.3 and 1.4 before the merge node: whichever moves first,
    # their distances through it drop below e, so no plan exists (a proof)
    assert [find_plan(s).status for s in random_instances(base, 6, seed=3, presence=1.0)].count("unreachable") == 1


def test_random_instances_are_seeded_and_spaced():
    base = load("models/traffic/paper.yaml")
    first, again = random_instances(base, 5, seed=7), random_instances(base, 5, seed=7)
    assert first == again
    for scenario in first:
        assert not spacing_conflicts(scenario)
        for car in scenario.cars:
            assert car.start < base.path_length(car.path) * Fraction(2, 3)
    assert random_instance(base, random.Random(1)).cars != random_instance(base, random.Random(2)).cars


def hand_plan(enters, lengths, directions=None):
    """A plan document: car -> [(section, enter)], driving straight through."""
    cars = []
    for car, visits in enters.items():
        events = [{"section": s, "direction": (directions or {}).get((car, s), "fwd"), "enter": str(t),
                   "leave": str(t + lengths[s])} for s, t in visits]
        waits = []
        clock = 0
        for s, t in visits:
            if t > clock:
                waits.append({"section": s, "from": str(clock), "to": str(t)})
            clock = t + lengths[s]
        cars.append({"id": car, "path": [s for s, _ in visits], "events": events, "waits": waits})
    return {"status": "reached", "cars": cars}


def test_checker_catches_violations():
    lengths = {"s": 10, "t": 5, "u": 5}
    assert check_plan(hand_plan({"a": [("s", 0)], "b": [("s", 3)]}, lengths), Fraction(3)) == []
    close = check_plan(hand_plan({"a": [("s", 0)], "b": [("s", 2)]}, lengths), Fraction(3))
    assert any("enters 2 after car a" in p for p in close)
    head_on = hand_plan({"a": [("s", 0)], "b": [("s", 12)]}, lengths, {("b", "s"): "bwd"})
    assert any("1 too early after car a entered fwd at 0 (expected >= e after it left, at 10)" in p
               for p in check_plan(head_on, Fraction(3)))
    assert check_plan(hand_plan({"a": [("s", 0)], "b": [("s", 13)]}, lengths, {("b", "s"): "bwd"}), Fraction(3)) == []
    overtake = hand_plan({"a": [("s", 0), ("t", 20)], "b": [("s", 3), ("u", 13)]}, lengths)
    assert any("car b overtakes car a" in p for p in check_plan(overtake, Fraction(3)))
    lying = hand_plan({"a": [("s", 4)]}, lengths)
    lying["cars"][0]["waits"] = []
    assert any("are not the gaps" in p for p in check_plan(lying, Fraction(3)))
    starter = hand_plan({"a": [("t", 14)], "b": [("s", 0), ("t", 10)]}, lengths)
    assert any("which starts at its exit" in p for p in check_plan(starter, Fraction(3), {"a": ("s", "fwd")}))


def test_cli_json_contract_and_exit_codes(capsys, tmp_path):
    assert main(["plan", "models/traffic/crossing.yaml", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert KEYS <= doc.keys() and doc["optimal_time"] == "43" and doc["proven_optimal"] is True
    car = doc["cars"][0]
    assert {"id", "path", "events", "waits"} <= car.keys()
    assert set(car["events"][0]) == {"section", "direction", "enter", "leave"}
    assert set(doc["cars"][1]["waits"][0]) == {"section", "from", "to"}
    assert {"algorithm", "states_explored", "states_stored", "seconds"} <= doc["stats"].keys()
    assert main(["plan", "models/traffic/opposite.yaml", "--algorithm", "astar"]) == 0
    assert "optimal time 53" in capsys.readouterr().out
    out = tmp_path / "x.swa"
    assert main(["compile", "models/traffic/merge.yaml", "-o", str(out)]) == 0
    assert swa.load(out).processes
    assert main(["plan", "models/traffic/paper.yaml", "--max-states", "50"]) == 3
    assert main(["plan", "models/traffic/no_passing.yaml"]) == 1
    assert "no collision-free plan" in capsys.readouterr().out
    assert main(["plan", "models/traffic/four_way.yaml", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert all(car["motion"][0][0] == "0" and car["motion"][-1][0] == car["done"] for car in doc["cars"])


def test_two_cars_standing_just_before_one_node_have_no_plan(tmp_path, capsys):
    """Cars standing 1.5 before a node on two roads (distances adding up to exactly e): whichever
    moves first, their distances through the node drop below e, so no plan exists (exit 1)."""
    text = Path("models/traffic/crossing.yaml").read_text()
    text = text.replace("{id: A, path: PA, start: 0,", "{id: A, path: PA, start: 8.5,")
    text = text.replace("{id: B, path: PB, start: 0,", "{id: B, path: PB, start: 9.5,")
    path = tmp_path / "near.yaml"
    path.write_text(text)
    assert main(["plan", str(path)]) == 1
    assert "no collision-free plan" in capsys.readouterr().out
    # the same with A's goal before the node: not supported, a clear error (exit 2)
    path.write_text(text.replace("goal: {node: b1}", "goal: 9"))
    assert main(["plan", str(path)]) == 2
    assert "not supported" in capsys.readouterr().err
    assert main(["compile", str(path)]) == 2
    assert main(["solve", str(path)]) == 2 and "not supported" in capsys.readouterr().err
    # no plan, and the free crossing order has no trajectory in the time given (the file proves none exists)
    assert main(["solve", "models/traffic/no_passing.yaml", "--timeout", "2"]) == 1
