"""Job-shop models against independent brute-force solvers written in plain Python (no swa).

* non-preemptive: enumerate every ordering of the operations on every machine; the makespan
  of an ordering is the longest path of the precedence graph (job order + machine order); the
  optimum is the shortest of those over the acyclic orderings;
* preemptive: a breadth-first search over unit time slots, where in each slot every machine
  processes one unit of at most one job whose current operation is on that machine; an operation
  of duration 0 is done the instant its job reaches it (every instant is an integer there, where
  whoever holds its machine may hand it over and take it back).

Operations of duration 0 (OR-Library's orb07 has one) count as any other in the non-preemptive
enumeration: such an operation still needs its machine free at the instant it is done.
"""

from __future__ import annotations

import itertools
import json
import random
from pathlib import Path

import pytest
from in_process import run_command

from swa.check import check
from swa.cli import main as swa_main
from swa.jobshop import FT06, jobshop_model, random_jobshop, read_jobshop
from swa.parser import load, parse

ROOT = Path(__file__).resolve().parent.parent
MODELS = ROOT / "models" / "jobshop"

FT3 = [[(0, 3), (1, 2), (2, 2)], [(0, 2), (2, 1), (1, 4)], [(1, 4), (2, 3), (0, 1)]]


def longest_path(jobs, machine_orders) -> int | None:
    """Makespan of the semi-active schedule with these machine orders; None if they form a cycle."""
    preds = {(j, k): [(j, k - 1)] if k else [] for j, job in enumerate(jobs) for k in range(len(job))}
    for order in machine_orders:
        for a, b in zip(order, order[1:], strict=False):
            preds[b].append(a)
    finish: dict[tuple[int, int], int] = {}
    pending = dict(preds)
    while pending:
        ready = [op for op, ps in pending.items() if all(p in finish for p in ps)]
        if not ready:
            return None
        for op in ready:
            j, k = op
            finish[op] = max((finish[p] for p in preds[op]), default=0) + jobs[j][k][1]
            del pending[op]
    return max(finish.values())


def brute_force_makespan(jobs) -> int:
    on_machine: dict[int, list[tuple[int, int]]] = {}
    for j, job in enumerate(jobs):
        for k, (m, _) in enumerate(job):
            on_machine.setdefault(m, []).append((j, k))
    spans = (
        longest_path(jobs, orders)
        for orders in itertools.product(*(itertools.permutations(ops) for ops in on_machine.values()))
    )
    return min(s for s in spans if s is not None)


def brute_force_preemptive(jobs) -> int:
    """Optimal makespan when operations may be interrupted at integer instants."""
    jobs = [[(m, d) for m, d in job if d] for job in jobs]
    level = {tuple((0, 0) for _ in jobs)}  # per job: (current operation, units of it done)
    t = 0
    while not any(all(k == len(jobs[j]) for j, (k, _) in enumerate(s)) for s in level):
        following = set()
        for s in level:
            active = [j for j, (k, _) in enumerate(s) if k < len(jobs[j])]
            for r in range(len(active) + 1):
                for chosen in itertools.combinations(active, r):
                    machines = [jobs[j][s[j][0]][0] for j in chosen]
                    if len(set(machines)) < len(machines):
                        continue
                    nxt = list(s)
                    for j in chosen:
                        k, u = s[j]
                        nxt[j] = (k + 1, 0) if u + 1 == jobs[j][k][1] else (k, u + 1)
                    following.add(tuple(nxt))
        level, t = following, t + 1
    return t


def test_brute_force_on_ft3():
    assert brute_force_makespan(FT3) == 11
    assert brute_force_preemptive(FT3) == 10


def test_shipped_files_are_the_generator_models():
    assert load(MODELS / "ft3.swa") == jobshop_model(FT3, name="ft3", bounds=False)
    assert load(MODELS / "preemptive.swa") == jobshop_model(FT3, preemptive=True, name="preemptive", bounds=False)
    assert load(MODELS / "ft06.swa") == jobshop_model(FT06, name="ft06", bounds=False)


@pytest.mark.parametrize("algorithm", ["dfs", "astar"])
def test_ft3_optimum_matches_brute_force(algorithm):
    expected_by_file = {"ft3.swa": brute_force_makespan(FT3), "preemptive.swa": brute_force_preemptive(FT3)}
    for name, expected in expected_by_file.items():
        result = check(load(MODELS / name), optimal=True, algorithm=algorithm)
        assert (result.status, result.optimal, result.time) == ("reached", True, expected)


@pytest.mark.parametrize("seed", range(4))
def test_random_instances_match_brute_force(seed):
    jobs = random_jobshop(3, 3, seed, max_duration=5)
    expected = brute_force_makespan(jobs)
    for algorithm in ("dfs", "astar"):
        result = check(jobshop_model(jobs), optimal=True, algorithm=algorithm)
        assert (result.optimal, result.time) == (True, expected), (jobs, algorithm)


def with_zeros(seed: int, n_jobs: int, n_machines: int) -> list:
    """A random instance where about a third of the operations take no time, one at least."""
    rng = random.Random(seed)
    jobs = [[(m, rng.choice((0, 0, 1, 2, 3, 5))) for m in rng.sample(range(n_machines), n_machines)]
            for _ in range(n_jobs)]
    job, k = rng.randrange(n_jobs), rng.randrange(n_machines)
    jobs[job][k] = (jobs[job][k][0], 0)
    return jobs


@pytest.mark.parametrize("seed", range(6))
def test_operations_of_duration_zero_match_brute_force(seed):
    jobs = with_zeros(seed, 3, 3)
    assert any(d == 0 for job in jobs for _, d in job)
    expected = brute_force_makespan(jobs)
    for algorithm, compiled in itertools.product(("dfs", "astar"), (True, False)):
        result = check(jobshop_model(jobs), optimal=True, algorithm=algorithm, compiled=compiled)
        assert (result.optimal, result.time) == (True, expected), (jobs, algorithm, compiled)
    preemptive = check(jobshop_model(jobs, preemptive=True), optimal=True)
    assert (preemptive.optimal, preemptive.time) == (True, brute_force_preemptive(jobs)), jobs


def test_a_zero_duration_needs_its_machine_free():
    """Job 2's operation of duration 0 on machine 0 (after 1 on machine 1) cannot happen while job 1
    holds machine 0: either job 1 waits for it (job 1 on machine 0 from 1 to 5) or it waits for job 1
    (job 2 ends at 7). Were it free, the optimum would be 4 (job 1 from 0 to 4)."""
    jobs = [[(0, 4)], [(1, 1), (0, 0), (1, 3)]]
    assert brute_force_makespan(jobs) == 5
    for algorithm in ("dfs", "astar"):
        assert check(jobshop_model(jobs), optimal=True, algorithm=algorithm).time == 5


@pytest.mark.parametrize("seed", range(3))
def test_random_preemptive_instances_match_brute_force(seed):
    jobs = random_jobshop(3, 2, seed, max_duration=3)
    expected = brute_force_preemptive(jobs)
    assert expected <= brute_force_makespan(jobs)
    result = check(jobshop_model(jobs, preemptive=True), optimal=True)
    assert (result.optimal, result.time) == (True, expected), jobs


def test_random_jobshop_is_seeded_and_visits_every_machine_once():
    jobs = random_jobshop(4, 3, seed=7)
    assert jobs == random_jobshop(4, 3, seed=7)
    assert jobs != random_jobshop(4, 3, seed=8)
    assert len(jobs) == 4
    for job in jobs:
        assert sorted(m for m, _ in job) == [0, 1, 2]
        assert all(1 <= d <= 9 for _, d in job)


def test_model_shape():
    model = jobshop_model([[(0, 2), (1, 1)], [(1, 3)]])
    assert [p.name for p in model.processes] == ["J1", "J2", "M1", "M2"]
    assert model.events == ("take_M1", "release_M1", "take_M2", "release_M2")
    assert [(g.process, g.location) for g in model.goal] == [("J1", "done"), ("J2", "done")]
    j1 = model.process("J1")
    assert [loc.name for loc in j1.locations] == ["wait0", "run0", "wait1", "run1", "done"]
    assert check(model, optimal=True).time == 4


@pytest.mark.parametrize("preemptive", [False, True])
def test_declared_load_bounds_are_admissible_and_round_trip(preemptive):
    """swa.jobshop declares per-machine and per-job additive bounds; they hold (the optimum is
    the brute force's) and survive `swa fmt` and parsing."""
    from swa.bounds import declared_bound
    from swa.fmt import format_model
    from swa.parser import parse
    from swa.semantics import Semantics

    for seed in range(3):
        jobs = random_jobshop(3, 2, seed, max_duration=3)
        model = jobshop_model(jobs, preemptive=preemptive)
        assert len(model.remaining) == 2 + 3 and all(r.sum for r in model.remaining)
        assert parse(format_model(model)) == model
        expected = (brute_force_preemptive if preemptive else brute_force_makespan)(jobs)
        sem = Semantics(model)
        loads = [sum(d for job in jobs for m, d in job if m == machine) for machine in (0, 1)]
        assert declared_bound(sem)(sem.initial()) == max(loads + [sum(d for _, d in job) for job in jobs])
        for algorithm in ("dfs", "astar"):
            result = check(model, optimal=True, algorithm=algorithm, use_automatic_bound=False)
            assert (result.optimal, result.time) == (True, expected)


# --- the standard text format (swa.jobshop.read_jobshop, `swa jobshop`) --------------------------

FT3_TEXT = """#+++++++++++++++++++++++++++++
# ft3: the 3 x 3 instance of models/jobshop/ft3.swa
#+++++++++++++++++++++++++++++
3 3
0 3 1 2 2 2

0 2 2 1 1 4
1 4  2 3  0 1
"""


def test_standard_text_format_gives_the_model_of_the_swa_file(tmp_path):
    path = tmp_path / "ft3.txt"
    path.write_text(FT3_TEXT)
    name, jobs = read_jobshop(path)
    assert (name, jobs) == ("ft3", FT3)
    assert jobshop_model(jobs, name=name, bounds=False) == load(MODELS / "ft3.swa")


@pytest.mark.parametrize("flags", [[], ["--no-bounds", "--algorithm", "dfs"]])
def test_swa_jobshop_finds_the_optimum_of_the_swa_file(tmp_path, flags):
    path = tmp_path / "ft3.txt"
    path.write_text(FT3_TEXT)
    done = run_command(swa_main, ["jobshop", str(path), "--optimal", "--json", *flags], ROOT)
    doc = json.loads(done.stdout)
    expected = check(load(MODELS / "ft3.swa"), optimal=True)
    assert (done.returncode, doc["model"], doc["optimal"], doc["time"]) == (0, "ft3", True, str(expected.time))
    assert expected.time == brute_force_makespan(FT3)


def test_swa_jobshop_prints_the_model_in_the_swa_language(tmp_path):
    path = tmp_path / "ft3.txt"
    path.write_text(FT3_TEXT)
    done = run_command(swa_main, ["jobshop", str(path), "--to-swa", "--no-bounds"], ROOT)
    assert done.returncode == 0 and parse(done.stdout, "ft3.swa") == load(MODELS / "ft3.swa")


@pytest.mark.parametrize(("text", "where", "message"), [
    ("# only a comment\n", "1:1", "no instance"),
    ("3\n", "1:2", "expected the header 'jobs machines'"),
    ("2 2\n0 1 1 1\n", "2:8", "unexpected end of file: the header announces 2 jobs, the file has 1"),
    ("1 2\n0 1 1 1\n1 1 0 1\n", "3:1", "the header announces 1 jobs: this line is one more"),
    ("1 2\n0 1 1 x\n", "2:7", "expected a non-negative integer, found 'x'"),
    ("1 2\n0 1 -1 1\n", "2:5", "expected a non-negative integer, found '-1'"),
    ("1 2\n0 1 2 3\n", "2:5", "machine 2 out of range: machines are 0 .. 1"),
    ("1 2\n0 1 1\n", "2:6", "expected 2 'machine duration' pairs"),
    ("0 2\n", "1:1", "the instance needs at least one job and one machine"),
])
def test_bad_instance_names_file_line_and_column(tmp_path, text, where, message):
    path = tmp_path / "bad.txt"
    path.write_text(text)
    done = run_command(swa_main, ["jobshop", str(path), "--optimal"], ROOT)
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr.startswith(f"{path}:{where}: error: {message}"), done.stderr
