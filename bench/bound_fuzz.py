"""The many-car bound (traffic/shared_bound.py) changes no answer: on random small scenarios
(traffic/random_networks.py) and random instances of the shipped ones, every search that proves an
answer proves the same one, dfs and astar, with the bound and without it (the gridlock test alone, as
before it); tests/test_shared_bound.py runs the same check on 30.

    .venv/bin/python bench/bound_fuzz.py [--count 1000] [--seed 0] [--instances 20] [--timeout 10] [--tight]

Writes its table into docs/benchmarks.md between the bound-fuzz markers; exits 1 when any two proven
answers differ (the scenarios are listed). Timeouts are CPU seconds of the search.
"""

from __future__ import annotations

import argparse
import datetime
import platform
import sys
import time
from pathlib import Path

from markers import update_block
from traffic_bench import cpu

import swa
from swa.semantics import Semantics
from traffic.compile import compile_scenario
from traffic.deadlock import Gridlock
from traffic.geometry import GeometryError, analyse
from traffic.network import subdivide
from traffic.random_instances import random_instances
from traffic.random_networks import random_scenarios
from traffic.scenario_yaml import load
from traffic.shared_bound import SharedBound, combined

ROOT = Path(__file__).resolve().parent.parent
DOC = ROOT / "docs" / "benchmarks.md"
START, END = "<!-- bound-fuzz:start -->", "<!-- bound-fuzz:end -->"
SHIPPED = ("paper", "merge", "four_way", "opposite_start", "single_lane", "queue", "crossing", "column")


def search(scenario, algorithm: str, shared: bool, timeout: float, tight: bool) -> tuple[str, object, int]:
    """(status, time, states explored) of one optimal search, with the many-car bound or without it."""
    network = subdivide(scenario)
    geometry = analyse(scenario, network, tight)
    model = compile_scenario(scenario, network, geometry)
    sem = Semantics(model)
    bound = Gridlock(geometry, sem).bound
    if shared:
        bound = combined(bound, SharedBound(geometry, sem).bound)
    result = swa.check(model, optimal=True, algorithm=algorithm, timeout=timeout, bound=bound, clock=time.thread_time)
    return result.status, result.time, result.stats.states_explored


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--count", type=int, default=1000, help="random small scenarios")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--instances", type=int, default=20, help="random instances of each shipped scenario")
    parser.add_argument("--timeout", type=float, default=10)
    parser.add_argument("--tight", action="store_true")
    args = parser.parse_args()
    scenarios = list(random_scenarios(args.count, args.seed))
    for name in SHIPPED:
        scenarios += random_instances(load(ROOT / "models" / "traffic" / f"{name}.yaml"), args.instances, args.seed)
    compared = unsupported = limits = 0
    explored = {False: 0, True: 0}
    bad: list[str] = []
    began = time.thread_time()
    for scenario in scenarios:
        try:
            runs = {(a, s): search(scenario, a, s, args.timeout, args.tight) for a in ("dfs", "astar")
                    for s in (False, True)}
        except GeometryError:
            unsupported += 1
            continue
        proven = {(status, t) for status, t, _ in runs.values() if status != "limit"}
        limits += any(status == "limit" for status, _, _ in runs.values())
        if len(proven) > 1:
            bad.append(f"{scenario.name}: {sorted(map(str, proven))}")
        if all(status != "limit" for status, _, _ in runs.values()):
            compared += 1
            for shared in (False, True):
                explored[shared] += runs["dfs", shared][2] + runs["astar", shared][2]
    lines = [f"## The many-car bound changes no answer (`bench/bound_fuzz.py`{', `--tight`' if args.tight else ''})",
             "", f"{datetime.date.today()}, {cpu()}, Python {platform.python_version()}, one core; {args.count}"
             f" scenarios of `traffic/random_networks.py` and {args.instances} random instances of each of"
             f" {', '.join(SHIPPED)} (seed {args.seed}), dfs and astar, each with the bound and without it"
             f" (the gridlock test alone), timeout {args.timeout:g} CPU s per search,"
             f" {time.thread_time() - began:.0f} CPU s in all.", "",
             "| scenarios | unsupported (exit 2) | all four proven | some search at its limit | proven answers that"
             " differ | states explored by the four searches without / with the bound |", "|---|---|---|---|---|---|",
             f"| {len(scenarios)} | {unsupported} | {compared} | {limits} | {len(bad)} |"
             f" {explored[False]:,} / {explored[True]:,} |", ""]
    print("\n".join(lines), *bad, sep="\n")
    update_block(DOC, START, END, "\n".join(lines))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
