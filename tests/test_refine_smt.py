"""SMT-LIB round trip: z3 reading the exported script agrees with the refinement's own verdicts."""

import pytest
import z3

from traffic.cli import main
from traffic.plan import find_plan
from traffic.refine import refine
from traffic.scenario_yaml import load
from traffic.smt import smt2


@pytest.fixture(scope="module")
def opposite():
    scenario = load("models/traffic/opposite.yaml")
    p = find_plan(scenario)
    return scenario, p, refine(scenario, p)


def verdict(text: str) -> str:
    solver = z3.Solver()
    solver.from_string(text)
    return str(solver.check())


def test_exported_script_has_the_search_verdicts(opposite):
    scenario, p, result = opposite
    seen = {a.horizon: a.result for a in result.attempts}
    fewest = result.trajectory.steps
    assert seen[fewest - 1] == "unsat" and seen[fewest] == "sat"  # the search's answers, with its assumption literals
    for horizon in (fewest - 1, fewest):
        assert verdict(smt2(scenario, p, horizon)) == seen[horizon]


def test_cli_writes_a_standard_script(opposite, tmp_path, capsys):
    scenario, _, result = opposite
    fewest = result.trajectory.steps
    out = tmp_path / "opposite.smt2"
    assert main(["smt", "models/traffic/opposite.yaml", "--horizon", str(fewest - 1), "-o", str(out)]) == 0
    text = out.read_text()
    assert text.startswith("; refinement of scenario opposite") and "(set-logic QF_LRA)" in text
    assert text.rstrip().endswith("(check-sat)")
    assert verdict(text) == "unsat"
    assert main(["smt", "models/traffic/opposite.yaml", "--horizon", str(fewest)]) == 0
    assert verdict(capsys.readouterr().out) == "sat"
    with pytest.raises(SystemExit) as usage:
        main(["smt", "models/traffic/opposite.yaml", "--horizon", "0"])
    assert usage.value.code == 2
    assert main(["smt", "models/traffic/opposite.yaml"]) == 0  # the largest useful horizon: sat
    assert verdict(capsys.readouterr().out) == "sat"
