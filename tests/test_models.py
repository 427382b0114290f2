"""Every shipped model with its exact expected answer, through the API and through `swa check --json`."""

from __future__ import annotations

import json
from fractions import Fraction
from pathlib import Path

import pytest
from in_process import Done, run_command

from swa import cli
from swa.check import check
from swa.parser import load, parse_goal

ROOT = Path(__file__).resolve().parent.parent
MODELS = ROOT / "models"

# path, expected status, expected optimal time (None: unreachable), exit code of `swa check`
EXPECTED = [
    ("jobshop/ft3.swa", "reached", Fraction(11), 0),
    ("jobshop/ft06.swa", "reached", Fraction(55), 0),
    ("jobshop/preemptive.swa", "reached", Fraction(10), 0),
    ("fifo/order.swa", "reached", Fraction(8), 0),
    ("fifo/order_forced.swa", "reached", Fraction(12), 0),
    ("protocol/mutex.swa", "unreachable", None, 1),
]


def test_every_shipped_model_has_an_expected_answer():
    shipped = {str(p.relative_to(MODELS)) for p in MODELS.rglob("*.swa")}
    assert shipped == {path for path, *_ in EXPECTED}


@pytest.mark.parametrize("algorithm", ["dfs", "astar"])
@pytest.mark.parametrize(("path", "status", "time", "code"), EXPECTED)
def test_api_optimal(path, status, time, code, algorithm):
    result = check(load(MODELS / path), optimal=True, algorithm=algorithm)
    assert (result.status, result.time, result.exit_code) == (status, time, code)
    assert result.optimal == (status == "reached")
    assert result.reachable == (status == "reached")
    if time is not None:
        assert result.trace[-1].time == time
        assert sum(step.delay for step in result.trace) == time


@pytest.mark.parametrize(("path", "status", "time", "code"), EXPECTED)
def test_api_reachability(path, status, time, code):
    # the first goal found depth-first (plain bfs would enumerate ft06's huge frontier)
    result = check(load(MODELS / path), algorithm="dfs")
    assert (result.status, result.exit_code) == (status, code)
    assert result.optimal is False
    if time is not None:
        assert result.time >= time


def test_fifo_message_order_decides():
    """In order.swa the fast branch pops `a` then `b`; in order_forced.swa `b` is always first."""
    fast = check(load(MODELS / "fifo/order.swa"), optimal=True)
    pops = [m.source + "->" + m.target for s in fast.trace for m in s.moves if m.process == "C"]
    assert pops == ["start->got_a", "got_a->done"]
    forced = check(load(MODELS / "fifo/order_forced.swa"), optimal=True)
    pops = [m.source + "->" + m.target for s in forced.trace for m in s.moves if m.process == "C"]
    assert pops == ["start->got_b", "got_b->done"]


def test_mutex_contrast_goal_is_reachable():
    model = load(MODELS / "protocol/mutex.swa")
    result = check(model, parse_goal("P1.crit && P2.want", model), optimal=True)
    assert (result.status, result.time) == ("reached", 1)


def swa(*args: str) -> Done:
    """``swa ARGS`` in this process (tests/in_process.py)."""
    return run_command(cli.main, args, ROOT)


@pytest.mark.parametrize(("path", "status", "time", "code"), EXPECTED)
def test_cli_json(path, status, time, code):
    done = swa("check", f"models/{path}", "--optimal", "--json")
    assert done.returncode == code, done.stderr
    assert "Traceback" not in done.stderr
    doc = json.loads(done.stdout)
    assert doc["status"] == status
    assert doc["reachable"] is (status == "reached")
    assert doc["optimal"] is (status == "reached")
    assert doc["time"] == (None if time is None else str(time))
    assert doc["time_float"] == (None if time is None else float(time))
    assert doc["model"] == load(MODELS / path).name
