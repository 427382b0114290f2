"""``traffic solve``: the running example end to end, the pinned JSON contract, exit codes, pictures."""

import json
from fractions import Fraction

import pytest

from traffic.cli import main
from traffic.scenario_yaml import load
from traffic.solve import solve, to_json, to_text
from traffic.validate import validate

KEYS = {"status", "steps", "parameters", "plan_time", "plan_proven_optimal", "plan", "cars", "valid", "problems",
        "stats"}
CAR_KEYS = {"id", "path", "start", "goal", "positions", "speeds"}
STATS = {"plan_seconds", "refine_seconds", "encode_seconds", "z3_seconds", "validate_seconds", "lower_bound",
         "horizons_tried"}
PARAMS = {"security_distance", "nominal_speed", "max_speed", "max_acceleration", "max_deceleration", "time_step",
          "timing_tolerance", "episode_steps"}


pytestmark = pytest.mark.xdist_group("solve")  # the tests of its module fixture in one worker (docs/testing.md)


@pytest.fixture(scope="module")
def paper():
    scenario = load("models/traffic/paper.yaml")
    return scenario, solve(scenario)


@pytest.mark.slow
def test_running_example_is_solved_and_validated(paper):
    scenario, solution = paper
    assert solution.status == "solved" and solution.exit_code == 0
    assert solution.plan.time == Fraction(191783, 1250)
    t = solution.trajectory
    assert t.steps == 71 == solution.refinement.lower_bound + 1  # test_refine: 70 steps are impossible
    assert validate(scenario, t) == []
    assert "validated" in to_text(solution)


@pytest.mark.slow
def test_json_contract(paper):
    scenario, solution = paper
    doc = json.loads(json.dumps(to_json(solution)))
    assert set(doc) == KEYS and set(doc["stats"]) == STATS and set(doc["parameters"]) == PARAMS
    assert doc["status"] == "solved" and doc["valid"] is True and doc["problems"] == []
    assert doc["steps"] == 71 and doc["plan_time"] == "191783/1250"
    assert doc["parameters"]["time_step"] == "1" and doc["parameters"]["max_speed"] == "9/4"
    assert doc["parameters"]["episode_steps"] == 85
    assert [c["id"] for c in doc["cars"]] == [c.id for c in scenario.cars]
    car = doc["cars"][0]
    assert set(car) == CAR_KEYS
    assert car["path"][1] == {"section": "n1_n3", "from": "n1", "to": "n3", "length": "30"}
    assert car["path"][2] == {"section": "n3_n4", "from": "n3", "to": "n4", "length": str(Fraction("42.4264"))}
    assert [s["section"] for s in car["path"]] == ["n0_n1", "n1_n3", "n3_n4", "n4_n6", "n6_n11"]
    car7 = doc["cars"][6]
    assert car7["path"][1] == {"section": "n4_n6", "from": "n6", "to": "n4", "length": "30"}  # driven backwards
    assert car["start"] == "0" and Fraction(car["goal"]) == Fraction("150.4264")
    for c in doc["cars"]:
        assert len(c["positions"]) == len(c["speeds"]) == 72
        p = [Fraction(x) for x in c["positions"]]
        v = [Fraction(x) for x in c["speeds"]]
        assert all(p[k + 1] == p[k] + v[k] for k in range(71)) and p[-1] >= Fraction(c["goal"])
    tried = doc["stats"]["horizons_tried"]
    assert tried[-1] == {"tolerance": "6", "horizon": 71, "result": "sat", "seconds": tried[-1]["seconds"],
                         "speed_up": None}


@pytest.mark.slow
def test_cli_text_json_and_plot(tmp_path, capsys):
    png = tmp_path / "plan.png"
    assert main(["solve", "models/traffic/merge.yaml", "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    assert out.startswith("solved: ") and "validated" in out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main(["solve", "models/traffic/merge.yaml", "--json", "--animate", str(tmp_path / "a.html")]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["status"] == "solved" and doc["valid"]
    assert "<html" in (tmp_path / "a.html").read_text().lower() or "animation" in (tmp_path / "a.html").read_text()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporary file left


@pytest.mark.slow
def test_cli_gif(tmp_path):
    gif = tmp_path / "cars.gif"
    assert main(["solve", "models/traffic/merge.yaml", "--animate", str(gif)]) == 0
    assert gif.read_bytes()[:6] in (b"GIF89a", b"GIF87a")


def test_cli_exit_codes(tmp_path, capsys):
    assert main(["solve", "models/traffic/merge.yaml", "--plot", str(tmp_path / "x.jpg")]) == 2
    assert "--plot" in capsys.readouterr().err
    assert main(["solve", "models/traffic/merge.yaml", "--animate", str(tmp_path / "x.mp4")]) == 2
    assert main(["solve", str(tmp_path / "missing.yaml")]) == 2
    bad = tmp_path / "bad.yaml"
    bad.write_text("""
nodes: {m: , n: , o: }
sections: [{from: m, to: n, length: 30}, {from: n, to: o, length: 30}]
paths: {P: [m, n, o]}
cars: [{id: '1', path: P, start: 20, speed: 2.25, goal: 40}, {id: '2', path: P, start: 25, goal: 60}]
""")  # the first step is driven at the initial speeds: car 1 closes to 11/4 behind car 2
    capsys.readouterr()
    assert main(["solve", str(bad), "--json"]) == 1
    doc = json.loads(capsys.readouterr().out)
    assert doc["status"] == "infeasible" and doc["steps"] is None and doc["valid"] is False
    assert doc["cars"][0]["positions"] == []
    assert main(["solve", str(bad)]) == 1
    assert capsys.readouterr().out.startswith("infeasible: ")


def test_cli_timeout(capsys):
    assert main(["solve", "models/traffic/paper.yaml", "--timeout", "0.001", "--json"]) == 3
    assert json.loads(capsys.readouterr().out)["status"] == "timeout"


def test_anytime_refines_the_best_plan_at_a_state_limit(tmp_path, capsys):
    # column, counting queues: dfs proves its optimum 26 after 1,285 states and has found it by 1,200; at
    # --max-states 1200 the best plan is not proven optimal, and is checked, refined and validated all
    # the same: exit 3. (four_way, before the many-car bound: 49 by 50 states, proven after 81; now its
    # first plan is proven, after 28.)
    scenario = load("models/traffic/column.yaml")
    full = solve(scenario, queues="counting")
    best = solve(scenario, max_states=1200, anytime=True, queues="counting")
    assert full.status == "solved" and full.plan.proven_optimal
    assert best.status == "timeout" and best.validated and not best.plan.proven_optimal
    assert best.plan.time == full.plan.time and validate(scenario, best.trajectory) == []
    assert best.exit_code == 3
    plain = solve(scenario, max_states=1200, queues="counting")  # not anytime (learn's solver): stays unrefined
    assert plain.status == "timeout" and plain.trajectory is None and not plain.validated
    assert main(["solve", "models/traffic/column.yaml", "--max-states", "1200", "--json", "--no-progress",
                 "--queues", "counting", "--plot", str(tmp_path / "best.png")]) == 3
    doc = json.loads(capsys.readouterr().out)
    assert doc["status"] == "timeout" and doc["valid"] is True and doc["plan_proven_optimal"] is False
    assert doc["steps"] == best.trajectory.steps and (tmp_path / "best.png").stat().st_size > 0
    assert main(["solve", "models/traffic/column.yaml", "--max-states", "1200", "--no-progress", "--queues",
                 "counting"]) == 3
    assert capsys.readouterr().out.startswith("timeout: the best plan found, refined: ")
