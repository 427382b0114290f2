"""Parameter study (issue 10, point 6): solve rate, seconds per instance and episode length of the
layered solver (plan, refinement, continuous validation: ``traffic.solve.solve``) on random
instances of the running example under several parameter sets.

    python bench/params_study.py --instances 500 --out study.jsonl [--workers 2] [--timeout 10]
    python bench/params_study.py --report study.jsonl [--update docs/traffic.md]

Each line of the output is one (set, instance) result; a run that is killed resumes where it
stopped (lines already written are skipped), and lines are appended whole, so nothing is lost.
Instances are ``traffic.random_instances.random_instances(paper, n, seed)`` with the set's
parameters put into the base scenario (the same starts and speeds for every set). Initial speeds are
drawn in [0, nominal speed] as before, so they do not depend on the set.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from fractions import Fraction
from pathlib import Path

from markers import update_block

from traffic.random_instances import random_instances
from traffic.scenario_yaml import load
from traffic.solve import solve

SETS: dict[str, dict[str, Fraction]] = {
    name: {"time_step": Fraction(dt), "max_speed": Fraction(v), "max_acceleration": Fraction(a),
           "max_deceleration": Fraction(a)}
    for name, dt, v, a in (
        ("dt3", 3, 2, "1/2"),  # the former default: one step moves a car up to 6 = 2 e
        ("dt1-v2", 1, 2, "1/2"),
        ("dt1-v9/4", 1, "9/4", "1/2"),
        ("dt1-v5/2", 1, "5/2", "1/2"),
    )
}
START, END = "<!-- params-study:start -->", "<!-- params-study:end -->"


def instance(set_name: str, index: int, seed: int):
    base = load("models/traffic/paper.yaml")
    base = replace(base, params=replace(base.params, **SETS[set_name]))
    return random_instances(base, index + 1, seed=seed)[index]


def run_one(job: tuple[str, int, int, float]) -> dict:
    set_name, index, seed, timeout = job
    scenario = instance(set_name, index, seed)
    began = time.perf_counter()
    solution = solve(scenario, timeout=timeout)
    seconds = time.perf_counter() - began
    steps = solution.trajectory.steps if solution.status == "solved" else None
    return {"set": set_name, "index": index, "seed": seed, "status": solution.status, "steps": steps,
            "seconds": round(seconds, 4), "plan_seconds": round(solution.plan_seconds, 4)}


def study(args: argparse.Namespace) -> None:
    done = set()
    if args.out.exists():
        for line in args.out.read_text().splitlines():
            row = json.loads(line)
            done.add((row["set"], row["index"], row["seed"]))
    jobs = [(s, i, args.seed, args.timeout) for i in range(args.instances) for s in args.sets
            if (s, i, args.seed) not in done]  # interleaved: a stopped study still compares the sets
    print(f"{len(done)} done, {len(jobs)} to go", file=sys.stderr, flush=True)
    with ProcessPoolExecutor(args.workers) as pool, args.out.open("a") as out:
        for n, row in enumerate(pool.map(run_one, jobs, chunksize=1), 1):
            out.write(json.dumps(row) + "\n")
            out.flush()
            os.fsync(out.fileno())
            if n % 20 == 0:
                print(f"{n}/{len(jobs)}", file=sys.stderr, flush=True)


def percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))]


def report(path: Path) -> str:
    rows = [json.loads(line) for line in path.read_text().splitlines()]
    lines = [
        "| set | time_step | max_speed | acc = dec | instances | solved | infeasible | timeout |"
        " s/instance mean | median | p90 | mean steps (solved) | max steps |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for name, values in SETS.items():
        mine = [r for r in rows if r["set"] == name]
        if not mine:
            continue
        solved = [r for r in mine if r["status"] == "solved"]
        secs = [r["seconds"] for r in mine]
        count = {s: sum(r["status"] == s for r in mine) for s in ("infeasible", "timeout")}
        steps = [r["steps"] for r in solved]
        lines.append(
            f"| {name} | {values['time_step']} | {values['max_speed']} | {values['max_acceleration']} | {len(mine)} |"
            f" {len(solved)} ({len(solved) / len(mine):.1%}) | {count['infeasible']} | {count['timeout']} |"
            f" {statistics.mean(secs):.2f} | {statistics.median(secs):.2f} | {percentile(secs, 0.9):.2f} |"
            f" {statistics.mean(steps) if steps else float('nan'):.1f} | {max(steps, default=0)} |")
    return "\n".join(lines) + "\n"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--instances", type=int, default=500)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--timeout", type=float, default=10.0, help="seconds per instance (plan + refinement)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--sets", nargs="+", default=list(SETS), choices=list(SETS))
    parser.add_argument("--out", type=Path)
    parser.add_argument("--report", type=Path, help="summarise a finished study instead of running one")
    parser.add_argument("--update", type=Path, help="with --report: write the table into this Markdown file")
    args = parser.parse_args()
    if args.report:
        text = (f"Measured {datetime.date.today()} on {platform.platform()}, Python {platform.python_version()}"
                f" (`python bench/params_study.py`, {args.report.name}).\n\n" + report(args.report))
        sys.stdout.write(text)
        if args.update:
            update_block(args.update, START, END, text)
        return 0
    if args.out is None:
        parser.error("--out is required to run a study")
    study(args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
