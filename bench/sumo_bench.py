"""SUMO replay benchmark (issue 23): random instances on a shipped SUMO network, solved and driven in SUMO.

The network's routes file is imported (``traffic.sumo_import``), random instances of that scenario
are drawn (``traffic.random_instances``: random starts and initial speeds on the same routes), each
is solved (``traffic.solve``: plan, refinement, validator) and its solution replayed in SUMO
(``traffic.sumo_replay``). Prints one line per instance and a summary; exit 1 when SUMO reports an
incident on a solved instance or an instance is not solved.

    python bench/sumo_bench.py [--net grid3x2] [--count 20] [--seed 0]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from traffic.random_instances import random_instances
from traffic.scenario_yaml import parse
from traffic.solve import solve, to_json
from traffic.sumo_import import import_sumo
from traffic.sumo_replay import replay

MODELS = Path(__file__).resolve().parent.parent / "models" / "traffic" / "sumo"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--net", default="grid3x2", help="a network of models/traffic/sumo/")
    parser.add_argument("--count", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    net = MODELS / f"{args.net}.net.xml"
    base = parse(import_sumo(net, MODELS / f"{args.net}.rou.xml"), str(net))
    bad = 0
    for scenario in random_instances(base, args.count, seed=args.seed):
        began = time.perf_counter()
        solution = solve(scenario, timeout=60)
        if solution.status != "solved":
            print(f"{scenario.name}: {len(scenario.cars)} cars: {solution.status}")
            bad += 1
            continue
        result = replay(to_json(solution), net)
        bad += not (result.clean and result.faithful)
        print(f"{scenario.name}: {len(scenario.cars)} cars, {result.steps} steps: {result.collisions} collisions,"
              f" {result.emergency_brakes} emergency brakes, {result.teleports} teleports, position error"
              f" {result.max_position_error:.1g} ({time.perf_counter() - began:.2f} s)")
    print(f"{args.count - bad} of {args.count} instances solved and replayed without incident")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
