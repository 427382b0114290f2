"""The `swa` command: exit codes, the pinned --json contract, human output, bad input, --trace-out."""

from __future__ import annotations

import io
import json
import os
import re
import subprocess
import sys
from fractions import Fraction
from pathlib import Path

import pytest
from in_process import Done, run_command

from swa import cli, report
from swa.check import Stats
from swa.console import Progress
from swa.parser import load, parse

ROOT = Path(__file__).resolve().parent.parent
FT3 = "models/jobshop/ft3.swa"
MUTEX = "models/protocol/mutex.swa"
DIAGNOSTIC = re.compile(r"^\S+:\d+:\d+: error: .+", re.MULTILINE)

RATIONAL = """system rational;
process P {
  clock x;
  location a initial { invariant x <= 42.4; }
  location b;
  edge a -> b { guard x >= 42.4; reset x := 0; }
}
goal P.b;
"""


def swa(*args: str) -> Done:
    """``swa ARGS`` in this process (tests/in_process.py); the process itself: see swa_process."""
    done = run_command(cli.main, args, ROOT)
    assert "Traceback" not in done.stderr, done.stderr
    return done


def swa_process(*args: str, stdout: int = subprocess.PIPE) -> subprocess.CompletedProcess[str]:
    """``python -m swa.cli ARGS``, a real process: for its exit status, its pipes and its start."""
    done = subprocess.run([sys.executable, "-m", "swa.cli", *args], stdout=stdout, stderr=subprocess.PIPE,
                          text=True, cwd=ROOT, timeout=120)
    assert "Traceback" not in done.stderr, done.stderr
    return done


def write(tmp_path: Path, name: str, text: str) -> str:
    path = tmp_path / name
    path.write_text(text)
    return str(path)


# --- exit codes -------------------------------------------------------------------------------

@pytest.mark.slow
def test_exit_codes():
    assert swa_process("check", FT3, "--optimal").returncode == 0
    assert swa_process("check", FT3).returncode == 0
    assert swa_process("check", MUTEX).returncode == 1
    assert swa_process("check", "models/jobshop/preemptive.swa", "--optimal", "--max-states", "50").returncode == 3
    assert swa_process("check", MUTEX, "--goal", "P1.crit && P2.want").returncode == 0
    assert swa_process("check", FT3, "--bogus").returncode == 2


def test_help_and_a_closed_pipe_in_a_real_process():
    done = swa_process("--help")
    assert done.returncode == 0 and done.stdout.startswith("usage: swa ") and done.stderr == ""
    read, write = os.pipe()
    os.close(read)  # a reader that went away before the first line (`| head` that already quit)
    try:
        done = swa_process("check", FT3, "--optimal", stdout=write)
    finally:
        os.close(write)
    assert (done.returncode, done.stderr) == (141, "")  # quietly, as a program killed by SIGPIPE


@pytest.mark.slow
@pytest.mark.parametrize("command", ["swa", "traffic", "learn"])
def test_console_entry_points(command):
    """The scripts pyproject.toml installs beside the interpreter (tests/test_wheel.py: from a wheel)."""
    done = subprocess.run([Path(sys.executable).parent / command, "--help"], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0 and done.stdout.startswith(f"usage: {command} ") and done.stderr == ""


# --- the --json contract (docs/json.md) ---------------------------------------------------------

def test_json_contract_keys_and_values():
    done = swa("check", FT3, "--optimal", "--json")
    assert done.returncode == 0
    doc = json.loads(done.stdout)
    assert set(doc) == {"model", "goal", "status", "reachable", "optimal", "time", "time_float", "limit", "below",
                        "lower_bound", "initial", "trace", "stats"}
    assert doc["model"] == "ft3"
    assert doc["goal"] == "J1.done && J2.done && J3.done"
    assert (doc["status"], doc["reachable"], doc["optimal"], doc["limit"]) == ("reached", True, True, None)
    assert (doc["time"], doc["time_float"]) == ("11", 11.0)
    assert set(doc["initial"]) == {"locations", "clocks", "channels"}
    assert doc["initial"]["locations"] == {"J1": "wait0", "J2": "wait0", "J3": "wait0", "M1": "free",
                                           "M2": "free", "M3": "free"}
    assert doc["initial"]["clocks"] == {"J1.x": "0", "J2.x": "0", "J3.x": "0"}
    assert doc["initial"]["channels"] == {}
    assert set(doc["stats"]) == {"algorithm", "states_explored", "states_stored", "dominance", "seconds"}
    assert doc["stats"]["dominance"] == "clock"  # ft3 is a job shop: in the left-shift class
    assert doc["stats"]["algorithm"] == "astar"
    assert doc["stats"]["states_explored"] > 0 and doc["stats"]["states_stored"] > 0
    steps = doc["trace"]
    assert steps
    for step in steps:
        assert set(step) == {"delay", "time", "transition", "locations", "clocks", "channels"}
        assert isinstance(step["delay"], str) and isinstance(step["time"], str)
        assert 1 <= len(step["transition"]) <= 2
        for move in step["transition"]:
            assert set(move) == {"process", "source", "target", "label"}
            assert step["locations"][move["process"]] == move["target"]
    assert steps[-1]["time"] == "11"
    assert sum(Fraction(s["delay"]) for s in steps) == 11
    sender, receiver = steps[0]["transition"]
    assert re.fullmatch(r"take_M\d!", sender["label"]) and receiver["label"] == sender["label"][:-1] + "?"
    assert all(steps[-1]["locations"][job] == "done" for job in ("J1", "J2", "J3"))


def test_json_rational_time(tmp_path):
    doc = json.loads(swa("check", write(tmp_path, "r.swa", RATIONAL), "--optimal", "--json").stdout)
    assert (doc["time"], doc["time_float"]) == ("212/5", 42.4)
    assert doc["trace"][0]["delay"] == "212/5"
    assert doc["trace"][0]["clocks"] == {"P.x": "0"}


def test_json_channels_and_unreachable():
    doc = json.loads(swa("check", "models/fifo/order.swa", "--optimal", "--json").stdout)
    assert doc["initial"]["channels"] == {"q": []}
    contents = [s["channels"]["q"] for s in doc["trace"]]
    assert doc["time"] == "8"
    assert next(q for q in contents if q)[0] == "a"  # `a` must reach the head first
    doc = json.loads(swa("check", MUTEX, "--json").stdout)
    assert (doc["status"], doc["reachable"], doc["optimal"], doc["time"], doc["time_float"]) == (
        "unreachable", False, False, None, None)
    assert doc["trace"] == []


def test_json_limit():
    done = swa("check", "models/jobshop/preemptive.swa", "--optimal", "--max-states", "50", "--json")
    doc = json.loads(done.stdout)
    assert (done.returncode, doc["status"], doc["limit"], doc["optimal"]) == (3, "limit", "max-states", False)


# --- human output -------------------------------------------------------------------------------

def test_human_output():
    out = swa("check", FT3, "--optimal").stdout
    assert "REACHED at time 11, proven optimal" in out
    assert "trace (" in out
    assert re.search(r"^\s+0\s+0\s+J\d: wait0 -> run0 \[take_M\d!\], M\d: free -> busy \[take_M\d\?\]", out,
                     re.MULTILINE)
    assert re.search(r"^\s+11\s+\d+\s+J\d: run2 -> done \[release_M\d!\]", out, re.MULTILINE)
    assert re.search(r"stats: astar: [\d,]+ states explored, [\d,]+ stored, [\d.]+ s, [\d,]+ states/s", out)


def test_human_output_rational_unreachable_and_limit(tmp_path):
    assert "REACHED at time 212/5 (42.4), proven optimal" in swa(
        "check", write(tmp_path, "r.swa", RATIONAL), "--optimal").stdout
    out = swa("check", MUTEX).stdout
    assert "UNREACHABLE (proved" in out and "trace" not in out
    out = swa("check", "models/jobshop/preemptive.swa", "--algorithm", "bfs", "--max-states", "20").stdout
    assert "LIMIT (max-states)" in out


def test_algorithm_flag():
    for algorithm in ("dfs", "astar"):
        doc = json.loads(swa("check", FT3, "--optimal", "--algorithm", algorithm, "--json").stdout)
        assert doc["stats"]["algorithm"] == algorithm and doc["optimal"] is True
    for algorithm in ("bfs", "dfs", "astar"):
        doc = json.loads(swa("check", FT3, "--algorithm", algorithm, "--json").stdout)
        assert doc["stats"]["algorithm"] == algorithm and doc["optimal"] is False
    assert json.loads(swa("check", FT3, "--optimal", "--algorithm", "dfs", "--json").stdout)["time"] == "11"


def test_warnings_go_to_stderr(tmp_path):
    text = ("system w;\nevent go;\nprocess P { location a initial; location b; edge a -> b { sync go!; } }\n"
            "goal P.a;\n")
    done = swa("check", write(tmp_path, "w.swa", text))
    assert done.returncode == 0
    assert re.search(r"w\.swa:3:\d+: warning: .*go", done.stderr)
    assert "warning" not in done.stdout


# --- bad input: file:line:col, exit 2, never a traceback ---------------------------------------

@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("system x;\nprocess P { location a initial location b; }\n", "syntax error"),
        ("system x;\nprocess P { location a initial; edge a -> b; }\ngoal P.a;\n", "b"),
        ("system x;\nprocess P { clock x; location a initial; location b; edge a -> b { guard x < 3; } }\n"
         "goal P.b;\n", "strict"),
    ],
)
def test_bad_model(tmp_path, text, needle):
    path = write(tmp_path, "bad.swa", text)
    done = swa("check", path)
    assert done.returncode == 2
    assert DIAGNOSTIC.search(done.stderr), done.stderr
    assert done.stderr.startswith(path + ":")
    assert needle in done.stderr
    assert done.stdout == ""


def test_bad_goal_missing_file_missing_goal_and_flags(tmp_path):
    done = swa("check", FT3, "--goal", "J1.done && J9.done")
    assert done.returncode == 2 and DIAGNOSTIC.search(done.stderr) and "J9" in done.stderr
    done = swa("check", FT3, "--goal", "J1.")
    assert done.returncode == 2 and DIAGNOSTIC.search(done.stderr)
    done = swa("check", str(tmp_path / "missing.swa"))
    assert done.returncode == 2 and "missing.swa" in done.stderr and "error" in done.stderr
    nogoal = write(tmp_path, "nogoal.swa", "system n;\nprocess P { location a initial; }\n")
    done = swa("check", nogoal)
    assert done.returncode == 2 and "no goal" in done.stderr and "--goal" in done.stderr
    assert done.stderr.startswith(f"{nogoal}:1:1: error: no goal: declare")  # where the model begins
    for flags in (["--algorithm", "magic"], ["--timeout", "-1"], ["--max-states", "many"], ["--bogus"],
                  ["--timeout", "nan"], ["--timeout", "inf"], ["--timeout", "0"], ["--max-states", "0"],
                  ["--max-states", "-5"]):
        done = swa("check", FT3, *flags)
        assert done.returncode == 2 and "usage:" in done.stderr
    assert swa().returncode == 2


# --- --trace-out ------------------------------------------------------------------------------

def test_trace_out(tmp_path):
    out = tmp_path / "trace.json"
    out.write_text("old content")
    done = swa("check", FT3, "--optimal", "--json", "--trace-out", str(out))
    assert done.returncode == 0
    assert json.loads(out.read_text()) == json.loads(done.stdout)
    assert [p.name for p in tmp_path.iterdir()] == ["trace.json"]
    human = swa("check", MUTEX, "--trace-out", str(tmp_path / "mutex.json"))
    assert "UNREACHABLE" in human.stdout
    assert json.loads((tmp_path / "mutex.json").read_text())["status"] == "unreachable"
    done = swa("check", FT3, "--trace-out", str(tmp_path / "no" / "such" / "dir.json"))
    assert done.returncode == 2 and "dir.json" in done.stderr


# --- fmt and the live progress line --------------------------------------------------------------

def test_fmt_round_trips():
    done = swa("fmt", FT3)
    assert done.returncode == 0
    assert parse(done.stdout) == load(ROOT / FT3)


def test_progress_line_on_a_terminal_shows_the_search_statistics():
    """swa check's live line is the console kit's (swa/console.py), fed by the search's statistics."""
    class Terminal(io.StringIO):
        def isatty(self) -> bool:
            return True

    term = Terminal()
    line = Progress("swa check", stream=term)
    line.update(note=report.stats_line(Stats("astar", 50_000, 60_000, 2.5), precision=1))
    assert "swa check: astar: 50,000 states explored, 60,000 stored, 2.5 s, 20,000 states/s" in term.getvalue()
    line.close()
    assert term.getvalue().endswith("\r") and "\n" not in term.getvalue()


# --- issue 11: flags, exit codes of internal errors ---------------------------------------------

def test_optimal_with_bfs_is_a_usage_error():
    done = swa("check", FT3, "--optimal", "--algorithm", "bfs")
    assert done.returncode == 2 and done.stdout == ""
    assert "--optimal" in done.stderr and "dfs" in done.stderr and "Traceback" not in done.stderr


def test_without_optimal_dfs_and_astar_stop_at_the_first_goal(tmp_path):
    """A 10-process job shop whose optimum takes 874 states to prove (dfs): without
    --optimal, dfs stops at the first schedule found, well inside --max-states (exit 0, not
    proven optimal); with it, the limit is hit (exit 3). A* stops at the first goal state it
    generates, no later than the proof."""
    from swa.fmt import format_model
    from swa.jobshop import jobshop_model, random_jobshop

    path = write(tmp_path, "js.swa", format_model(jobshop_model(random_jobshop(5, 5, seed=1))))
    done = swa("check", path, "--algorithm", "dfs", "--max-states", "300", "--json")
    doc = json.loads(done.stdout)
    assert done.returncode == 0, done.stderr
    assert (doc["status"], doc["optimal"], doc["limit"]) == ("reached", False, None)
    proving = swa("check", path, "--optimal", "--algorithm", "dfs", "--max-states", "300", "--json")
    assert proving.returncode == 3 and json.loads(proving.stdout)["limit"] == "max-states"
    assert "not proven optimal" in swa("check", path, "--algorithm", "dfs", "--max-states", "300").stdout
    first = json.loads(swa("check", FT3, "--algorithm", "astar", "--json").stdout)
    best = json.loads(swa("check", FT3, "--algorithm", "astar", "--optimal", "--json").stdout)
    assert (first["status"], first["optimal"], best["optimal"]) == ("reached", False, True)
    assert first["stats"]["states_explored"] <= best["stats"]["states_explored"]


def test_an_internal_error_exits_70_never_1(monkeypatch, capsys):
    """A TraceError (a trace that does not replay: a checker bug) must not read as "unreachable"."""
    import importlib

    import swa.cli
    from swa.trace import TraceError

    check_module = importlib.import_module("swa.check")  # `swa.check` is also the function
    def broken_replay(model, steps, initial=None):
        raise TraceError("step 0: recorded state differs from the replayed one")

    monkeypatch.setattr(check_module, "replay", broken_replay)
    assert swa.cli.main(["check", FT3, "--optimal"]) == 70
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "internal error" in err and "TraceError" in err and "--debug" in err
    assert "Traceback" not in err
    assert swa.cli.main(["--debug", "check", FT3, "--optimal"]) == 70
    err = capsys.readouterr().err
    assert "Traceback" in err and "broken_replay" in err
