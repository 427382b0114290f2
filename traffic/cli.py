"""``traffic compile NET.yaml [-o NET.swa]`` and ``traffic plan NET.yaml [--json] ...``.

Exit codes (docs/design.md): 0 plan found / model written, 1 no collision-free plan (proven), 2 bad
input or usage, 3 a resource limit was hit (the best plan found so far is printed, not proven
optimal); 70 an internal error, e.g. a plan that fails the independent plan checker (a bug).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from swa import format_model
from swa.console import HelpFormatter, positive_int, positive_seconds, run_main, search_progress
from traffic.compile import compile_scenario
from traffic.geometry import GeometryError
from traffic.network import subdivide
from traffic.plan import solve, to_json, to_text
from traffic.plan_check import check_plan
from traffic.realize import RealizeError
from traffic.scenario import Scenario, ScenarioError, load
from traffic.smt import add_smt_parser
from traffic.solve import add_solve_parser


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="traffic", description="Traffic scenarios to stopwatch automata and plans.",
                                     formatter_class=HelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    comp = sub.add_parser("compile", help="write the .swa model of a scenario", formatter_class=HelpFormatter)
    comp.add_argument("scenario", help="scenario YAML (docs/traffic.md)")
    comp.add_argument("-o", "--output", help="output file (default: standard output)")
    plan = sub.add_parser("plan", help="the time-optimal high-level plan", formatter_class=HelpFormatter)
    plan.add_argument("scenario", help="scenario YAML (docs/traffic.md)")
    plan.add_argument("--json", action="store_true", help="print the JSON contract of docs/traffic.md")
    plan.add_argument("--algorithm", choices=("dfs", "astar"), default="dfs", help="plan search")
    plan.add_argument("--timeout", type=positive_seconds,
                      help="seconds before giving up: exit 3 with the best plan found (default: none)")
    plan.add_argument("--max-states", type=positive_int,
                      help="states before giving up: exit 3 with the best plan found (default: none)")
    plan.add_argument("--no-progress", action="store_true", help="no progress line on stderr")
    add_solve_parser(sub)  # traffic solve, traffic smt: handlers in traffic/solve.py, traffic/smt.py
    add_smt_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    return run_main("traffic", lambda: _main(argv))


def _main(argv: list[str] | None) -> int:
    args = _parser().parse_args(argv)
    try:
        scenario = load(args.scenario)
        if hasattr(args, "handler"):
            return args.handler(scenario, args)
        if args.command == "compile":
            return _compile(scenario, args.output)
        return _plan(scenario, args)
    except ScenarioError as exc:
        for diagnostic in exc.diagnostics:
            print(diagnostic, file=sys.stderr)
        return 2
    except GeometryError as exc:  # any command: a scenario the construction does not support
        print(f"{args.scenario}: error: {exc}", file=sys.stderr)
        return 2


def _compile(scenario: Scenario, output: str | None) -> int:
    text = format_model(compile_scenario(scenario))
    if output is None:
        sys.stdout.write(text)
        return 0
    try:
        Path(output).write_text(text, encoding="utf-8")
    except OSError as exc:
        print(f"{output}: cannot write: {exc.strerror}", file=sys.stderr)
        return 2
    return 0


def _plan(scenario: Scenario, args: argparse.Namespace) -> int:
    line, show = search_progress(f"traffic plan {scenario.name}", not args.no_progress)
    try:
        with line:
            plan = solve(scenario, algorithm=args.algorithm, timeout=args.timeout, max_states=args.max_states,
                         progress=show)
    except RealizeError as exc:
        print(f"internal error: the plan cannot be driven: {exc}", file=sys.stderr)
        return 70
    document = to_json(plan)
    if plan.cars:
        behind = {car: (piece, "fwd" if fwd else "bwd") for car, (piece, fwd) in subdivide(scenario).behind.items()}
        e = scenario.params.security_distance / scenario.params.nominal_speed
        problems = check_plan(document, e, behind, scenario=scenario)
        if problems:
            print("internal error: the plan fails the plan checker:", *problems, sep="\n  ", file=sys.stderr)
            return 70
    sys.stdout.write(json.dumps(document, indent=2) + "\n" if args.json else to_text(plan))
    return plan.exit_code


if __name__ == "__main__":
    sys.exit(main())
