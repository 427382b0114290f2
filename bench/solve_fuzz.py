"""Random small scenarios through the whole pipeline, ``traffic solve`` (plan, refinement, validator),
with every negative answer cross-checked (issue 23, "trust first"; docs/traffic.md, "Refinement").

A negative answer is exit 1, a proof. Two kinds are checked by what does not share their blind spot:

* *infeasible with a plan*: the plan checker accepted the plan, but its refinement has no trajectory.
  Listed: each such case has so far been a bug of the refinement (tests/regression/solve_*.yaml);
* *no plan* (the automaton has none, and ``traffic solve``'s own refinement with the crossing order
  left free found no trajectory in its time): the same refinement (``traffic.refine.free_order``, no
  automaton involved) looks again, with this script's own limit, for a trajectory within the episode
  limit; one that the validator accepts would prove the answer wrong.

    .venv/bin/python bench/solve_fuzz.py [--count 200] [--seed 5] [--timeout 20] [--free-timeout 30]

Writes its table into docs/benchmarks.md between the solve-fuzz markers; exits 1 when a negative
answer is contradicted, a solution is invalid, or a plan has no refinement.
"""

from __future__ import annotations

import argparse
import datetime
import platform
import sys
import time
from collections import Counter
from pathlib import Path

from markers import update_block
from traffic_bench import cpu

from traffic.geometry import GeometryError
from traffic.random_networks import random_scenarios
from traffic.refine.free_order import free_order_trajectory
from traffic.solve import solve
from traffic.validate import validate

DOC = Path(__file__).resolve().parent.parent / "docs" / "benchmarks.md"
START, END = "<!-- solve-fuzz:start -->", "<!-- solve-fuzz:end -->"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=200)
    parser.add_argument("--seed", type=int, default=5)
    parser.add_argument("--timeout", type=float, default=20, help="CPU seconds per solve")
    parser.add_argument("--free-timeout", type=float, default=30, help="seconds of z3 per free-order check")
    args = parser.parse_args()
    tally: Counter[str] = Counter()
    bad: list[str] = []
    began = time.process_time()
    for scenario in random_scenarios(args.count, args.seed):
        try:
            solution = solve(scenario, timeout=args.timeout, cpu_time=True)
        except GeometryError:
            tally["unsupported (exit 2)"] += 1
            continue
        if solution.status == "infeasible" and solution.plan.cars:
            tally["infeasible with a plan"] += 1
            bad.append(f"{scenario.name}: plan {solution.plan.time}, no refinement")
        elif solution.status == "infeasible":
            tally["no plan"] += 1
            found = free_order_trajectory(scenario, scenario.params.episode_steps, args.free_timeout)
            if found is not None and not validate(scenario, found):
                bad.append(f"{scenario.name}: no plan, but a valid free-order trajectory of {found.steps} steps")
            tally["no plan, free order: none found" if found is None else "no plan, free order: found"] += 1
        else:
            tally[solution.status] += 1
            if solution.status == "invalid":
                bad.append(f"{scenario.name}: invalid: {solution.problems[0]}")
    total = time.process_time() - began
    keys = ["solved", "timeout", "no plan", "no plan, free order: none found", "no plan, free order: found",
            "infeasible with a plan", "invalid", "unsupported (exit 2)"]
    lines = ["## Random small scenarios through `traffic solve` (`bench/solve_fuzz.py`, issue 23)", "",
             f"{datetime.date.today()}, {cpu()}, Python {platform.python_version()}, one core; {args.count} scenarios"
             f" of `traffic/random_networks.py` (seed {args.seed}), {args.timeout:g} CPU s per solve,"
             f" {args.free_timeout:g} s of z3 per free-order check, {total:.0f} CPU s in all.", "",
             "| " + " | ".join(keys) + " |", "|" + "---|" * len(keys),
             "| " + " | ".join(str(tally[k]) for k in keys) + " |", ""]
    print("\n".join(lines), *bad, sep="\n")
    update_block(DOC, START, END, "\n".join(lines))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
