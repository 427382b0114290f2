"""Scenario loading and validation (docs/traffic.md, "Input format"): one test per error class."""

from fractions import Fraction

import pytest

from traffic.cli import main
from traffic.scenario import ScenarioError
from traffic.scenario_yaml import load, parse

GOOD = """\
nodes: {a: {x: 0, y: 0}, m: ~, z: ~}
sections:
  - {from: a, to: m, length: 10}
  - {from: m, to: z, length: 42.4264}
paths:
  P: [a, m, z]
cars:
  - {id: 1, path: P, start: 0, goal: {node: m, offset: 5}}
  - {id: 2, path: P, start: 3, goal: {node: z}}
"""


def errors(text: str) -> list[str]:
    with pytest.raises(ScenarioError) as info:
        parse(text, "net.yaml")
    return [str(d) for d in info.value.diagnostics]


def test_exact_numbers_and_positions():
    s = parse(GOOD, "net.yaml")
    assert s.section("m_z").length == Fraction(424264, 10000)
    assert s.car("1").goal == 15 and s.car("2").goal == 10 + Fraction(424264, 10000)
    assert s.path_nodes("P") == ("a", "m", "z")


def test_paper_loads():
    s = load("models/traffic/paper.yaml")
    assert len(s.sections) == 12 and len(s.cars) == 9 and s.params.security_distance == 3


@pytest.mark.parametrize(("old", "new", "expected"), [
    ("to: m, length: 10", "to: q, length: 10", "net.yaml:3:19: error: sections[0].to: unknown node 'q'"),
    ("P: [a, m, z]", "P: [a, z]", "net.yaml:6:10: error: paths.P[1]: path not connected: no section joins a and z"),
    ("P: [a, m, z]", "P: {sections: [a_m, a_m]}", "paths.P: the path uses section a_m twice"),
    ("id: 2,", "id: 1,", "cars[1].id: duplicate car id '1'"),
    ("{from: m, to: z, length: 42.4264}", "{name: a_m, from: m, to: z, length: 4}", "duplicate section name 'a_m'"),
    ("start: 3,", "start: 90,", "cars[1].start: position 90 is outside path P"),
    ("goal: {node: m, offset: 5}", "goal: 0", "cars[0].goal: goal 0 is not ahead of the start 0"),
    ("start: 3,", "start: 2,", "car 2 starts 2 from car 1 on section a_m (expected at least the security distance 3)"),
    ("length: 10", "length: 0", "sections[0].length: must be positive, got 0"),
    ("length: 10", "length: ten", "expected an exact number such as 30, 42.4264 or 1/3, got 'ten'"),
    ("nodes:", "nodez:", "scenario.nodez: unknown key"),
    ("path: P, start: 0", "path: Q, start: 0", "cars[0].path: unknown path 'Q'"),
    ("goal: {node: z}", "goal: {node: q}", "cars[1].goal.node: node 'q' is not on path P"),
])
def test_each_error_names_file_location_and_expectation(old, new, expected):
    assert old in GOOD
    found = errors(GOOD.replace(old, new))
    assert any(expected in e for e in found), found
    assert all(e.startswith("net.yaml:") for e in found)


def test_bad_params():
    found = errors("params: {security_distance: -1, speed: 2}\n" + GOOD)
    assert any("params.security_distance: must be positive, got -1" in e for e in found)
    assert any("params.speed: unknown key" in e for e in found)


def test_head_on_start_is_rejected():
    text = GOOD.replace("P: [a, m, z]", "P: [a, m, z]\n  Q: [z, m, a]").replace(
        "{id: 2, path: P, start: 3, goal: {node: z}}", "{id: 2, path: Q, start: 45, goal: 52}")
    assert any("start on section a_m in opposite directions" in e for e in errors(text))


def test_start_too_close_through_a_node_is_rejected():
    """Rule 2 at time 0: car 1 is 1 before m on a_m, car 2 is 1 past m on m_z."""
    text = GOOD.replace("start: 0, goal: {node: m, offset: 5}", "start: 9, goal: {node: m, offset: 5}").replace(
        "start: 3, goal: {node: z}", "start: 11, goal: {node: z}")
    assert any("cars 1 and 2 start 2 apart through node m (rule 2" in e for e in errors(text))
    assert not errors_or_none(text.replace("start: 11,", "start: 12,"))


def errors_or_none(text: str) -> list[str]:
    try:
        parse(text, "net.yaml")
    except ScenarioError as err:
        return [str(d) for d in err.diagnostics]
    return []


def test_malformed_yaml_has_line_and_column():
    found = errors("nodes: [a, b\nsections: x\n")
    assert found[0].startswith("net.yaml:2:") and "malformed YAML" in found[0]


def test_cli_exit_code_2_without_traceback(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text(GOOD.replace("length: 10", "length: -3"))
    assert main(["plan", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "bad.yaml:3:" in err and "Traceback" not in err
    assert main(["compile", str(tmp_path / "missing.yaml")]) == 2
    assert "cannot read the file" in capsys.readouterr().err
