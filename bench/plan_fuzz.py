"""Issue 23: on 1,000 random small scenarios (traffic/random_networks.py) every plan of DFS and of A*
passes the plan checker (motions included) and both prove the same optimum; tests/test_traffic_fuzz.py
runs the same check on 200.

    .venv/bin/python bench/plan_fuzz.py [--count 1000] [--seed 0] [--timeout 10] [--queues counting]

``--queues`` (default ``counting``): the construction searched, as ``traffic plan --queues``
(docs/traffic.md, "Tight queues"): ``tight-only``, the one whose lanes count only the cars that
stand; ``tight``, both (``traffic plan``'s default). Writes its table into docs/benchmarks.md between
the plan-fuzz markers (plan-fuzz-tight for ``tight-only``, plan-fuzz-both for ``tight``); exits 1
when any plan is rejected or the two searches disagree (the scenarios are listed)."""

from __future__ import annotations

import argparse
import datetime
import platform
import statistics
import sys
import time
from pathlib import Path

from markers import update_block
from traffic_bench import cpu

from traffic.geometry import GeometryError
from traffic.plan import QUEUES, find_plan
from traffic.random_networks import random_scenarios
from traffic.realize import RealizeError
from traffic.solve import plan_problems

ROOT = Path(__file__).resolve().parent.parent
DOC = ROOT / "docs" / "benchmarks.md"
START, END = "<!-- plan-fuzz:start -->", "<!-- plan-fuzz:end -->"
ALGORITHMS = ("dfs", "astar")


def outcome(scenario, algorithm: str, timeout: float, queues: str) -> tuple[str, str | None, list[str], float]:
    """(status, optimum, plan checker's problems, seconds) of one plan search."""
    began = time.perf_counter()
    try:
        plan = find_plan(scenario, algorithm=algorithm, timeout=timeout, queues=queues)
    except RealizeError as exc:
        return "undrivable", None, [str(exc)], time.perf_counter() - began
    seconds = time.perf_counter() - began
    problems = plan_problems(scenario, plan) if plan.cars else []
    return plan.status, None if plan.time is None else str(plan.time), problems, seconds


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--count", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--timeout", type=float, default=10)
    parser.add_argument("--queues", choices=QUEUES, default="counting",
                        help="the construction: counting, tight-only, or tight (both, the second below the first)")
    args = parser.parse_args()
    tally = {"reached": 0, "unreachable": 0, "limit": 0, "unsupported": 0}
    rejected: dict[str, int] = dict.fromkeys(ALGORITHMS, 0)
    seconds: dict[str, list[float]] = {a: [] for a in ALGORITHMS}
    bad: list[str] = []
    began = time.perf_counter()
    for scenario in random_scenarios(args.count, args.seed):
        try:
            runs = {a: outcome(scenario, a, args.timeout, args.queues) for a in ALGORITHMS}
        except GeometryError:
            tally["unsupported"] += 1
            continue
        for algorithm, (_, _, problems, spent) in runs.items():
            seconds[algorithm].append(spent)
            if problems:
                rejected[algorithm] += 1
                bad.append(f"{scenario.name} {algorithm}: {problems[0]}")
        answers = {(status, optimum) for status, optimum, _, _ in runs.values()}
        if len(answers) > 1:
            bad.append(f"{scenario.name}: dfs and astar disagree: {sorted(map(str, answers))}")
        tally["limit" if any(r[0] == "limit" for r in runs.values()) else runs["dfs"][0]] += 1
    total = time.perf_counter() - began
    title = "issue 23" if args.queues == "counting" else f"`--queues {args.queues}`"
    lines = [f"## Random small scenarios: every plan can be driven (`bench/plan_fuzz.py`, {title})", "",
             f"{datetime.date.today()}, {cpu()}, Python {platform.python_version()}, one core; {args.count}"
             f" scenarios of `traffic/random_networks.py` (seed {args.seed}: 3 to 5 nodes, 2 or 3 paths, 2 to 4"
             f" cars), timeout {args.timeout:g} s per search, {total:.0f} s in all.", "",
             "| reached | unreachable | limit | unsupported (exit 2) | rejected by the plan checker (dfs / astar)"
             " | dfs and astar disagree | median s (dfs / astar) | max s (dfs / astar) |",
             "|---|---|---|---|---|---|---|---|",
             f"| {tally['reached']} | {tally['unreachable']} | {tally['limit']} | {tally['unsupported']} |"
             f" {rejected['dfs']} / {rejected['astar']} | {sum(': dfs and astar' in b for b in bad)} |"
             f" {statistics.median(seconds['dfs']):.4f} / {statistics.median(seconds['astar']):.4f} |"
             f" {max(seconds['dfs']):.2f} / {max(seconds['astar']):.2f} |", ""]
    print("\n".join(lines), *bad, sep="\n")
    tag = {"counting": "fuzz", "tight-only": "fuzz-tight", "tight": "fuzz-both"}[args.queues]
    marks = (START.replace("fuzz", tag), END.replace("fuzz", tag))
    update_block(DOC, *marks, "\n".join(lines))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
