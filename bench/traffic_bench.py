"""Time and states to the proven optimum of every shipped traffic scenario (dfs and astar), and
the median / 90th percentile over random instances of the paper network (appendix D).

    .venv/bin/python bench/traffic_bench.py [--random 100] [--timeout 60] [--random-timeout 10]
        [--only shipped|random] [--no-write]

Writes its table into docs/benchmarks.md between the traffic-bench markers (one core: the
search is single-threaded Python); ``--no-write`` only prints it (a baseline run: put the
baseline's tree first on PYTHONPATH). Timeouts and seconds are CPU seconds of the search
(``find_plan(cpu_time=True)``), so that other jobs on a shared machine change no verdict; the
load average is printed beside the table.
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import re
import statistics
import time
from pathlib import Path

from traffic.plan import find_plan
from traffic.random_instances import random_instances
from traffic.scenario_yaml import load

ROOT = Path(__file__).resolve().parent.parent
DOC = ROOT / "docs" / "benchmarks.md"
START, END = "<!-- traffic-bench:start -->", "<!-- traffic-bench:end -->"


def cpu() -> str:
    try:
        text = Path("/proc/cpuinfo").read_text()
        return re.search(r"model name\s*:\s*(.*)", text).group(1)
    except (OSError, AttributeError):
        return platform.processor() or platform.machine()


def run(scenario, algorithm: str, timeout: float) -> tuple[str, str, int, float]:
    began = time.thread_time()
    plan = find_plan(scenario, algorithm=algorithm, timeout=timeout, cpu_time=True)
    seconds = time.thread_time() - began
    value = "-" if plan.time is None else f"{float(plan.time):.4f}"
    status = "proven" if plan.status == "reached" and plan.proven_optimal else plan.status
    return status, value, plan.stats.states_explored, seconds


def percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))]


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--random", type=int, default=100)
    parser.add_argument("--timeout", type=float, default=60)
    parser.add_argument("--random-timeout", type=float, default=10)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--only", choices=("shipped", "random"), help="run only one of the two tables")
    parser.add_argument("--no-write", action="store_true", help="print the tables, leave docs/benchmarks.md alone")
    args = parser.parse_args()
    lines = [START, "## Traffic: high-level plans (`bench/traffic_bench.py`)", "",
             f"{datetime.date.today()}, {cpu()}, Python {platform.python_version()}, one core, load average"
             f" {os.getloadavg()[0]:.2f} at the start; timeout {args.timeout:g} CPU s per run, seconds are CPU"
             " seconds.", "",
             "| scenario | cars | algorithm | result | optimum | states explored | seconds |",
             "|---|---|---|---|---|---|---|"]
    print(lines[3], flush=True)
    for path in sorted((ROOT / "models" / "traffic").glob("*.yaml")) if args.only != "random" else ():
        scenario = load(path)
        for algorithm in ("dfs", "astar"):
            status, value, states, seconds = run(scenario, algorithm, args.timeout)
            lines.append(f"| {path.stem} | {len(scenario.cars)} | {algorithm} | {status} | {value} | {states} |"
                         f" {seconds:.2f} |")
            print(lines[-1], flush=True)
    base = load(ROOT / "models" / "traffic" / "paper.yaml")
    instances = random_instances(base, args.random, seed=args.seed) if args.only != "shipped" else []
    lines += ["", f"{args.random} random instances of the paper network (seed {args.seed}: each car present"
              " with probability 0.8, start in the first two thirds of its path), timeout"
              f" {args.random_timeout:g} CPU s per instance:", "",
              "| algorithm | proven optimal | proven without a plan | limit | median s | p90 s | max s |"
              " median states | p90 states | max optimum |", "|---|---|---|---|---|---|---|---|---|---|"]
    for algorithm in ("dfs", "astar") if instances else ():
        runs = [run(s, algorithm, args.random_timeout) for s in instances]
        seconds = [r[3] for r in runs]
        states = [r[2] for r in runs]
        proven = [r for r in runs if r[0] == "proven"]
        none = sum(r[0] == "unreachable" for r in runs)
        worst = max((float(r[1]) for r in proven), default=0.0)
        lines.append(f"| {algorithm} | {len(proven)} | {none} | {len(runs) - len(proven) - none} |"
                     f" {statistics.median(seconds):.3f} |"
                     f" {percentile(seconds, 0.9):.3f} | {max(seconds):.2f} | {statistics.median(states):.0f} |"
                     f" {percentile(states, 0.9):.0f} | {worst:.4f} |")
        print(lines[-1], f"(load average {os.getloadavg()[0]:.2f})", flush=True)
    lines.append(END)
    if args.no_write:
        return
    section = "\n".join(lines)
    old = DOC.read_text() if DOC.exists() else "# Benchmarks\n"
    if START in old and END in old:
        new = old[:old.index(START)] + section + old[old.index(END) + len(END):]
    else:
        new = old.rstrip("\n") + "\n\n" + section + "\n"
    DOC.write_text(new)


if __name__ == "__main__":
    main()
