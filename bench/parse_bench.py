"""Parsing and start-up (issue 22, points 4 and 5): this tree against a base commit, side by side.

* load speed: ``swa.parser.load`` of a generated model of 1,000 processes (:func:`many_processes`,
  about 235 KB), in KB/s of model text: the first load of a process (tables, regular expressions)
  and the median of the next ones;
* start-up: ``swa check models/jobshop/ft3.swa`` as a whole process, the median of ``--runs``
  runs, with the modules' bytecode cached (as an installed package has it) and without (as under
  ``PYTHONDONTWRITEBYTECODE=1``: every module compiled at every start), next to ``python -c pass``;
* whole-command time limit: ``swa check --timeout 1`` on 1,100 such processes (about 260 KB).

The base commit's files come from ``git archive`` into a temporary folder (no worktree) and run
with the same interpreter, that folder first on ``PYTHONPATH``; the runs of the two trees
alternate, so a load on the machine weighs on both alike. Prints a Markdown table (for
docs/benchmarks.md, "Parsing and start-up").

    python bench/parse_bench.py [--base COMMIT] [--runs N]
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
from bench.swa_bench import cpu_name  # noqa: E402

BASE = "2a463f8"
"""The commit before issue 22's parsing work."""

LOAD = """
import json, statistics, sys, time
from swa.parser import load
path = sys.argv[1]
began = time.perf_counter(); load(path); first = time.perf_counter() - began
wall, cpu = [], []
for _ in range(int(sys.argv[2])):
    t, c = time.perf_counter(), time.process_time()
    load(path)
    wall.append(time.perf_counter() - t); cpu.append(time.process_time() - c)
print(json.dumps({"first": first, "wall": statistics.median(wall), "cpu": statistics.median(cpu)}))
"""
CHECK = "import sys; from swa.cli import main; sys.exit(main())"
"""What the ``swa`` entry point runs."""


def many_processes(n: int) -> str:
    """A model of ``n`` processes, each with a local clock, a stop, an invariant, a handshake with
    its neighbour, a reset and a guard, and a goal naming every process."""
    lines = ["system many;", "event " + ", ".join(f"e{k}" for k in range((n + 1) // 2)) + ";", ""]
    for i in range(n):
        d = 1 + i % 9
        lines += [f"process P{i} {{", "    clock x;", "    location idle initial { stop x; }",
                  f"    location busy {{ invariant x <= {d}; }}", "    location done;",
                  f"    edge idle -> busy {{ sync e{i // 2}{'!' if i % 2 else '?'}; reset x := 0; }}",
                  f"    edge busy -> done {{ guard x >= {d}; }}", "}", ""]
    lines.append("goal " + " && ".join(f"P{i}.done" for i in range(n)) + ";")
    return "\n".join(lines) + "\n"


def run(tree: Path, args: list[str], cache: Path | None) -> tuple[float, subprocess.CompletedProcess[str]]:
    """``python ARGS`` with ``tree`` first on the path; ``cache``: where bytecode is kept (None: none)."""
    env = {**os.environ, "PYTHONPATH": str(tree)}
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    if cache is None:
        env["PYTHONDONTWRITEBYTECODE"] = "1"
        env["PYTHONPYCACHEPREFIX"] = tempfile.mkdtemp(prefix="nopyc-")  # empty: nothing cached to read
    else:
        env["PYTHONPYCACHEPREFIX"] = str(cache)
    began = time.perf_counter()  # (in the tree's folder: `python -c` puts the working folder first on the path)
    done = subprocess.run([sys.executable, *args], capture_output=True, text=True, env=env, cwd=tree)
    return time.perf_counter() - began, done


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--base", default=BASE, help="the commit to compare with")
    parser.add_argument("--runs", type=int, default=20, help="runs per start-up measurement")
    args = parser.parse_args()
    load_before = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        base = folder / "base"
        base.mkdir()
        archive = subprocess.run(["git", "archive", args.base], cwd=ROOT, capture_output=True, check=True).stdout
        subprocess.run(["tar", "-x", "-C", str(base)], input=archive, check=True)
        trees = {f"base {args.base}": base, "this tree": ROOT}
        model, big = folder / "many.swa", folder / "big.swa"
        model.write_text(many_processes(1000))
        big.write_text(many_processes(1100))
        size, big_size = model.stat().st_size / 1000, big.stat().st_size / 1000
        ft3 = str(ROOT / "models" / "jobshop" / "ft3.swa")
        rows: dict[str, dict[str, float]] = {name: {} for name in trees}
        for name, tree in trees.items():
            _, done = run(tree, ["-c", LOAD, str(model), "5"], folder / "pyc")
            rows[name].update(json.loads(done.stdout))
        caches = {name: folder / f"pyc-{i}" for i, name in enumerate(trees)}
        for name, tree in trees.items():  # fill the bytecode caches
            run(tree, ["-c", CHECK, "check", ft3], caches[name])
        times: dict[tuple[str, str], list[float]] = {}
        for _ in range(args.runs):
            for name, tree in trees.items():
                for mode, cache in (("pyc", caches[name]), ("source", None)):
                    times.setdefault((name, mode), []).append(run(tree, ["-c", CHECK, "check", ft3], cache)[0])
            times.setdefault(("python", "pyc"), []).append(run(ROOT, ["-c", "pass"], caches["this tree"])[0])
        for name, tree in trees.items():
            seconds, done = run(tree, ["-c", CHECK, "check", str(big), "--timeout", "1"], caches[name])
            rows[name]["timeout"], rows[name]["timeout_exit"] = seconds, done.returncode
    python = statistics.median(times[("python", "pyc")])
    print(f"Measured {datetime.datetime.now(datetime.UTC):%Y-%m-%d %H:%M} UTC on {platform.platform()}, CPU: "
          f"{cpu_name()}, Python {platform.python_version()}, load average {load_before:.1f} before and "
          f"{os.getloadavg()[0]:.1f} after (`python bench/parse_bench.py --runs {args.runs}`); "
          f"`python -c pass` {python:.3f} s.\n")
    print(f"| code | load, first (KB/s) | load, next (KB/s, wall / CPU) | `swa check ft3`, .pyc cached (s) "
          f"| `swa check ft3`, no .pyc (s) | `--timeout 1`, {big_size:.0f} KB model (s, exit) |")
    print("|---|---:|---:|---:|---:|---:|")
    for name, r in rows.items():
        print(f"| {name} | {size / r['first']:,.0f} | {size / r['wall']:,.0f} / {size / r['cpu']:,.0f} "
              f"| {statistics.median(times[(name, 'pyc')]):.3f} | {statistics.median(times[(name, 'source')]):.3f} "
              f"| {r['timeout']:.2f}, {r['timeout_exit']} |")


if __name__ == "__main__":
    main()
