"""Issue 23, point 0: every model the compiler builds is one that swa accepts from its text (the
ISWA condition included), and the in-memory path refuses, as a bug (exit 70), a model that fails
those checks (traffic.compile.checked)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest

import swa
import traffic.compile
from traffic import random_networks
from traffic.cli import main
from traffic.compile import CompileError, checked, compile_scenario
from traffic.geometry import analyse
from traffic.network import subdivide
from traffic.random_instances import random_instances
from traffic.scenario_yaml import load

SHIPPED = sorted(Path("models/traffic").glob("*.yaml"))
RANDOM = 200
"""Random scenarios: half of them random small networks (traffic.random_networks), half random
instances (traffic.random_instances) spread over the shipped scenarios."""


def random_scenarios() -> list:
    bases = [load(path) for path in SHIPPED]
    per_base = -(-RANDOM // 2 // len(bases))
    instances = [s for k, base in enumerate(bases) for s in random_instances(base, per_base, seed=23 + k)]
    return random_networks.random_scenarios(RANDOM // 2, seed=23) + instances[:RANDOM // 2]


def assert_swa_accepts_its_text(scenario, tight: bool = False) -> None:
    network = subdivide(scenario)
    text = swa.format_model(compile_scenario(scenario, network, analyse(scenario, network, tight)))
    swa.parse(text, f"{scenario.name}.swa")  # raises swa.ModelError on any error `swa check` reports


@pytest.mark.parametrize("tight", [False, True], ids=["counting", "tight"])
@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_every_shipped_scenario_compiles_to_a_model_swa_accepts(path, tight):
    assert_swa_accepts_its_text(load(path), tight)


@pytest.mark.slow
def test_random_scenarios_compile_to_models_swa_accepts():
    found = random_scenarios()
    assert len(found) == RANDOM and len({s.cars for s in found}) > 0.9 * RANDOM
    for k, scenario in enumerate(found):
        assert_swa_accepts_its_text(scenario, tight=k % 2 == 1)


def _unpinned(process):
    """A car whose passages pin ``x`` on their first step only (the construction before issue 23)."""
    edges = tuple(replace(e, guard=()) if e.source.startswith("go") else e for e in process.edges)
    return replace(process, edges=edges)


TWO_STEPS = "tests/data/two_step_passage.yaml"
"""A scenario with a passage of two steps (its file says why)."""


def test_a_model_that_fails_the_iswa_check_is_refused_in_memory():
    model = compile_scenario(load(TWO_STEPS))
    broken = replace(model, processes=tuple(_unpinned(p) if p.name.startswith("car") else p for p in model.processes))
    with pytest.raises(CompileError, match="ISWA condition violated on edge go0_1 -> on_b_c_2 of process carX"):
        checked(broken)


def test_plan_exits_70_when_the_compiler_builds_a_bad_model(capsys, monkeypatch):
    car = traffic.compile._car
    monkeypatch.setattr(traffic.compile, "_car", lambda *args: _unpinned(car(*args)))
    assert main(["plan", TWO_STEPS, "--no-progress"]) == 70
    err = capsys.readouterr().err
    assert "internal error: the compiled model fails swa's checks" in err and "ISWA condition violated" in err
    assert "Traceback" not in err
