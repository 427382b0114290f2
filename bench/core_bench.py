"""The compiled search core (swa._core, issue 22) against the pure-Python engine, in one run.

Per instance, algorithm and engine, a fresh subprocess (its peak memory is its own) runs one
optimal check with a limit in CPU seconds of the searching thread (``clock=time.thread_time``):
``compiled`` (the default engine), ``python`` (``check(..., compiled=False)``, the reference),
and, per ``--baseline NAME=DIR`` (a checkout of an earlier commit, e.g. ``git archive 24ca664 | tar
-x -C DIR``, its compiled core built there if it has one; repeatable), that commit's engine, named
NAME. Per run: status, makespan, states explored and stored, CPU
seconds, states explored per CPU second, peak RSS, the growth of the peak RSS during the check per
explored state, and bytes per stored state (the deep size of the store, :mod:`swa.memory`, measured
in a second run stopped at ``--memory-states`` stored states, so that the walk over the store does
not inflate the peak RSS of the first). The table goes into docs/benchmarks.md between the
``core-bench`` markers. Not a test.

    python bench/core_bench.py [--timeout S] [--baseline NAME=DIR ...] [--no-write]

*speed-up* is states per CPU second against the first baseline (without one: the pure-Python engine).
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import resource
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
from bench.swa_bench import cpu_name, write_doc  # noqa: E402

START, END = "<!-- core-bench:start -->", "<!-- core-bench:end -->"
SHARED = ROOT.parent / "shared" / "data" / "jobshop"
INSTANCES = ["ft06", "random:5:5:0", "random:5:5:1", "random:5:5:2", "random:5:5:3", "la01", "traffic:paper"]
"""``random:J:M:S`` is ``random_jobshop(J, M, seed=S)``; ``la01`` is read from ../shared/data/jobshop;
``traffic:paper`` is the swa model of models/traffic/paper.yaml (as ``traffic plan`` builds it)."""
ALGORITHMS = ("dfs", "astar")


def build(spec: str):
    """The swa model of an instance (in the child, with the engine's ``swa`` on the path)."""
    from swa.jobshop import FT06, jobshop_model, random_jobshop

    if spec == "ft06":
        return jobshop_model(FT06, bounds=False)
    if spec.startswith("random:"):
        n_jobs, n_machines, seed = (int(v) for v in spec.split(":")[1:])
        return jobshop_model(random_jobshop(n_jobs, n_machines, seed), bounds=False)
    if spec.startswith("traffic:"):
        from traffic.compile import compile_scenario
        from traffic.geometry import analyse
        from traffic.network import subdivide
        from traffic.scenario_yaml import load

        scenario = load(ROOT / "models" / "traffic" / f"{spec.split(':')[1]}.yaml")
        network = subdivide(scenario)
        return compile_scenario(scenario, network, analyse(scenario, network, False))
    from swa.jobshop import read_jobshop

    return jobshop_model(read_jobshop(SHARED / f"{spec}.txt")[1], name=spec, bounds=False)


def run_one(spec: str, algorithm: str, engine: str, timeout: float, memory_states: int) -> dict:
    """One check in this process (the child): the search's figures, then the store's bytes."""
    from swa.check import check

    options = {"compiled": engine == "compiled"} if engine in ("compiled", "python") else {}
    model = build(spec)
    rss_before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    cpu = time.process_time()
    result = check(model, optimal=True, algorithm=algorithm, timeout=timeout, clock=time.thread_time, **options)
    cpu = time.process_time() - cpu
    rss_after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    stats = result.stats
    sample = check(model, optimal=True, algorithm=algorithm, max_states=min(stats.states_stored, memory_states),
                   measure_memory=True, **options).stats
    return {
        "instance": spec, "algorithm": algorithm, "engine": engine,
        "status": "optimal" if result.optimal else result.status,
        "makespan": None if result.time is None else str(result.time),
        "explored": stats.states_explored, "stored": stats.states_stored,
        "cpu": cpu, "rate": stats.states_explored / cpu if cpu > 0 else 0.0,
        "peak_mib": rss_after / 1024,
        "rss_per_explored": (rss_after - rss_before) * 1024 / max(stats.states_explored, 1),
        "bytes_per_stored": sample.store_bytes / sample.states_stored if sample.store_bytes else None,
        "engine_root": str(Path(sys.modules["swa"].__file__).parent.parent),
    }


def measure(spec: str, algorithm: str, engine: str, args: argparse.Namespace) -> dict:
    root = dict(args.baseline).get(engine, str(ROOT))
    # this script from ROOT, then (ahead of ROOT, which importing it puts first) the engine's swa and traffic
    code = (f"import sys; sys.path.insert(0, {str(ROOT)!r}); import json; from bench.core_bench import run_one; "
            f"sys.path.insert(0, {root!r}); "
            f"print(json.dumps(run_one({spec!r}, {algorithm!r}, {engine!r}, {args.timeout!r}, "
            f"{args.memory_states!r})))")
    child = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=root, check=True)
    return json.loads(child.stdout.splitlines()[-1])


def baseline(text: str) -> tuple[str, str]:
    """``NAME=DIR`` of ``--baseline``."""
    name, sep, root = text.partition("=")
    if not (sep and name and root):
        raise argparse.ArgumentTypeError(f"expected NAME=DIR, not {text!r}")
    return name, root


def engine_names(args: argparse.Namespace) -> list[str]:
    """The engines of a run: this tree's compiled and pure-Python engines, then each baseline."""
    return ["compiled", "python"] + [name for name, _ in args.baseline]


def commit() -> str:
    done = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, cwd=ROOT)
    return done.stdout.strip() or "unknown"


def table(rows: list[dict], args: argparse.Namespace, load: tuple[float, float]) -> str:
    engines = engine_names(args)
    reference = engines[2] if len(engines) > 2 else "python"
    lines = [
        f"Measured {datetime.datetime.now(datetime.UTC):%Y-%m-%d %H:%M} UTC at commit {commit()} on "
        f"{platform.platform()}, CPU: {cpu_name()}, Python {platform.python_version()}, one process per run, "
        f"limit {args.timeout:g} CPU s per run, engines: {', '.join(engines)}"
        + "".join(f" ({name}: {root})" for name, root in args.baseline) + "; speed-up against "
        + reference + f"; load average (1 min) {load[0]:.2f} before, {load[1]:.2f} after"
        " (`python bench/core_bench.py`).",
        "",
        "| instance | algorithm | engine | status | makespan | explored | stored | CPU s | states/s | speed-up "
        "| bytes/stored state | RSS bytes/explored state | peak RSS MiB |",
        "|---|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        ref = next(x for x in rows if (x["instance"], x["algorithm"]) == (r["instance"], r["algorithm"])
                   and x["engine"] == reference)
        speed = r["rate"] / ref["rate"] if ref["rate"] else 0.0
        per_stored = "-" if r["bytes_per_stored"] is None else f"{r['bytes_per_stored']:.0f}"
        lines.append(
            f"| {r['instance']} | {r['algorithm']} | {r['engine']} | {r['status']} | {r['makespan'] or '-'} "
            f"| {r['explored']:,} | {r['stored']:,} | {r['cpu']:.2f} | {r['rate']:,.0f} | {speed:.2f}x "
            f"| {per_stored} | {r['rss_per_explored']:.0f} | {r['peak_mib']:.0f} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--timeout", type=float, default=20.0, help="CPU seconds per run")
    parser.add_argument("--baseline", type=baseline, action="append", default=[], metavar="NAME=DIR",
                        help="a checkout of an earlier commit whose engine runs too, named NAME (repeatable)")
    parser.add_argument("--memory-states", type=int, default=100_000,
                        help="stored states of the second run that measures the store's bytes")
    parser.add_argument("--instances", nargs="+", default=INSTANCES, help="instances to run")
    parser.add_argument("--no-write", action="store_true", help="print the table, leave docs/benchmarks.md")
    args = parser.parse_args()
    engines = engine_names(args)
    load_before = os.getloadavg()[0]
    rows = []
    for spec in args.instances:
        for algorithm in ALGORITHMS:
            for engine in engines:
                rows.append(measure(spec, algorithm, engine, args))
                r = rows[-1]
                print(f"{spec} {algorithm} {engine}: {r['status']} {r['makespan']} {r['explored']:,} states, "
                      f"{r['cpu']:.2f} CPU s, {r['rate']:,.0f} states/s", file=sys.stderr, flush=True)
    text = table(rows, args, (load_before, os.getloadavg()[0]))
    print(text)
    if not args.no_write:
        write_doc(text, START, END)


if __name__ == "__main__":
    main()
