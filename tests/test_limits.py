"""--timeout holds whatever the width of the model (issue 11): the clock is read between the
successors of one state, not only between expansions.

The model: 1000 trivial processes, each with one edge ``a -> b`` guarded by ``x >= 1``, goal every
process in ``b`` (2^1000 states; one expansion has up to 1000 successors). The contract is
``timeout * 1.1 + 0.1`` seconds; the assertion allows more (x 1.5 + 0.5 s) so that a loaded
2-core machine does not make it flaky, while the 30 s of the bug stay far outside.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from fractions import Fraction
from pathlib import Path

import pytest
from in_process import run_command

from swa.check import check
from swa.cli import main as swa_main
from swa.deadline import TimeUp, alarm
from swa.fmt import format_model
from swa.model import Atom, Edge, GoalAtom, Location, Model, Process

ROOT = Path(__file__).resolve().parent.parent
TIMEOUT = 1.0


def wide_model(n: int) -> Model:
    procs = tuple(
        Process(f"P{i}", clocks=(f"P{i}.x",), locations=(Location("a", initial=True), Location("b")),
                edges=(Edge("a", "b", guard=(Atom(f"P{i}.x", ">=", Fraction(1)),)),))
        for i in range(n)
    )
    return Model("wide", processes=procs, goal=tuple(GoalAtom(p.name, "b") for p in procs))


@pytest.mark.slow
@pytest.mark.parametrize(("algorithm", "optimal"), [("bfs", False), ("dfs", True), ("astar", True)])
def test_timeout_holds_on_a_wide_model(algorithm, optimal):
    model = wide_model(1000)
    began = time.perf_counter()
    result = check(model, algorithm=algorithm, optimal=optimal, timeout=TIMEOUT)
    wall = time.perf_counter() - began
    assert result.status == "limit" and result.limit == "timeout"
    assert wall <= TIMEOUT * 1.5 + 0.5, wall
    assert result.stats.seconds <= wall


@pytest.mark.slow
def test_cli_timeout_holds_on_a_wide_model(tmp_path):
    path = tmp_path / "wide.swa"
    path.write_text(format_model(wide_model(1000)))
    began = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "swa.cli", "check", str(path), "--optimal", "--algorithm", "dfs",
                           "--timeout", str(TIMEOUT)], capture_output=True, text=True, cwd=ROOT, timeout=120)
    wall = time.perf_counter() - began
    assert done.returncode == 3 and "LIMIT (timeout)" in done.stdout, done.stderr
    assert wall <= TIMEOUT * 1.5 + 3.0, wall  # plus interpreter start-up and parsing the 1000 processes


@pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")
def test_cli_timeout_bounds_reading_the_model(tmp_path):
    """--timeout counts reading and checking the model too (issue 22): a model that takes seconds to
    read is stopped after the limit (the alarm of swa/deadline.py), exit 3, nothing proven. A ring that
    lands in a garbage-collector or weakref callback is swallowed by Python (pytest reports it as an
    unraisable exception, here ignored) and rings again RETRY_SECONDS later: the wall-time assertion
    is what checks that the command still stops in time."""
    path = tmp_path / "many.swa"
    body = "clock x; location a initial; location b; edge a -> b { guard x >= 1; }"
    path.write_text("".join(f"process P{i} {{ {body} }}\n" for i in range(3000)) + "goal P0.b;\n")
    began = time.perf_counter()
    done = run_command(swa_main, ["check", str(path), "--timeout", "0.05", "--json"], ROOT)
    wall = time.perf_counter() - began
    assert done.returncode == 3, done.stderr
    doc = json.loads(done.stdout)
    assert (doc["status"], doc["limit"], doc["model"], doc["reachable"], doc["stats"]) == ("limit", "timeout", None,
                                                                                          None, None)
    assert wall <= 1.0, wall
    done = run_command(swa_main, ["check", str(path), "--timeout", "0.05"], ROOT)
    assert done.stdout == "LIMIT (timeout): 0.05 s ran out before reading the model ended, reachability unknown\n"


def test_alarm_rings_once_in_its_block():
    with pytest.raises(TimeUp), alarm(0.01):
        while True:
            pass
    with alarm(0.01):
        pass
    time.sleep(0.03)  # disarmed at the end of its block: nothing rings here


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -1.0])
def test_api_refuses_a_timeout_that_is_not_finite(bad):
    with pytest.raises(ValueError, match="timeout"):
        check(wide_model(2), timeout=bad)


@pytest.mark.parametrize("bad", [0, -3, 2.5])
def test_api_refuses_max_states_that_is_not_a_positive_integer(bad):
    with pytest.raises(ValueError, match="max_states"):
        check(wide_model(2), max_states=bad)


def test_api_refuses_bfs_with_optimal():
    with pytest.raises(ValueError, match="optimal"):
        check(wide_model(2), optimal=True, algorithm="bfs")


def test_the_time_limit_reads_the_given_clock():
    """``clock`` measures the limit (learn gives ``time.thread_time``: CPU seconds): a clock that
    advances one second per reading stops a search that otherwise finishes at once."""
    model = wide_model(6)
    assert check(model, algorithm="dfs", optimal=True, timeout=3.0).status == "reached"
    readings = iter(range(10**6))
    result = check(model, algorithm="dfs", optimal=True, timeout=3.0, clock=lambda: float(next(readings)))
    assert result.status == "limit" and result.limit == "timeout"
    assert result.stats.seconds == 4.0  # start 0; the limit seen at 3; stats read the clock once more


def test_alarm_waits_while_the_unraisable_hook_runs(monkeypatch):
    """The alarm does not ring inside a Python sys.unraisablehook (pytest's, which would lose it and
    fail the test); it rings RETRY_SECONDS later, outside it."""
    seen = []

    def slow_hook(unraisable):
        began = time.perf_counter()
        while time.perf_counter() - began < 0.05:  # rings in here are put off
            pass
        seen.append(unraisable.exc_type)

    monkeypatch.setattr(sys, "unraisablehook", slow_hook)

    class Ringing:
        def __del__(self):
            time.sleep(0.05)  # the alarm rings in here: Python hands TimeUp to the hook

    with pytest.raises(TimeUp), alarm(0.01):
        Ringing()
        while True:
            pass
    assert seen == [TimeUp]
