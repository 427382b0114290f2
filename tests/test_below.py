"""``check(..., below=T)`` (swa.search, "Below a time"): only goals before ``T`` are searched for.

Derived from the definition, not from the loops: with the optimum ``O`` known from a plain search,
``below=O`` must find nothing (complete, ``reachable`` unknown) and ``below`` just above ``O`` must
find ``O`` itself, for dfs and astar, compiled and pure Python alike.
"""

from __future__ import annotations

import json
from fractions import Fraction
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from in_process import run_command
from random_models import models, resource_models

from swa import cli, jobshop
from swa.check import check
from swa.parser import load

ROOT = Path(__file__).resolve().parent.parent


def _below_agrees(model) -> None:
    plain = check(model, optimal=True, algorithm="dfs")
    if plain.status != "reached" or plain.time == 0:
        for algorithm in ("dfs", "astar"):
            none = check(model, optimal=True, algorithm=algorithm, below=1)
            assert none.status == plain.status and none.time == plain.time
        return
    for algorithm in ("dfs", "astar"):
        for compiled in (True, False):
            at = check(model, optimal=True, algorithm=algorithm, compiled=compiled, below=plain.time)
            assert (at.status, at.time, at.reachable, at.below, at.trace) == ("unreachable", None, None, plain.time, ())
            assert at.exit_code == 1
            above = check(model, optimal=True, algorithm=algorithm, compiled=compiled,
                          below=plain.time + Fraction(1, 10**9))
            assert (above.status, above.time, above.optimal) == ("reached", plain.time, True)
            assert above.trace[-1].time == plain.time


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(models())
def test_below_the_optimum_nothing_and_above_it_the_optimum(model):
    _below_agrees(model)


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(resource_models())
def test_below_on_shared_resources(model):
    _below_agrees(model)


def test_below_on_a_job_shop_counts_fewer_states():
    model = jobshop.jobshop_model(jobshop.parse_jobshop("2 2\n0 3 1 2\n1 2 0 4\n", "two.txt"))
    plain = check(model, optimal=True, algorithm="dfs")
    assert plain.time == 7  # by hand: job 0 on m0 [0, 3], m1 [3, 5]; job 1 on m1 [0, 2], m0 [3, 7]
    _below_agrees(model)
    proof = check(model, optimal=True, algorithm="dfs", below=plain.time)
    assert proof.stats.states_explored <= plain.stats.states_explored


@pytest.mark.parametrize("below", [0, -1, 1.5, "3"])
def test_below_must_be_a_positive_exact_time(below):
    model = load("models/jobshop/ft3.swa")
    with pytest.raises(ValueError, match="below must be a positive exact time"):
        check(model, optimal=True, below=below)


def test_below_needs_an_optimal_search():
    with pytest.raises(ValueError, match="with optimal"):
        check(load("models/jobshop/ft3.swa"), below=5)


def test_swa_check_below_on_the_command_line():
    """ft3's optimum is 11 (tests/golden): nothing before 11 is proved (exit 1), 11 is found below 23/2."""
    none = run_command(cli.main, ["check", "models/jobshop/ft3.swa", "--optimal", "--below", "11", "--json"], ROOT)
    doc = json.loads(none.stdout)
    assert none.returncode == 1 and (doc["status"], doc["reachable"], doc["below"], doc["trace"]) == (
        "unreachable", None, "11", [])
    text = run_command(cli.main, ["check", "models/jobshop/ft3.swa", "--optimal", "--below", "11"], ROOT)
    assert text.returncode == 1 and "UNREACHABLE BEFORE 11 (proved" in text.stdout
    found = run_command(cli.main, ["check", "models/jobshop/ft3.swa", "--optimal", "--below", "23/2", "--json"], ROOT)
    assert found.returncode == 0 and (json.loads(found.stdout)["time"], json.loads(found.stdout)["below"]) == (
        "11", "23/2")
    for argv, message in ((["--below", "11"], "--below needs --optimal"),
                          (["--optimal", "--below", "0"], "expected a time above 0"),
                          (["--optimal", "--below", "x"], "not a number")):
        bad = run_command(cli.main, ["check", "models/jobshop/ft3.swa", *argv], ROOT)
        assert bad.returncode == 2 and message in bad.stderr
