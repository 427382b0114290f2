"""CPU seconds of whole commands as processes (issue 22's start-up targets), trees run alternately.

    .venv/bin/python bench/process_bench.py [--runs 9] [--before DIR] [COMMAND ...]

Each run starts a fresh interpreter of this virtual environment in the tree's folder with the tree
first on ``PYTHONPATH`` (``--before DIR``: a baseline tree, e.g. ``git archive`` of an earlier commit
with its compiled extensions copied in; without it only this tree runs), bytecode cached
(``PYTHONDONTWRITEBYTECODE`` unset), output captured (not a terminal). A command is ``swa ...`` or
``traffic ...`` (default: ``traffic plan models/traffic/paper.yaml`` and ``swa check
models/jobshop/ft3.swa``). Prints per command and tree the median and the least user + system CPU
seconds and the median wall-clock seconds, and the load average over the runs: on a shared machine
compare only trees measured in one run.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DEFAULT = ("traffic plan models/traffic/paper.yaml", "swa check models/jobshop/ft3.swa")
ENTRY = {"swa": "swa.cli", "traffic": "traffic.cli"}


def run_once(tree: Path, words: list[str]) -> tuple[float, float, int]:
    """(CPU seconds, wall-clock seconds, exit code) of one process of ``words`` in ``tree``."""
    env = {**os.environ, "PYTHONPATH": str(tree)}
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    code = f"import sys; from {ENTRY[words[0]]} import main; sys.exit(main())"
    before, began = resource.getrusage(resource.RUSAGE_CHILDREN), time.perf_counter()
    done = subprocess.run([sys.executable, "-c", code, *words[1:]], cwd=tree, env=env, capture_output=True)
    wall, after = time.perf_counter() - began, resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime
    return cpu, wall, done.returncode


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("commands", nargs="*", default=list(DEFAULT), help="commands, each one argument")
    parser.add_argument("--runs", type=int, default=9)
    parser.add_argument("--before", type=Path, help="a baseline tree, run alternately with this one")
    args = parser.parse_args()
    trees = {"before": args.before.resolve(), "after": ROOT} if args.before else {"this tree": ROOT}
    results: dict[tuple[str, str], list[tuple[float, float, int]]] = {}
    loads = []
    for i in range(args.runs):
        loads.append(os.getloadavg()[0])
        for command in args.commands:
            order = list(trees.items()) if i % 2 == 0 else list(trees.items())[::-1]
            for name, tree in order:
                results.setdefault((command, name), []).append(run_once(tree, command.split()))
    for (command, name), runs in results.items():
        cpu = [c for c, _, _ in runs]
        print(f"{command} [{name}]: CPU s median {statistics.median(cpu):.3f}, least {min(cpu):.3f}; "
              f"wall s median {statistics.median(w for _, w, _ in runs):.3f}; exit {sorted({r for *_, r in runs})}")
    print(f"{args.runs} runs each, alternating; load average {min(loads):.2f} to {max(loads):.2f}")


if __name__ == "__main__":
    main()
