"""The ``traffic`` command: ``compile``, ``plan``, ``solve`` and ``smt`` over the package's Python API.

* ``traffic compile NET.yaml [-o NET.swa]``: the .swa model of a scenario (:mod:`traffic.compile`);
* ``traffic plan NET.yaml [--json] ...``: the time-optimal high-level plan (:mod:`traffic.plan`),
  checked by the independent plan checker (:mod:`traffic.plan_check`);
* ``traffic solve NET.yaml [--json] [--plot FILE.png|.svg] [--animate FILE.gif|.html]``: plan,
  refinement and validation (:mod:`traffic.solve`), pictures (:mod:`traffic.pictures`);
* ``traffic smt NET.yaml [--horizon N] [--timeout S] [-o NET.smt2]``: the refinement problem as SMT-LIB 2
  (:mod:`traffic.smt`);
* ``traffic import NET.net.xml --routes ROUTES.rou.xml -o NET.yaml``: a SUMO network as a scenario
  (:mod:`traffic.sumo_import`); ``traffic sumo SOLUTION.json --net NET.net.xml [--fcd FCD.xml]
  [--json]``: a solution driven in SUMO (:mod:`traffic.sumo_replay`; exit 4: SUMO reported an
  incident).

Exit codes (docs/design.md): 0 plan found / solved / file written, 1 no collision-free plan or no
refinement (proven), 2 bad input or usage, 3 a resource limit was hit (the best plan found so far
is printed, not proven optimal); 70 an internal error, e.g. a compiled model that fails swa's static
checks, a plan that fails the independent plan checker or a trajectory that fails the validator (a bug).
"""

from __future__ import annotations

import argparse
import json
import sys

from swa import format_model
from swa.cli_arguments import HelpFormatter, exact_number, positive_int, positive_seconds
from swa.console import run_main, search_progress, write_text_atomic
from traffic.compile import CompileError, compile_scenario
from traffic.geometry import GeometryError, analyse
from traffic.network import subdivide
from traffic.params import PARAM_NAMES
from traffic.plan import QUEUES, find_plan, plan_problems
from traffic.plan import to_json as plan_json
from traffic.plan import to_text as plan_text
from traffic.realize import RealizeError
from traffic.scenario import Scenario, ScenarioError
from traffic.scenario_yaml import load

PLOT_SUFFIXES = (".png", ".svg")
ANIMATION_SUFFIXES = (".gif", ".html")
SCENARIO_HELP = "scenario YAML (docs/traffic.md)"
JSON_HELP = "print the JSON contract of docs/traffic.md"


TIGHT_HELP = ("the tight construction: lanes count only the cars that stand or will stand on them"
              " (docs/traffic.md, \"Tight queues\")")
QUEUES_HELP = ("how lanes count their cars: tight (default) plans with the counting construction, then searches"
               " the tight one, where cars driving in a column never wait, for a faster plan; counting: the first"
               " alone; tight-only: the second alone (docs/traffic.md, \"Tight queues\")")


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="traffic", description="Traffic scenarios to stopwatch automata and plans.",
                                     formatter_class=HelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    comp = sub.add_parser("compile", help="write the .swa model of a scenario", formatter_class=HelpFormatter)
    comp.add_argument("scenario", help=SCENARIO_HELP)
    comp.add_argument("-o", "--output", help="output file (default: standard output)")
    comp.add_argument("--tight", action="store_true", help=TIGHT_HELP)
    plan = sub.add_parser("plan", help="the time-optimal high-level plan", formatter_class=HelpFormatter)
    plan.add_argument("scenario", help=SCENARIO_HELP)
    plan.add_argument("--json", action="store_true", help=JSON_HELP)
    plan.add_argument("--algorithm", choices=("dfs", "astar"), default="dfs", help="plan search")
    plan.add_argument("--timeout", type=positive_seconds,
                      help="seconds before giving up: exit 3 with the best plan found (default: none)")
    plan.add_argument("--max-states", type=positive_int,
                      help="states before giving up: exit 3 with the best plan found (default: none)")
    plan.add_argument("--no-progress", action="store_true", help="no progress line on stderr")
    plan.add_argument("--queues", choices=QUEUES, default="tight", help=QUEUES_HELP)
    solve_ = sub.add_parser("solve", help="plan, refine into speeds per time step, validate",
                            formatter_class=HelpFormatter)
    solve_.add_argument("scenario", help=SCENARIO_HELP)
    solve_.add_argument("--json", action="store_true", help=JSON_HELP)
    solve_.add_argument("--plot", metavar="FILE", help="space-time diagram (.png or .svg)")
    solve_.add_argument("--animate", metavar="FILE", help="animation on the network (.gif or .html)")
    solve_.add_argument("--algorithm", choices=("dfs", "astar"), default="dfs", help="plan search")
    solve_.add_argument("--timeout", type=positive_seconds,
                        help="seconds for plan and refinement together; the plan search gets at most half:"
                             " at its limit, the best plan found is refined and validated, exit 3 (default: none)")
    solve_.add_argument("--max-states", type=positive_int,
                        help="states of the plan search; at the limit the best plan found is refined and validated,"
                             " exit 3 (default: none)")
    solve_.add_argument("--no-progress", action="store_true", help="no progress line on stderr")
    solve_.add_argument("--queues", choices=QUEUES, default="tight", help=QUEUES_HELP)
    smt = sub.add_parser("smt", help="write the refinement problem as SMT-LIB 2", formatter_class=HelpFormatter)
    smt.add_argument("scenario", help=SCENARIO_HELP)
    smt.add_argument("--horizon", type=positive_int, metavar="N",
                     help="number of steps (default: the largest useful one)")
    smt.add_argument("--timeout", type=positive_seconds,
                     help="seconds for the plan search: exit 3 when it has not proven a plan by then"
                          " (default: none)")
    smt.add_argument("-o", "--output", help="output file (default: standard output)")
    _sumo_parsers(sub)
    return parser


# --- SUMO in and out (docs/traffic.md, "SUMO") ---------------------------------------------------

SUMO_COMMANDS = ("import", "sumo")
"""The commands whose input is not a scenario YAML."""


def _sumo_parsers(sub: argparse._SubParsersAction) -> None:
    imp = sub.add_parser("import", help="a SUMO network and routes as a scenario YAML", formatter_class=HelpFormatter)
    imp.add_argument("net", help="SUMO network (.net.xml, one lane per direction, no internal links)")
    imp.add_argument("--routes", required=True,
                     help="SUMO routes (.rou.xml): vehicles with fixed routes, departing at 0")
    imp.add_argument("-o", "--output", required=True, help="scenario YAML to write")
    imp.add_argument("--param", action="append", type=_parameter, metavar="NAME=VALUE",
                     help=f"a parameter of the scenario ({', '.join(PARAM_NAMES)}); default: docs/traffic.md")
    rep = sub.add_parser("sumo", help="drive a solution in SUMO and report its collisions",
                         formatter_class=HelpFormatter)
    rep.add_argument("solution", help="the JSON of `traffic solve --json` on the imported scenario")
    rep.add_argument("--net", required=True, help="the SUMO network the scenario was imported from")
    rep.add_argument("--fcd", metavar="FILE", help="write SUMO's FCD output (opens in sumo-gui)")
    rep.add_argument("--json", action="store_true", help=JSON_HELP)


def _parameter(text: str) -> tuple[str, str]:
    """An argparse type: ``NAME=VALUE``, a parameter of docs/traffic.md and an exact number."""
    name, _, value = text.partition("=")
    if name not in PARAM_NAMES:
        raise argparse.ArgumentTypeError(f"{text!r}: expected NAME=VALUE with NAME one of {', '.join(PARAM_NAMES)}")
    exact_number(value)
    return name, value.strip()


def _import(_: None, args: argparse.Namespace) -> int:
    from traffic.sumo_import import SumoError, import_sumo  # XML and sumolib: only for this command

    try:
        text = import_sumo(args.net, args.routes, dict(args.param or []))
    except SumoError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return _output(text, args.output)


def _sumo(_: None, args: argparse.Namespace) -> int:
    from traffic.sumo_import import SumoError  # XML and sumolib: only for this command
    from traffic.sumo_replay import EXIT_INCIDENT, replay

    try:
        with open(args.solution, encoding="utf-8") as stream:
            solution = json.load(stream)
        result = replay(solution, args.net, args.fcd)
    except OSError as exc:
        print(f"{exc.filename}: cannot read: {exc.strerror}", file=sys.stderr)
        return 2
    except (ValueError, KeyError, TypeError) as exc:
        print(f"{args.solution}: not the JSON of `traffic solve --json`: {exc}", file=sys.stderr)
        return 2
    except SumoError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    sys.stdout.write(json.dumps(result.to_json(), indent=2) + "\n" if args.json else result.to_text())
    if not result.faithful:
        print(f"internal error: SUMO drove a car {result.max_position_error:.3g} away from its trajectory",
              file=sys.stderr)
        return 70
    return 0 if result.clean else EXIT_INCIDENT


def main(argv: list[str] | None = None) -> int:
    return run_main("traffic", lambda: _main(argv))


def _main(argv: list[str] | None) -> int:
    args = _parser().parse_args(argv)
    try:
        scenario = None if args.command in SUMO_COMMANDS else load(args.scenario)
        return COMMANDS[args.command](scenario, args)
    except ScenarioError as exc:
        for diagnostic in exc.diagnostics:
            print(diagnostic, file=sys.stderr)
        return 2
    except GeometryError as exc:  # any command: a scenario the construction does not support
        print(f"{args.scenario}: error: {exc}", file=sys.stderr)
        return 2
    except CompileError as exc:  # any command: the model we built fails swa's static checks (a bug)
        print(f"{args.scenario}: internal error: the compiled model fails swa's checks:", *exc.diagnostics,
              sep="\n  ", file=sys.stderr)
        return 70


def _compile(scenario: Scenario, args: argparse.Namespace) -> int:
    network = subdivide(scenario)
    text = format_model(compile_scenario(scenario, network, analyse(scenario, network, args.tight)))
    return _output(text, args.output)


def _output(text: str, output: str | None) -> int:
    """``text`` to standard output, or written atomically to ``output`` (exit 2 when it cannot be)."""
    if output is None:
        sys.stdout.write(text)
        return 0
    try:
        write_text_atomic(output, text)
    except OSError as exc:
        print(f"{output}: cannot write: {exc.strerror}", file=sys.stderr)
        return 2
    return 0


def _plan(scenario: Scenario, args: argparse.Namespace) -> int:
    line, show = search_progress(f"traffic plan {scenario.name}", not args.no_progress)
    try:
        with line:
            plan = find_plan(scenario, algorithm=args.algorithm, timeout=args.timeout, max_states=args.max_states,
                             progress=show, queues=args.queues)
    except RealizeError as exc:
        print(f"internal error: the plan cannot be driven: {exc}", file=sys.stderr)
        return 70
    problems = plan_problems(scenario, plan) if plan.cars else []
    if problems:
        print("internal error: the plan fails the plan checker:", *problems, sep="\n  ", file=sys.stderr)
        return 70
    sys.stdout.write(json.dumps(plan_json(plan), indent=2) + "\n" if args.json else plan_text(plan))
    return plan.exit_code


def _solve(scenario: Scenario, args: argparse.Namespace) -> int:
    from traffic.solve import solve, to_json, to_text  # the refinement and z3: only for this command

    for option, value, suffixes in (("--plot", args.plot, PLOT_SUFFIXES),
                                    ("--animate", args.animate, ANIMATION_SUFFIXES)):
        if value is not None and not value.lower().endswith(suffixes):
            print(f"{option} {value}: expected a file ending in {' or '.join(suffixes)}", file=sys.stderr)
            return 2
    line, show = search_progress(f"traffic solve {scenario.name}", not args.no_progress)
    with line:
        solution = solve(scenario, algorithm=args.algorithm, timeout=args.timeout, max_states=args.max_states,
                         progress=show, phase=lambda name: line.update(note=name, force=True), anytime=True,
                         queues=args.queues)
    if solution.status == "invalid":
        print("internal error: a solution failed its independent check:", *solution.problems,
              sep="\n  ", file=sys.stderr)
    sys.stdout.write(json.dumps(to_json(solution), indent=2) + "\n" if args.json else to_text(solution))
    if solution.validated and (args.plot or args.animate):
        from traffic import pictures  # matplotlib is slow to import: only when drawing

        try:
            if args.plot:
                pictures.space_time(solution, args.plot)
            if args.animate:
                pictures.animate(solution, args.animate)
        except OSError as exc:
            print(f"cannot write: {exc}", file=sys.stderr)
            return 2
    return solution.exit_code


def _smt(scenario: Scenario, args: argparse.Namespace) -> int:
    plan = find_plan(scenario, timeout=args.timeout)
    if plan.status == "limit":
        print(f"no plan to refine: the plan search hit --timeout {args.timeout:g} s before proving an optimal"
              " plan; nothing written", file=sys.stderr)
        return plan.exit_code
    if plan.status != "reached":
        print(f"no plan to refine (plan search: {plan.status})", file=sys.stderr)
        return plan.exit_code
    from traffic.smt import smt2  # z3: only for this command

    text = smt2(scenario, plan, args.horizon)
    return _output(text, args.output)


COMMANDS = {"compile": _compile, "plan": _plan, "solve": _solve, "smt": _smt, "import": _import, "sumo": _sumo}
"""Each command's handler: the loaded scenario and the arguments -> the exit code."""


if __name__ == "__main__":
    sys.exit(main())
