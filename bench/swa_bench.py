"""Benchmark of the swa engine: per model and algorithm, states explored, states/s, seconds, peak memory.

Every run is a fresh subprocess (so peak memory is that run's own), timed out after ``--timeout``
seconds by the engine (status ``limit``). The table goes into docs/benchmarks.md between the
``swa-bench`` markers, with the machine and the date. Not a test: ``make bench`` runs it.

    python bench/swa_bench.py [--timeout S] [--no-write]
"""

from __future__ import annotations

import argparse
import datetime
import json
import platform
import re
import resource
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DOC = ROOT / "docs" / "benchmarks.md"
START, END = "<!-- swa-bench:start -->", "<!-- swa-bench:end -->"
ALGORITHMS = ("bfs", "dfs", "astar")
GENERATED = ["jobshop:5:5:4", "jobshop:5:5:1"]
"""10-process models: ``jobshop:J:M:S`` is ``jobshop_model(random_jobshop(J, M, seed=S))``."""


def models() -> list[str]:
    shipped = sorted(str(p.relative_to(ROOT)) for p in (ROOT / "models").rglob("*.swa"))
    return shipped + GENERATED


def run_one(spec: str, algorithm: str, timeout: float) -> dict:
    """Run one check in this process and describe it (called in the child process)."""
    from swa.check import check
    from swa.jobshop import jobshop_model, random_jobshop
    from swa.parser import load

    if spec.startswith("jobshop:"):
        n_jobs, n_machines, seed = (int(v) for v in spec.split(":")[1:])
        model = jobshop_model(random_jobshop(n_jobs, n_machines, seed))
    else:
        model = load(ROOT / spec)
    rss_before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    result = check(model, optimal=algorithm != "bfs", algorithm=algorithm, timeout=timeout)
    rss_after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return {
        "model": spec,
        "processes": len(model.processes),
        "algorithm": algorithm,
        "status": result.status,
        "time": None if result.time is None else str(result.time),
        "explored": result.stats.states_explored,
        "stored": result.stats.states_stored,
        "seconds": result.stats.seconds,
        "rate": result.stats.states_per_second,
        "peak_mib": rss_after / 1024,  # ru_maxrss is in KiB on Linux
        "search_mib": (rss_after - rss_before) / 1024,
    }


def measure(spec: str, algorithm: str, timeout: float) -> dict:
    child = subprocess.run([sys.executable, __file__, "--child", spec, algorithm, "--timeout", str(timeout)],
                           capture_output=True, text=True, cwd=ROOT, check=True)
    return json.loads(child.stdout)


def cpu_name() -> str:
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return platform.processor() or "unknown"
    match = re.search(r"^model name\s*:\s*(.+)$", text, re.MULTILINE)
    return match.group(1).strip() if match else "unknown"


def table(rows: list[dict], timeout: float) -> str:
    lines = [
        f"Measured {datetime.date.today().isoformat()} on {platform.platform()}, CPU: {cpu_name()}, "
        f"Python {platform.python_version()}, one core, engine timeout {timeout:g} s per run "
        "(`python bench/swa_bench.py`).",
        "",
        "| model | processes | algorithm | status | time | states explored | states stored | seconds "
        "| states/s | peak RSS MiB | search MiB |",
        "|---|---:|---|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        lines.append(
            f"| {r['model']} | {r['processes']} | {r['algorithm']} | {r['status']} | {r['time'] or '-'} "
            f"| {r['explored']:,} | {r['stored']:,} | {r['seconds']:.3f} | {r['rate']:,.0f} "
            f"| {r['peak_mib']:.0f} | {r['search_mib']:.0f} |"
        )
    return "\n".join(lines)


def write_doc(text: str, start: str = START, end: str = END) -> None:
    """Put ``text`` between the markers ``start`` and ``end`` of docs/benchmarks.md."""
    doc = DOC.read_text() if DOC.exists() else f"# Benchmarks\n\n{start}\n{end}\n"
    head, rest = doc.split(start, 1)
    _, tail = rest.split(end, 1)
    DOC.write_text(f"{head}{start}\n{text}\n{end}{tail}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--timeout", type=float, default=60.0, help="engine timeout per run (seconds)")
    parser.add_argument("--no-write", action="store_true", help="print the table, leave docs/benchmarks.md")
    parser.add_argument("--child", nargs=2, metavar=("MODEL", "ALGORITHM"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        sys.path.insert(0, str(ROOT))
        print(json.dumps(run_one(*args.child, args.timeout)))
        return
    rows = []
    for spec in models():
        for algorithm in ALGORITHMS:
            rows.append(measure(spec, algorithm, args.timeout))
            r = rows[-1]
            print(f"{spec} {algorithm}: {r['status']} {r['explored']:,} states, {r['seconds']:.2f} s, "
                  f"{r['rate']:,.0f} states/s", file=sys.stderr)
    text = table(rows, args.timeout)
    print(text)
    if not args.no_write:
        write_doc(text)


if __name__ == "__main__":
    main()
