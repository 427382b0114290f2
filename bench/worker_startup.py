"""Start-up cost of a `learn dataset` worker (docs/benchmarks.md, "Solver dataset": worker start-up).

    python bench/worker_startup.py [--tasks N]

Imports what `learn dataset` imports first (its command module, torch excepted), then runs N trivial tasks one
at a time through ``learn.data.workers.run_local`` (a fresh process per task, forked from the fork
server) and prints, per task, the seconds from asking for the process to the task's first line;
the first includes starting the fork server. Then one JSON line: median and maximum of the rest.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import learn.cli.dataset  # noqa: F401  (what the caller of `learn dataset` has loaded: the fork server's preload)
from learn.data.workers import run_local


def stamp(index: int, seed: int) -> dict:
    """A task that only says when it started."""
    return {"record": {"index": index, "seed": seed, "started": time.time()}, "arrays": None}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", type=int, default=6)
    args = parser.parse_args()
    waits = []
    for i in range(args.tasks):
        asked = time.time()
        for message in run_local([(i, 0)], 1, 60.0, stamp):
            waits.append(message["record"]["started"] - asked)
        print(f"task {i}: {waits[-1]:.3f} s to start", flush=True)
    rest = waits[1:] or waits
    print(json.dumps({"first_s": round(waits[0], 3), "median_s": round(statistics.median(rest), 3),
                      "max_s": round(max(rest), 3), "tasks": len(waits)}))


if __name__ == "__main__":
    main()
