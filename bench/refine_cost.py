"""What safety at every instant costs the refinement (issue 10, point 3).

Per instance (the shipped scenarios and random instances of the running example), with the same
time-optimal plan:

* *continuous*: ``traffic.refine.refine`` (the rules at every instant), validated exactly;
* *step-only*: the former encoding, which checked the rules at the steps only, loaded from git
  (``--baseline``, default the last commit before issue 10) and run on the same plan; its
  trajectories are checked with today's exact validator too (how many break a rule between steps);
* *lower bound*: the fewest steps of any trajectory that respects the rules at the steps (a
  relaxation of "at every instant") with the crossing order free (no plan): the complete check of
  ``learn.data.complete`` asked for horizon N, from the continuous refinement's steps downwards until
  unsatisfiable.

    python bench/refine_cost.py [--random 100] [--seed 0] [--update docs/benchmarks.md]
"""

from __future__ import annotations

import argparse
import datetime
import importlib.util
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from markers import update_block

from learn.data.complete import relaxation
from learn.mdp.initial import InitialState
from learn.mdp.layout import build_layout
from traffic.plan import find_plan
from traffic.random_instances import random_instances
from traffic.refine import refine
from traffic.scenario import Scenario
from traffic.scenario_yaml import load
from traffic.validate import validate

SHIPPED = ("paper", "crossing", "opposite", "merge", "single_lane", "opposite_start", "four_way")
START, END = "<!-- refine-cost:start -->", "<!-- refine-cost:end -->"


def baseline_module(commit: str):
    """``traffic/refine.py`` as it was at ``commit``, imported under another name."""
    source = subprocess.run(["git", "show", f"{commit}:traffic/refine.py"], capture_output=True, text=True,
                            check=True).stdout
    path = Path(tempfile.mkdtemp()) / "refine_steps.py"
    path.write_text(source)
    spec = importlib.util.spec_from_file_location("refine_steps", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules["refine_steps"] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


def lower_bound(base: Scenario, scenario: Scenario, upper: int, timeout: float) -> tuple[int | None, str]:
    """Fewest steps with the rules at the steps and the crossing order free, searched downwards
    from ``upper`` (a known solution); (None, why) when a check runs out of time."""
    layout = build_layout(base)
    ids = [c.id for c in base.cars]
    cars = {c.id: c for c in scenario.cars}
    state = InitialState(np.array([i in cars for i in ids]),
                         np.array([float(cars[i].start) if i in cars else 0.0 for i in ids]),
                         np.array([float(cars[i].speed or 0) if i in cars else 0.0 for i in ids]))
    best = upper
    while best > 1:
        verdict = relaxation(state, timeout, layout, horizon=best - 1)
        if verdict.result == "unknown":
            return None, f"unknown at {best - 1}"
        if verdict.result == "unsat":
            return best, "proved"
        best -= 1
    return best, "proved"


def run(base: Scenario, scenario: Scenario, steps_module, timeout: float) -> dict:
    plan = find_plan(scenario, timeout=timeout)
    row = {"name": scenario.name, "plan": plan.status}
    if plan.status != "reached":
        return row
    began = time.perf_counter()
    new = refine(scenario, plan, timeout=timeout)
    row |= {"continuous": new.status, "continuous_steps": new.trajectory and new.trajectory.steps,
            "continuous_s": time.perf_counter() - began,
            "continuous_valid": new.trajectory is not None and not validate(scenario, new.trajectory)}
    began = time.perf_counter()
    old = steps_module.refine(scenario, plan, timeout=timeout)
    row |= {"steps": old.status, "steps_steps": old.trajectory and old.trajectory.steps,
            "steps_s": time.perf_counter() - began,
            "steps_violations": None if old.trajectory is None else len(validate(scenario, old.trajectory))}
    if new.trajectory is not None:
        row["bound"], row["bound_how"] = lower_bound(base, scenario, new.trajectory.steps, timeout)
    return row


def outcomes(rows: list[dict], key: str) -> str:
    return " / ".join(str(sum(r[key] == s for r in rows)) for s in ("solved", "infeasible", "timeout"))


def markdown(shipped: list[dict], randoms: list[dict], args: argparse.Namespace) -> str:
    lines = [
        "## The cost of safety at every instant (`bench/refine_cost.py`, issue 10)",
        "",
        f"Measured {datetime.date.today()} on {platform.platform()}, Python {platform.python_version()}, one"
        f" process, limit {args.timeout:g} s per plan / refinement / check (`python bench/refine_cost.py --random"
        f" {args.random} --seed {args.seed}`). Same optimal plan for both encodings; *step-only* = the encoding"
        f" of commit {args.baseline} (rules checked at the steps only), its trajectories checked with the exact"
        " continuous validator (*breaks a rule between steps*); *lower bound* = fewest steps with the rules at"
        " the steps and the crossing order free (learn.data.complete, no plan).",
        "",
        "| scenario | continuous steps | step-only steps | step-only breaks a rule between steps | lower bound |",
        "|---|---:|---:|---|---:|",
    ]
    for r in shipped:
        lines.append(f"| {r['name']} | {r.get('continuous_steps') or r.get('continuous')} |"
                     f" {r.get('steps_steps') or r.get('steps')} | {bool(r.get('steps_violations'))} |"
                     f" {r.get('bound', '')} |")
    planned = [r for r in randoms if r["plan"] == "reached"]
    both = [r for r in planned if r.get("continuous_steps") and r.get("steps_steps")]
    bounded = [r for r in planned if r.get("bound") and r.get("continuous_steps")]
    unsafe = [r for r in planned if r.get("steps_violations")]
    lines += [
        "",
        f"{len(randoms)} random instances (seed {args.seed}):",
        "",
        "| | value |",
        "|---|---:|",
        f"| plans found | {len(planned)} |",
        f"| continuous: solved / infeasible / timeout | {outcomes(planned, 'continuous')} |",
        f"| continuous solved and valid | {sum(r['continuous_valid'] for r in planned)} |",
        f"| step-only: solved / infeasible / timeout | {outcomes(planned, 'steps')} |",
        f"| step-only trajectories that break a rule between steps | {len(unsafe)} of"
        f" {sum(r['steps'] == 'solved' for r in planned)} |",
    ]
    if both:
        extra = [r["continuous_steps"] - r["steps_steps"] for r in both]
        lines += [
            f"| solved by both: mean extra steps of the continuous encoding | {statistics.mean(extra):.2f}"
            f" (max {max(extra)}, {sum(x > 0 for x in extra)} of {len(both)} longer) |",
        ]
    if bounded:
        gaps = [r["continuous_steps"] - r["bound"] for r in bounded]
        lines += [
            f"| continuous steps above the order-free lower bound: mean / max | {statistics.mean(gaps):.2f} /"
            f" {max(gaps)} ({sum(g == 0 for g in gaps)} of {len(bounded)} at the bound) |",
        ]
    return "\n".join(lines) + "\n"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--random", type=int, default=100)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--timeout", type=float, default=30.0)
    parser.add_argument("--baseline", default="1e8a8e0", help="git commit of the step-only encoding")
    parser.add_argument("--update", type=Path)
    args = parser.parse_args()
    steps_module = baseline_module(args.baseline)
    paper = load("models/traffic/paper.yaml")
    shipped = []
    for name in SHIPPED:
        scenario = load(f"models/traffic/{name}.yaml")
        shipped.append(run(scenario, scenario, steps_module, args.timeout))
        print(shipped[-1], file=sys.stderr, flush=True)
    randoms = []
    for instance in random_instances(paper, args.random, seed=args.seed):
        randoms.append(run(paper, instance, steps_module, args.timeout))
        print(len(randoms), randoms[-1], file=sys.stderr, flush=True)
    text = markdown(shipped, randoms, args)
    sys.stdout.write(text)
    if args.update:
        update_block(args.update, START, END, text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
