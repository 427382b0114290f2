"""Issue 12, traffic: bad input exits 2 with file and line:col (never a traceback, never 1), limits
finite and positive, the best plan kept on a limit, exit 70 for an internal error, progress lines."""

import json
import re
from pathlib import Path

import pytest

from traffic import cli
from traffic.cli import main
from traffic.network import subdivide
from traffic.plan import find_plan
from traffic.plan_check import check_plan
from traffic.scenario import ScenarioError
from traffic.scenario_yaml import MAX_DEPTH, load
from traffic.solve import Solution
from traffic.solve import to_json as solve_json
from traffic.solve import to_text as solve_text

MERGE = Path("models/traffic/merge.yaml").read_text()
HARD = "tests/data/grid4x4_12.yaml"
"""A plan search that runs to its limit (its file says why); grid.yaml served until the many-car bound."""
COMMANDS = ("compile", "plan", "solve", "smt")
LOCATED = re.compile(r"^\S+:\d+:\d+: error: ")


def run(capsys, *argv) -> tuple[int, str, str]:
    try:
        rc = main(list(argv))
    except SystemExit as exc:  # argparse: usage errors
        rc = exc.code
    out, err = capsys.readouterr()
    assert "Traceback" not in err
    return rc, out, err


def write(tmp_path: Path, text: str | bytes, name: str = "net.yaml") -> str:
    path = tmp_path / name
    path.write_bytes(text if isinstance(text, bytes) else text.encode())
    return str(path)


@pytest.mark.parametrize("command", COMMANDS)
def test_non_utf8_byte_is_located(tmp_path, capsys, command):
    text = MERGE.replace("name: merge", "name: merge # caf\udcff", 1)
    path = write(tmp_path, text.encode("utf-8", "surrogateescape"))
    rc, _, err = run(capsys, command, path)
    line = MERGE.splitlines().index("name: merge") + 1
    assert rc == 2 and f"net.yaml:{line}:18: error: not UTF-8: byte 0xff" in err


@pytest.mark.parametrize("char, shown", [("\x00", "0x00"), ("\x07", "0x07")])
def test_nul_and_control_characters_are_located(tmp_path, capsys, char, shown):
    rc, _, err = run(capsys, "plan", write(tmp_path, "nodes: {a: ~}\nsections: [" + char + "]\n"))
    assert rc == 2 and f"net.yaml:2:12: error: character {shown} is not allowed in YAML" in err


@pytest.mark.parametrize("command", COMMANDS)
def test_deep_nesting_is_refused_before_it_is_built(tmp_path, capsys, command):
    rc, _, err = run(capsys, command, write(tmp_path, "cars: " + "[" * 1000 + "]" * 1000 + "\n"))
    assert rc == 2 and f"net.yaml:1:{6 + MAX_DEPTH}: error: nested too deeply" in err


@pytest.mark.parametrize("before", ["paths: *unknown\n", "a: &x [1]\nb: &x [2]\n", "a: 1\n---\n"])
def test_malformed_yaml_is_reported_before_an_earlier_composition_error(tmp_path, capsys, before):
    """An unknown alias, a second anchor of one name, a second document: reported only when the whole
    stream is well-formed and not too deep (the scan of every event comes first)."""
    lines = before.count("\n") + 1
    rc, _, err = run(capsys, "plan", write(tmp_path, before + "cars: " + "[" * 30 + "]" * 30 + "\n"))
    assert rc == 2 and f"net.yaml:{lines}:{6 + MAX_DEPTH}: error: nested too deeply" in err
    rc, _, err = run(capsys, "plan", write(tmp_path, before + "cars: [1, 2\n"))
    assert rc == 2 and f"net.yaml:{lines + 1}:1: error: malformed YAML: expected ',' or ']'" in err


def test_nesting_up_to_the_limit_gets_ordinary_diagnostics(tmp_path, capsys):
    depth = MAX_DEPTH - 1  # the top-level mapping is the first level
    rc, _, err = run(capsys, "compile", write(tmp_path, "cars: " + "[" * depth + "]" * depth + "\n"))
    assert rc == 2 and "nested too deeply" not in err and LOCATED.match(err)


def test_name_from_a_file_stem_that_is_not_an_identifier(tmp_path, capsys):
    path = write(tmp_path, MERGE.replace("name: merge\n", ""), "my-merge.yaml")
    rc, out, _ = run(capsys, "compile", path)
    assert rc == 0 and out.startswith("system my_merge;")
    assert load(write(tmp_path, MERGE.replace("name: merge\n", ""), "2 ways.yaml")).name == "_2_ways"
    assert run(capsys, "plan", path)[0] == 0


EXTREME = [
    ("start: 3,", "start: 1e-400,", "cars[1].start: exponent 400 is too large"),
    ("start: 3,", "start: 1e100000,", "cars[1].start: exponent 100000 is too large"),
    ("security_distance: 3", "security_distance: 1e100000", "params.security_distance: exponent 100000"),
    ("security_distance: 3", "security_distance: 3\n  max_speed: 1e100000", "params.max_speed: exponent 100000"),
    ("length: 20}", "length: 1e100000}", "sections[2].length: exponent 100000 is too large"),
    ("length: 20}", "length: 1e1000000000}", "sections[2].length: exponent 1000000000 is too large"),
    ("length: 20}", "length: 1" + "0" * 60 + "}", "sections[2].length: a number of 61 digits is too long"),
    ("length: 20}", "length: 1/" + "3" * 50 + "}", "sections[2].length: a number of 50 digits is too long"),
    ("length: 20}", "length: 1e" + "9" * 5000 + "}", "exponent of 5000 digits is too large"),
]


@pytest.mark.parametrize("old, new, message", EXTREME)
@pytest.mark.parametrize("command", COMMANDS)
def test_oversized_literals_are_refused_on_the_text(tmp_path, capsys, command, old, new, message):
    assert old in MERGE
    rc, _, err = run(capsys, command, write(tmp_path, MERGE.replace(old, new, 1)), *(
        ("--timeout", "1") if command in ("plan", "solve") else ()))
    assert rc == 2 and message in err and LOCATED.match(err)


@pytest.mark.parametrize("old, new, key", [
    ("length: 20}", "length: 1e20}", "sections[2].length: 100000000000000000000 makes"),
    ("length: 20}", "length: 1/99999999999999999989}", "sections[2].length: 1/99999999999999999989 makes"),
    ("security_distance: 3",
     "security_distance: 3\n  max_speed: 10\n  nominal_speed: 99999999999999999989/10000000000000000000",
     "params.nominal_speed: 99999999999999999989/10000000000000000000 makes"),
])
def test_numbers_beyond_the_engine_are_refused_naming_the_key(tmp_path, capsys, old, new, key):
    """1e20 is a fine literal, but the plan search's integers would read it as "no bound"."""
    assert old in MERGE
    path = write(tmp_path, MERGE.replace(old, new, 1))
    assert run(capsys, "compile", path)[0] == 0
    for command in ("plan", "solve", "smt"):
        rc, _, err = run(capsys, command, path)
        assert rc == 2 and key in err and "too large or too finely divided for the plan search" in err, err


def test_long_roads_within_the_engine_are_planned_exactly_and_refined_quickly(tmp_path, capsys):
    path = write(tmp_path, MERGE.replace("length: 20}", "length: 1e16}"))
    rc, out, _ = run(capsys, "plan", path, "--json")
    assert rc == 0 and json.loads(out)["optimal_time"] == str(10**16 + 13)
    rc, out, _ = run(capsys, "solve", path, "--json")  # 85 steps cannot cover 1e16: a proven infeasible
    assert rc == 1 and json.loads(out)["status"] == "infeasible"


@pytest.mark.slow
def test_animation_of_huge_coordinates(tmp_path, capsys):
    rc, _, err = run(capsys, "solve", write(tmp_path, MERGE.replace("z: {x: 3,", "z: {x: 1e400,")), "--animate",
                     str(tmp_path / "a.gif"))
    assert rc == 2 and "nodes.z.x: exponent 400 is too large" in err and not (tmp_path / "a.gif").exists()
    rc, _, _ = run(capsys, "solve", write(tmp_path, MERGE.replace("z: {x: 3,", "z: {x: 3e40,")), "--animate",
                   str(tmp_path / "b.gif"), "--no-progress")
    assert rc == 0 and (tmp_path / "b.gif").stat().st_size > 0


def test_sections_listed_against_the_path_direction(tmp_path, capsys):
    text = """\
nodes: {s: ~, j: ~, e: ~}
sections:
  - {from: s, to: j, length: 10}
  - {from: j, to: e, length: 10}
paths:
  P: {sections: [j_e, s_j]}
cars:
  - {id: 1, path: P, start: 0, goal: {node: e}}
"""
    rc, _, err = run(capsys, "plan", write(tmp_path, text))
    assert rc == 2
    assert "net.yaml:6:18: error: paths.P.sections: the sections are listed against their direction" in err
    assert "(e -> j -> s)" in err and "[s_j, j_e]" in err and "node list [e, j, s]" in err
    assert run(capsys, "plan", write(tmp_path, text.replace("[j_e, s_j]", "[s_j, j_e]")))[0] == 0
    backward = text.replace("P: {sections: [j_e, s_j]}", "P: [e, j, s]").replace("{node: e}", "{node: s}")
    assert run(capsys, "plan", write(tmp_path, backward))[0] == 0  # a backward path as a node list


@pytest.mark.parametrize("command", ["plan", "solve"])
@pytest.mark.parametrize("limit", [["--timeout", "-1"], ["--timeout", "0"], ["--timeout", "nan"],
                                   ["--timeout", "inf"], ["--max-states", "-5"], ["--max-states", "0"]])
def test_limits_must_be_finite_and_positive(capsys, command, limit):
    if command == "solve" and limit[0] == "--max-states":
        limit = ["--timeout", "-0"]
    rc, _, err = run(capsys, command, "models/traffic/merge.yaml", *limit)
    assert rc == 2 and f"argument {limit[0]}" in err


def test_plan_keeps_the_best_plan_on_a_limit(capsys):
    rc, out, _ = run(capsys, "plan", "models/traffic/column.yaml", "--max-states", "1200", "--json")
    doc = json.loads(out)
    assert rc == 3 and doc["status"] == "limit" and doc["proven_optimal"] is False
    assert doc["optimal_time"] is not None and len(doc["cars"]) == 5
    scenario = load("models/traffic/column.yaml")
    behind = {c: (p, "fwd" if f else "bwd") for c, (p, f) in subdivide(scenario).behind.items()}
    assert check_plan(doc, scenario.params.security_distance / scenario.params.nominal_speed, behind) == []
    rc, out, _ = run(capsys, "plan", "models/traffic/column.yaml", "--max-states", "1200")
    assert rc == 3 and "best plan found" in out and "NOT proven optimal" in out and "car 5: done at" in out


def test_plan_limit_before_any_plan(capsys):
    rc, out, _ = run(capsys, "plan", "models/traffic/paper.yaml", "--max-states", "1", "--json")
    doc = json.loads(out)
    assert rc == 3 and doc["optimal_time"] is None and doc["cars"] == []


def test_solve_reports_the_best_plan_after_a_plan_timeout(capsys):
    scenario = load("models/traffic/column.yaml")
    plan = find_plan(scenario, max_states=1200)  # found 26 by then, proven at 1,285 states
    solution = Solution("timeout", scenario, plan, None, (), (), 0.1, 0.0)
    text = solve_text(solution)
    assert "best found, NOT proven optimal" in text and "car 5: done at" in text
    doc = solve_json(solution)
    assert doc["plan_proven_optimal"] is False and len(doc["plan"]["cars"]) == 5
    assert doc["plan_time"] == doc["plan"]["optimal_time"] is not None
    rc, out, _ = run(capsys, "solve", "models/traffic/paper.yaml", "--timeout", "0.05", "--json")
    assert rc == 3 and json.loads(out)["status"] == "timeout"


def test_internal_error_exits_70_never_1(capsys, monkeypatch):
    def broken(*args, **kwargs):
        raise ZeroDivisionError("a bug")

    monkeypatch.setattr(cli, "compile_scenario", broken)
    rc = main(["compile", "models/traffic/merge.yaml"])
    err = capsys.readouterr().err
    assert rc == 70 and "traffic: internal error (a bug, not an answer about the input): ZeroDivisionError" in err


@pytest.mark.slow
def test_plan_progress_lines_in_a_log(capsys, monkeypatch):
    monkeypatch.setenv("LAYERED_PROGRESS_SECONDS", "0")
    rc, _, err = run(capsys, "plan", HARD, "--timeout", "1.2")  # swa reports every 0.5 s
    lines = err.splitlines()
    assert rc == 3 and "\r" not in err and len(lines) >= 2
    assert all(re.fullmatch(r"traffic plan grid4x4_12: \d+ states explored, \d+ stored, 0:0\d", ln) for ln in lines)
    rc, _, err = run(capsys, "plan", HARD, "--timeout", "0.6", "--no-progress")
    assert rc == 3 and err == ""


def test_scenario_errors_are_scenario_errors():
    with pytest.raises(ScenarioError):
        load("models/traffic/does-not-exist.yaml")


def test_help_shows_defaults(capsys):
    for command in ("plan", "solve"):
        with pytest.raises(SystemExit):
            main([command, "--help"])
        assert "(default: dfs)" in capsys.readouterr().out


def test_unsupported_scenario_exits_2_in_every_command(tmp_path, capsys):
    """A scenario the construction does not support (traffic.geometry) is bad input for solve and
    smt too, not an internal error."""
    text = Path("models/traffic/crossing.yaml").read_text()
    text = text.replace("{id: A, path: PA, start: 0,", "{id: A, path: PA, start: 8.5,")
    text = text.replace("{id: B, path: PB, start: 0,", "{id: B, path: PB, start: 9.5,")
    path = write(tmp_path, text.replace("goal: {node: b1}", "goal: 9"))
    for command in COMMANDS:
        rc, _, err = run(capsys, command, path)
        assert rc == 2 and "not supported" in err, command


def test_smt_timeout_limits_the_plan_search(tmp_path, capsys):
    output = tmp_path / "grid.smt2"
    rc, out, err = run(capsys, "smt", HARD, "--timeout", "0.3", "-o", str(output))
    assert rc == 3 and out == "" and not output.exists()
    assert err == "no plan to refine: the plan search hit --timeout 0.3 s before proving an optimal plan; nothing" \
                  " written\n"
    rc, out, _ = run(capsys, "smt", "models/traffic/merge.yaml", "--timeout", "30")
    assert rc == 0 and "plan time 33" in out and out.endswith("(check-sat)\n")
