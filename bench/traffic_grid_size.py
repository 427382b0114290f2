"""How large a network `traffic solve --timeout` handles (issue 23, "Bigger networks"; docs/traffic.md,
"Size limits").

A 4 x 4 grid of two-way one-lane streets is made with SUMO's ``netgenerate`` (30 m streets, no
internal junction lanes), random routes for N cars are written by ``bench/sumo_grid_routes.py``
(two cars per route), the network is imported (``traffic import``) and solved anytime within the
time limit (``traffic.solve.solve(anytime=True, cpu_time=True)``: CPU seconds; the plan search gets half of it,
the best plan at its limit is refined (``traffic.refine.refine_anytime``) and validated), and a
validated solution is driven in SUMO. One line per N.

    python bench/traffic_grid_size.py [--cars 4 8 12 16 20 24] [--timeout 60] [--seed 1] [--queues tight]
                                      [--episode-steps 150]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import sumo
from sumo_grid_routes import routes_xml

from traffic.plan import QUEUES
from traffic.scenario_yaml import parse
from traffic.solve import solve, to_json
from traffic.sumo_import import import_sumo
from traffic.sumo_replay import replay


def grid_net(folder: Path) -> Path:
    net = folder / "grid4x4.net.xml"
    subprocess.run([str(Path(sumo.SUMO_HOME) / "bin" / "netgenerate"), "--grid", "--grid.number", "4",
                    "--grid.length", "30", "--default.lanenumber", "1", "--no-internal-links", "--no-turnarounds",
                    "-o", str(net)], check=True, capture_output=True)
    return net


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cars", type=int, nargs="+", default=[4, 8, 12, 16, 20, 24])
    parser.add_argument("--timeout", type=float, default=60.0)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--queues", choices=QUEUES, default="tight", help="as traffic solve --queues")
    parser.add_argument("--episode-steps", type=int, default=150,
                        help="the scenario's episode limit (the paper's 85 steps are for its network: routes here are"
                             " up to 180 m)")
    args = parser.parse_args()
    print("| cars | status | plan | proven | states explored | plan s | refine s | steps | SUMO incidents | CPU s |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as work:
        net = grid_net(Path(work))
        for cars in args.cars:
            routes = Path(work) / f"r{cars}.rou.xml"
            routes.write_text(routes_xml(4, 4, cars, args.seed))
            scenario = parse(import_sumo(net, routes, {"episode_steps": str(args.episode_steps)}), str(routes))
            began = time.process_time()
            solution = solve(scenario, timeout=args.timeout, anytime=True, cpu_time=True, queues=args.queues)
            cpu = time.process_time() - began
            doc = to_json(solution)
            incidents = "-"
            if solution.validated:
                result = replay(doc, net)
                incidents = str(result.collisions + result.emergency_brakes + result.teleports)
            stats = doc["stats"]
            print(f"| {cars} | {solution.status} | {doc['plan_time']} | {doc['plan_proven_optimal']} |"
                  f" {solution.plan.stats.states_explored} | {stats['plan_seconds']:.1f} |"
                  f" {stats['refine_seconds'] or 0:.1f} | {doc['steps']} | {incidents} | {cpu:.1f} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
