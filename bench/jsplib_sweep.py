"""Classic job shops beyond the issues' instances: every JSPLIB instance up to a size, checked by swa.

JSPLIB (github.com/tamy0612/JSPLIB, not shipped here) holds the OR-Library and Taillard instances in
the standard text format and their published optima or bounds in ``instances.json``. Each instance
runs in a fresh process: ``swa.jobshop.read_jobshop``, ``jobshop_model(jobs, bounds=False)`` (no
declared bound: what ``swa jobshop FILE --no-bounds`` checks) and ``check(..., optimal=True)`` with a
limit of ``--timeout`` CPU seconds of that process (``clock=time.thread_time``, so the machine's
load does not change the budget); ``--algorithm cp-sat`` runs CP-SAT instead (OR-Tools' textbook
model of ``bench/jobshop_bench.py``, one worker, ``--timeout`` seconds of its own clock, which is
wall time: run it on a quiet machine; it needs the ``bench`` extra). Every answer is compared with
the published numbers: a proven optimum other than the published optimum, or a schedule below a
published lower bound, is marked ``WRONG`` (the exit status is then 1). Rows go to ``--out`` as
JSON lines, one per instance and algorithm; a rerun skips the rows already there, so a killed
sweep goes on where it stopped, and more ``--algorithm`` columns can be added later. The Markdown
table for docs/benchmarks.md (one line per instance, a column group per algorithm) is printed at
the end.

    python bench/jsplib_sweep.py JSPLIB_DIR [--timeout S] [--algorithm dfs|astar|cp-sat ...] [--max-ops N]
                                [--match REGEX] [--workers K] [--out FILE]
"""

from __future__ import annotations

import argparse
import datetime
import json
import platform
import re
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
from bench.swa_bench import cpu_name  # noqa: E402

CHILD = """
import json, sys, time
from swa.check import check
from swa.jobshop import jobshop_model, read_jobshop
name, jobs = read_jobshop(sys.argv[1])
began = time.thread_time()
result = check(jobshop_model(jobs, name=name, bounds=False), optimal=True, algorithm=sys.argv[2],
               timeout=float(sys.argv[3]), clock=time.thread_time)
print(json.dumps({"status": "optimal" if result.optimal else result.status,
                  "makespan": None if result.time is None else int(result.time),
                  "explored": result.stats.states_explored, "cpu": time.thread_time() - began}))
"""
CP_SAT = """
import json, sys, time
sys.path.insert(0, sys.argv[4])
from ortools.sat.python import cp_model  # imported before the clock starts: the solve alone is timed
from bench.jobshop_bench import run_cpsat
from swa.jobshop import read_jobshop
began = time.process_time()
out = run_cpsat(read_jobshop(sys.argv[1])[1], float(sys.argv[3]))
print(json.dumps({"status": out["status"], "makespan": None if out["makespan"] is None else int(out["makespan"]),
                  "explored": out["explored"], "cpu": time.process_time() - began}))
"""


def verdict(row: dict) -> str:
    """``WRONG`` when the answer contradicts the published numbers (the row's ``optimum`` or
    ``lower``), else how it compares."""
    span, optimum, lower = row["makespan"], row["optimum"], row["lower"]
    if span is None:
        return "no schedule"
    if row["status"] == "optimal" and optimum is not None and span != optimum:
        return "WRONG"
    if span < (optimum if optimum is not None else lower or 0):
        return "WRONG"
    if row["status"] == "optimal":
        return "proven"
    best = optimum if optimum is not None else lower
    return f"+{100 * (span - best) / best:.1f} %" + ("" if optimum is not None else " (of the lower bound)")


def run(entry: dict, folder: Path, algorithm: str, timeout: float) -> dict:
    child = CP_SAT if algorithm == "cp-sat" else CHILD
    done = subprocess.run([sys.executable, "-c", child, str(folder / entry["path"]), algorithm, str(timeout),
                           str(ROOT)], capture_output=True, text=True, cwd=ROOT)
    row = {"instance": entry["name"], "size": f"{entry['jobs']}x{entry['machines']}", "algorithm": algorithm,
           "optimum": entry.get("optimum"), "lower": (entry.get("bounds") or {}).get("lower")}
    if done.returncode != 0:
        return row | {"status": "error", "makespan": None, "explored": None, "cpu": None,
                      "verdict": f"exit {done.returncode}: {done.stderr.strip().splitlines()[-1:]}"}
    row |= json.loads(done.stdout.splitlines()[-1])
    return row | {"verdict": verdict(row)}


def table(rows: dict, entries: list[dict], algorithms: list[str], timeout: float) -> str:
    """One line per instance: the published number, then per algorithm its best, status, explored
    states (CP-SAT: branches) and CPU seconds, and the first algorithm's verdict (or which were wrong)."""
    head = "| instance | jobs × machines | published |" + "".join(
        f" {a}: best | status | explored | CPU s |" for a in algorithms) + f" {algorithms[0]}'s verdict |"
    lines = [f"Measured {datetime.date.today().isoformat()} on {platform.platform()}, CPU: {cpu_name()}, "
             f"Python {platform.python_version()}, limit {timeout:g} s per run (`python bench/jsplib_sweep.py`).",
             "", head, "|---|---|---:|" + "---:|---|---:|---:|" * len(algorithms) + "---|"]
    for e in entries:
        first = rows[e["name"], algorithms[0]]
        published = first["optimum"] if first["optimum"] is not None else f"≥ {first['lower']}"
        cells, verdicts = [], []
        for a in algorithms:
            r = rows[e["name"], a]
            status = "proven" if r["status"] == "optimal" else r["status"]
            explored = "" if r["explored"] is None else f"{r['explored']:,}"
            cpu = "" if r["cpu"] is None else f"{r['cpu']:.1f}"
            cells.append(f" {r['makespan'] if r['makespan'] is not None else '–'} | {status} | {explored} | {cpu} |")
            verdicts.append(r["verdict"].replace(" (of the lower bound)", " of the bound"))
        wrong = [a for a, v in zip(algorithms, verdicts, strict=True) if v == "WRONG"]
        verdict = f"WRONG ({', '.join(wrong)})" if wrong else verdicts[0]
        lines.append(f"| {e['name']} | {e['jobs']} × {e['machines']} | {published} |{''.join(cells)} {verdict} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("jsplib", type=Path, help="a JSPLIB checkout: instances.json and instances/")
    parser.add_argument("--timeout", type=float, default=20.0, help="CPU seconds per run (default 20)")
    parser.add_argument("--algorithm", choices=("dfs", "astar", "cp-sat"), action="append",
                        help="repeatable, one table column group each (default: dfs)")
    parser.add_argument("--max-ops", type=int, default=300, help="largest jobs x machines (default 300)")
    parser.add_argument("--match", default=".", help="only the instances whose name matches this regex")
    parser.add_argument("--workers", type=int, default=1, help="runs at once (default 1; one core each)")
    parser.add_argument("--out", type=Path, default=Path("jsplib-sweep.jsonl"), help="rows, JSON lines (resumed)")
    args = parser.parse_args()
    algorithms = args.algorithm or ["dfs"]
    entries = [e for e in json.loads((args.jsplib / "instances.json").read_text())
               if e["jobs"] * e["machines"] <= args.max_ops and re.search(args.match, e["name"])]
    done = {}
    if args.out.exists():
        for line in args.out.read_text().splitlines():
            row = json.loads(line)
            done[row["instance"], row["algorithm"]] = row
    for algorithm in algorithms:
        todo = [e for e in entries if (e["name"], algorithm) not in done]
        with ThreadPoolExecutor(args.workers) as pool, args.out.open("a") as out:
            for row in pool.map(lambda e, a=algorithm: run(e, args.jsplib, a, args.timeout), todo):
                done[row["instance"], row["algorithm"]] = row
                out.write(json.dumps(row) + "\n")
                out.flush()
                print(f"{row['instance']} {algorithm}: {row['makespan']} {row['status']} ({row['verdict']})",
                      file=sys.stderr)
    print(table(done, entries, algorithms, args.timeout))
    wrong = [k for k in done if k[1] in algorithms and done[k]["verdict"] == "WRONG"]
    sys.exit(1 if wrong else 0)


if __name__ == "__main__":
    main()
