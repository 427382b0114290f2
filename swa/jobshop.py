"""Job-shop scheduling as a network of stopwatch automata.

A job is a sequence of operations ``(machine, duration)`` done in order, each on its machine,
with no two operations on one machine at the same time. The makespan (time when every job is
done) is minimised by ``swa check --optimal`` on the goal "every job is in ``done``".

The network has one process per job and one per machine (``J1..Jn``, ``M1..Mm``):

* job ``Ji`` has a clock ``Ji.x`` and locations ``wait<k>`` (before operation ``k``; ``x`` is
  stopped at 0), ``run<k>`` (operation ``k`` on its machine; invariant ``x <= d``) and ``done``;
  ``wait<k> -> run<k>`` synchronises ``take_<m>!`` and resets ``x``, ``run<k> -> wait<k+1>``
  (or ``done``) has guard ``x >= d``, synchronises ``release_<m>!`` and resets ``x``;
* machine ``Mm`` alternates ``free -[take_<m>?]-> busy -[release_<m>?]-> free``.

The non-lazy (event-driven) semantics is exact here: some optimal schedule is semi-active
(every operation starts when its job's previous operation or its machine's previous operation
ends), and those instants are event points.

With ``bounds`` (the default) the model declares additive lower bounds (``remaining >= sum
{...}``, docs/language.md): per machine, the processing its jobs still need on it (each job's
term: the durations of its operations left on that machine, minus ``x`` while one of them is
under way), and per job, its remaining processing. Both are admissible: a machine processes
one operation at a time, a job one operation at a time.

:func:`read_jobshop` reads an instance in the standard text format (OR-Library, JSPLIB): a line
``jobs machines``, then one line per job of ``machine duration`` pairs in the job's order, machines
numbered from 0; lines starting with ``#`` and blank lines are comments. ``swa jobshop FILE``
checks it (docs/models.md).

``preemptive=True`` adds locations ``pre<k>`` where the job holds no machine and its clock is
stopped, so an operation may be interrupted and resumed later with its progress kept. Every
edge where ``x`` switches between running and stopped pins it with an equality (``x == c`` for
``c = 1 .. d-1``), as the initialised-stopwatch condition demands; with integer durations all
event points are integers, so this allows preemption at every integer instant.
"""

from __future__ import annotations

import random
import re
from fractions import Fraction
from pathlib import Path

from swa.errors import Diagnostic, ModelError
from swa.model import Atom, BoundTerm, Edge, GoalAtom, Location, Model, Process, Remaining, Reset, SumEntry, Sync
from swa.parser import MAX_DIGITS, default_name, read_source

Job = list[tuple[int, int]]
"""A job: its operations as ``(machine index, duration)``, machines numbered from 0."""

FT06: list[Job] = [
    [(2, 1), (0, 3), (1, 6), (3, 7), (5, 3), (4, 6)],
    [(1, 8), (2, 5), (4, 10), (5, 10), (0, 10), (3, 4)],
    [(2, 5), (3, 4), (5, 8), (0, 9), (1, 1), (4, 7)],
    [(1, 5), (0, 5), (2, 5), (3, 3), (4, 8), (5, 9)],
    [(2, 9), (1, 3), (4, 5), (5, 4), (0, 3), (3, 1)],
    [(1, 3), (3, 3), (5, 9), (0, 10), (4, 4), (2, 1)],
]
"""Fisher and Thompson's 6 x 6 instance (1963, OR-Library ``ft06``); optimal makespan 55."""


def jobshop_model(jobs: list[Job], preemptive: bool = False, name: str = "jobshop", bounds: bool = True) -> Model:
    """The stopwatch-automata model of a job-shop instance (durations: non-negative integers; an
    operation of duration 0 takes and releases its machine at one instant, so it needs it free then)."""
    machines = sorted({m for job in jobs for m, _ in job})
    events = tuple(f"{kind}_M{m + 1}" for m in machines for kind in ("take", "release"))
    processes = [_job_process(f"J{i + 1}", job, preemptive) for i, job in enumerate(jobs)]
    processes += [_machine_process(f"M{m + 1}") for m in machines]
    goal = tuple(GoalAtom(f"J{i + 1}", "done") for i in range(len(jobs)))
    remaining: tuple[Remaining, ...] = ()
    if bounds:
        remaining = tuple(_load_bound(jobs, preemptive, {m}) for m in machines)
        remaining += tuple(_load_bound([job], preemptive, None, first=i) for i, job in enumerate(jobs))
    return Model(name=name, events=events, processes=tuple(processes), goal=goal, remaining=remaining)


def _load_bound(jobs: list[Job], preemptive: bool, on: set[int] | None, first: int = 0) -> Remaining:
    """``remaining >= sum {...}``: the processing still due on the machines ``on`` (None: all) of
    these jobs (numbered from ``first``), per job and location."""
    entries = []
    for i, job in enumerate(jobs, start=first):
        name, x = f"J{i + 1}", f"J{i + 1}.x"

        def due(k: int, job=job) -> int:
            return sum(d for m, d in job[k:] if on is None or m in on)

        for k, (m, d) in enumerate(job):
            counted = on is None or m in on
            locations = [f"run{k}"] + ([f"pre{k}"] if preemptive and d > 1 else [])
            if due(k):
                entries.append(SumEntry(name, f"wait{k}", BoundTerm(Fraction(due(k)))))
            for loc in locations:
                if counted:
                    entries.append(SumEntry(name, loc, BoundTerm(Fraction(due(k)), x)))
                elif due(k + 1):
                    entries.append(SumEntry(name, loc, BoundTerm(Fraction(due(k + 1)))))
    return Remaining((), sum=tuple(entries))


def _job_process(name: str, job: Job, preemptive: bool) -> Process:
    x = f"{name}.x"
    zero = (Reset(x, Fraction(0)),)
    locations: list[Location] = []
    edges: list[Edge] = []
    for k, (m, d) in enumerate(job):
        machine, dur = f"M{m + 1}", Fraction(d)
        after = f"wait{k + 1}" if k + 1 < len(job) else "done"
        locations.append(Location(f"wait{k}", initial=k == 0, stopped=(x,)))
        locations.append(Location(f"run{k}", invariant=(Atom(x, "<=", dur),)))
        edges.append(Edge(f"wait{k}", f"run{k}", sync=Sync(f"take_{machine}", True), resets=zero))
        edges.append(
            Edge(f"run{k}", after, guard=(Atom(x, ">=", dur),), sync=Sync(f"release_{machine}", True),
                 resets=zero)
        )
        if preemptive and d > 1:
            locations.append(Location(f"pre{k}", stopped=(x,)))
            for c in range(1, d):
                pin = (Atom(x, "==", Fraction(c)),)
                edges.append(Edge(f"run{k}", f"pre{k}", guard=pin, sync=Sync(f"release_{machine}", True)))
                edges.append(Edge(f"pre{k}", f"run{k}", guard=pin, sync=Sync(f"take_{machine}", True)))
    locations.append(Location("done", stopped=(x,)))
    return Process(name, clocks=(x,), locations=tuple(locations), edges=tuple(edges))


def _machine_process(name: str) -> Process:
    return Process(
        name,
        locations=(Location("free", initial=True), Location("busy")),
        edges=(
            Edge("free", "busy", sync=Sync(f"take_{name}", False)),
            Edge("busy", "free", sync=Sync(f"release_{name}", False)),
        ),
    )


def random_jobshop(n_jobs: int, n_machines: int, seed: int, max_duration: int = 9) -> list[Job]:
    """A random instance: every job visits every machine once, in a random order."""
    rng = random.Random(seed)
    jobs = []
    for _ in range(n_jobs):
        order = list(range(n_machines))
        rng.shuffle(order)
        jobs.append([(m, rng.randint(1, max_duration)) for m in order])
    return jobs


def read_jobshop(path: str | Path) -> tuple[str, list[Job]]:
    """The model name (the file's stem) and the jobs of an instance file in the standard text
    format; bad input raises :class:`ModelError` naming the file, line and column."""
    return default_name(str(path)), parse_jobshop(read_source(path), str(path))


def parse_jobshop(text: str, filename: str = "<string>") -> list[Job]:
    """The jobs of an instance in the standard text format (see the module's docstring)."""
    lines = text.splitlines()
    rows = [(number, _numbers(line, number, filename)) for number, line in enumerate(lines, start=1)
            if line.strip() and not line.lstrip().startswith("#")]

    def fail(line: int, column: int, message: str) -> ModelError:
        return ModelError([Diagnostic(filename, line, column, message)])

    def after(line: int) -> int:
        """The column just after the last character of ``line``."""
        return len(lines[line - 1].rstrip()) + 1

    if not rows:
        raise fail(1, 1, "no instance: expected a line 'jobs machines', then one line per job")
    (header_line, header), job_rows = rows[0], rows[1:]
    if len(header) != 2:
        raise fail(header_line, header[2][1] if len(header) > 2 else after(header_line),
                   f"expected the header 'jobs machines' (two integers), found {len(header)}")
    (n_jobs, jobs_at), (n_machines, machines_at) = header
    if n_jobs < 1 or n_machines < 1:
        raise fail(header_line, jobs_at if n_jobs < 1 else machines_at,
                   "the instance needs at least one job and one machine")
    if len(job_rows) > n_jobs:
        line, values = job_rows[n_jobs]
        raise fail(line, values[0][1], f"the header announces {n_jobs} jobs: this line is one more")
    if len(job_rows) < n_jobs:
        last = job_rows[-1][0] if job_rows else header_line
        raise fail(last, after(last), f"unexpected end of file: the header announces {n_jobs} jobs, "
                                      f"the file has {len(job_rows)}")
    jobs = []
    for line, values in job_rows:
        if len(values) != 2 * n_machines:
            raise fail(line, values[2 * n_machines][1] if len(values) > 2 * n_machines else after(line),
                       f"expected {n_machines} 'machine duration' pairs (the header's machines), "
                       f"found {len(values)} numbers")
        job = []
        for (machine, machine_at), (duration, _) in zip(values[::2], values[1::2], strict=True):
            if machine >= n_machines:
                raise fail(line, machine_at, f"machine {machine} out of range: machines are 0 .. {n_machines - 1}")
            job.append((machine, duration))
        jobs.append(job)
    return jobs


def _numbers(line: str, number: int, filename: str) -> list[tuple[int, int]]:
    """The integers of a line with their columns; anything else raises :class:`ModelError`."""
    values = []
    for word in re.finditer(r"\S+", line):
        text, column = word.group(), word.start() + 1
        if not (text.isascii() and text.isdigit() and len(text) <= MAX_DIGITS):
            what = "a non-negative integer" if len(text) <= MAX_DIGITS else f"at most {MAX_DIGITS} digits"
            raise ModelError([Diagnostic(filename, number, column, f"expected {what}, found '{text[:20]}'")])
        values.append((int(text), column))
    return values
