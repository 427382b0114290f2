"""Refinement benchmark (issue 4): the z3 refinement of section 5 on every shipped scenario and on
random instances of the running example (``traffic.random_instances``, appendix D's distribution).

Per instance: the time-optimal plan (``traffic.plan.find_plan``, dfs, with a time limit), then
``traffic.refine.refine`` (timed: Python encoding and z3 separately), then the independent
validator. Everything runs in this one process, one instance after the other.

    python bench/refine_bench.py [--random 100] [--seed 0] [--plan-timeout 60] [--update docs/benchmarks.md]

With ``--update`` the Markdown goes between ``<!-- refine-bench:start -->`` and
``<!-- refine-bench:end -->`` of that file (appended with its markers when missing).
"""

from __future__ import annotations

import argparse
import datetime
import platform
import statistics
import sys
import time
from fractions import Fraction
from pathlib import Path

from markers import update_block

from traffic.plan import find_plan
from traffic.random_instances import random_instances
from traffic.refine import refine
from traffic.scenario import Scenario
from traffic.scenario_yaml import load
from traffic.trajectory import Trajectory
from traffic.validate import validate

SHIPPED = ("paper", "crossing", "opposite", "merge", "single_lane", "no_passing", "opposite_start", "four_way", "grid")
START, END = "<!-- refine-bench:start -->", "<!-- refine-bench:end -->"


def run(scenario: Scenario, plan_timeout: float, refine_timeout: float) -> dict:
    began = time.perf_counter()
    plan = find_plan(scenario, timeout=plan_timeout)
    row = {"name": scenario.name, "cars": len(scenario.cars), "plan_s": time.perf_counter() - began,
           "plan": plan.status}
    if plan.status != "reached":
        return row
    began = time.perf_counter()
    result = refine(scenario, plan, timeout=refine_timeout)
    row |= {"refine_s": time.perf_counter() - began, "encode_s": result.encode_seconds, "z3_s": result.solve_seconds,
            "status": result.status, "bound": result.lower_bound, "checks": len(result.attempts),
            "tolerance": result.tolerance, "steps": None if result.trajectory is None else result.trajectory.steps}
    if result.trajectory is not None:
        row["valid"] = not validate(scenario, result.trajectory)
    if result.status == "infeasible":
        row["why"] = why_infeasible(scenario)
    return row


def why_infeasible(scenario: Scenario) -> str:
    """``start``: the initial state breaks a rule; ``first step``: the first step, driven at the
    initial speeds (no choice), breaks one whatever the cars do next; else ``plan order``."""
    dt, dec = scenario.params.time_step, scenario.params.max_deceleration
    speed = {c.id: c.speed or Fraction(0) for c in scenario.cars}
    at_start = Trajectory(0, dt, {c.id: (c.start,) for c in scenario.cars}, {c: (v,) for c, v in speed.items()})
    if any(v.rule != "goal" for v in validate(scenario, at_start)):
        return "start"
    moved = Trajectory(1, dt, {c.id: (c.start, c.start + dt * speed[c.id]) for c in scenario.cars},
                       {c: (v, max(Fraction(0), v - dec * dt)) for c, v in speed.items()})
    if any(v.rule not in ("goal", "acceleration") and v.step == 1 for v in validate(scenario, moved)):
        return "first step"
    return "plan order"


def percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))]


def cpu() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def markdown(shipped: list[dict], randoms: list[dict], args: argparse.Namespace) -> str:
    def f(x, digits=3):
        return "" if x is None else f"{x:.{digits}f}"

    lines = [
        "## Refinement (`bench/refine_bench.py`, issue 4)",
        "",
        "Per instance: the time-optimal plan (dfs), then `traffic.refine.refine` timed as a whole (*refine s*:",
        "building the tasks, the SMT-LIB text and the solver, every z3 check, reading the model), with the",
        "Python encoding (*encode s*: constraints as text and z3's parsing of it) and the z3 checks (*z3 s*)",
        "separately; *z3 checks* counts the horizons tried (docs/traffic.md, \"Refinement\"); *valid*: the",
        "independent validator accepts the trajectory. An instance is *infeasible* for the refinement when",
        "no trajectory follows the optimal plan within 85 steps; the benchmark says why when it can see it:",
        "*start* (the initial state already breaks a rule; the random generator now rejects such starts),",
        "*first step* (the first step is driven at the initial speeds, as in the MDP, and breaks a rule",
        "whatever follows), else *plan order*. Plans that hit the plan time limit are not refined.",
        "",
        f"Measured {datetime.date.today()} on {platform.platform()}, CPU: {cpu()}, Python"
        f" {platform.python_version()}, one process (`python bench/refine_bench.py --random {args.random}"
        f" --seed {args.seed}`); plan time limit {args.plan_timeout:g} s, refinement limit {args.refine_timeout:g} s.",
        "",
        "| scenario | cars | plan | plan s | refinement | steps | lower bound | z3 checks | tolerance | encode s |"
        " z3 s | refine s | valid |",
        "|---|---:|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---|",
    ]
    for r in shipped:
        lines.append(
            f"| {r['name']} | {r['cars']} | {r['plan']} | {f(r['plan_s'], 2)} | {r.get('status', '-')} |"
            f" {r.get('steps') or ''} | {r.get('bound', '')} | {r.get('checks', '')} | {r.get('tolerance', '')} |"
            f" {f(r.get('encode_s'))} | {f(r.get('z3_s'))} | {f(r.get('refine_s'))} | {r.get('valid', '')} |"
        )
    planned = [r for r in randoms if r["plan"] == "reached"]
    times = [r["refine_s"] for r in planned]
    counts = {s: sum(r.get("status") == s for r in planned) for s in ("solved", "infeasible", "timeout")}
    valid = sum(r.get("valid", False) for r in planned)
    lines += [
        "",
        f"{len(randoms)} random instances of the running example (seed {args.seed}, each car present with"
        " probability 0.8, start in the first two thirds of its path, initial speed in [0, nominal]):",
        "",
        "| | value |",
        "|---|---:|",
        f"| plans found (plan limit hit) | {len(planned)} ({sum(r['plan'] == 'limit' for r in randoms)}) |",
        f"| refinement solved and validated | {valid} ({valid / len(randoms):.0%} of all instances) |",
        f"| refinement infeasible / timeout | {counts['infeasible']} / {counts['timeout']} |",
    ]
    causes = [r["why"] for r in planned if "why" in r]
    lines += [f"| infeasible because: {cause} | {causes.count(cause)} |"
              for cause in ("start", "first step", "plan order") if cause in causes]
    if times:
        lines += [
            f"| refinement seconds, median | {statistics.median(times):.3f} |",
            f"| refinement seconds, 90th percentile | {percentile(times, 0.9):.3f} |",
            f"| refinement seconds, max | {max(times):.3f} |",
            f"| share of z3 in refinement time | {sum(r['z3_s'] for r in planned) / sum(times):.0%} |",
            f"| plan seconds, median / 90th percentile | {statistics.median(r['plan_s'] for r in randoms):.2f} /"
            f" {percentile([r['plan_s'] for r in randoms], 0.9):.2f} |",
        ]
    return "\n".join(lines) + "\n"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--random", type=int, default=100)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--plan-timeout", type=float, default=60.0)
    parser.add_argument("--refine-timeout", type=float, default=60.0)
    parser.add_argument("--update", type=Path, help="write the results into this Markdown file")
    args = parser.parse_args()
    shipped = []
    for name in SHIPPED:
        shipped.append(run(load(f"models/traffic/{name}.yaml"), args.plan_timeout, args.refine_timeout))
        print(shipped[-1], file=sys.stderr)
    randoms = []
    for instance in random_instances(load("models/traffic/paper.yaml"), args.random, seed=args.seed):
        randoms.append(run(instance, args.plan_timeout, args.refine_timeout))
        print(len(randoms), randoms[-1], file=sys.stderr)
    text = markdown(shipped, randoms, args)
    sys.stdout.write(text)
    if args.update:
        update_block(args.update, START, END, text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
