"""The anytime behaviour of `swa check --optimal` on a job shop: when each better schedule appears.

    python bench/anytime_jobshop.py FILE.txt [--algorithm dfs|astar] [--seconds S] [--bounds]

Reads FILE in the standard text format (`swa.jobshop.read_jobshop`), builds its model (without the
declared load bounds unless --bounds, as `swa jobshop --no-bounds`), and runs `swa.check` with
``timeout=S`` measured in CPU seconds of this process (`time.process_time`), so a loaded machine
slows the run without shortening it. Every time the incumbent falls (a dive, or the local search of
`swa.improve`), one line: the CPU second and the new makespan. Then one JSON line: status, the
best time, whether it is proven, states explored, CPU seconds (docs/benchmarks.md).
"""

from __future__ import annotations

import argparse
import json
import time

from swa.check import check
from swa.jobshop import jobshop_model, read_jobshop
from swa.search import Incumbent


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("instance")
    parser.add_argument("--algorithm", choices=("dfs", "astar"), default="dfs")
    parser.add_argument("--seconds", type=float, default=60.0, help="CPU seconds (default 60)")
    parser.add_argument("--bounds", action="store_true", help="with the declared load bounds")
    args = parser.parse_args()
    start = time.process_time()
    name, jobs = read_jobshop(args.instance)
    model = jobshop_model(jobs, name=name, bounds=args.bounds)
    plain, best = object.__setattr__, [float("inf")]

    def noted(incumbent: Incumbent, key: str, value) -> None:  # every fall of the best time so far
        if key == "time" and value < best[0]:
            best[0] = value
            print(f"{time.process_time() - start:9.2f} CPU s  {value}", flush=True)
        plain(incumbent, key, value)

    Incumbent.__setattr__ = noted
    result = check(model, optimal=True, algorithm=args.algorithm, timeout=args.seconds, clock=time.process_time)
    print(json.dumps({"instance": name, "algorithm": args.algorithm, "status": result.status,
                      "time": None if result.time is None else str(result.time), "optimal": result.optimal,
                      "explored": result.stats.states_explored, "cpu_seconds": round(time.process_time() - start, 2)}))


if __name__ == "__main__":
    main()
