"""How many instances the layered solver left unsolved were really infeasible (docs/dataset.md).

    python bench/dataset_bench.py DATASET_DIR [--sample 30] [--timeout 300] [--out FILE.json]

Takes the first ``--sample`` unsolved records of a ``learn dataset`` directory (in index order),
rebuilds each initial state from its seed and runs the complete check of ``learn.data.complete`` (no
plan, crossing order free) with the given time limit; prints per status of the layered solver how
many were feasible (sat), infeasible (unsat) or unknown, as JSON.
"""

from __future__ import annotations

import argparse
import json
from collections import Counter

import numpy as np

from learn.data.complete import feasible
from learn.data.dataset_format import atomic_write_json, read_records
from learn.mdp.initial import sample_instance
from learn.mdp.layout import default_layout


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("data")
    parser.add_argument("--sample", type=int, default=30)
    parser.add_argument("--timeout", type=float, default=300.0)
    parser.add_argument("--out")
    args = parser.parse_args()
    layout = default_layout()
    unsolved = sorted((r for r in read_records(args.data) if r["status"] != "solved"), key=lambda r: r["index"])
    rows = []
    for record in unsolved[: args.sample]:
        state, _ = sample_instance(layout, np.random.default_rng(record["seed"]))
        verdict = feasible(state, args.timeout, layout)
        rows.append({"index": record["index"], "seed": record["seed"], "layered": record["status"],
                     "complete": verdict.result, "seconds": round(verdict.seconds, 3)})
        print(json.dumps(rows[-1]), flush=True)
    counts = Counter((r["layered"], r["complete"]) for r in rows)
    report = {"sample": len(rows), "timeout_seconds": args.timeout,
              "by_status": {f"{a} -> {b}": n for (a, b), n in sorted(counts.items())},
              "feasible_missed": sum(r["complete"] == "sat" for r in rows),
              "infeasible": sum(r["complete"] == "unsat" for r in rows),
              "unknown": sum(r["complete"] == "unknown" for r in rows),
              "complete_seconds_median": float(np.median([r["seconds"] for r in rows])) if rows else None,
              "rows": rows}
    print(json.dumps({k: v for k, v in report.items() if k != "rows"}))
    if args.out:
        atomic_write_json(args.out, report)


if __name__ == "__main__":
    main()
