"""``traffic smt NET.yaml [--horizon N] [-o NET.smt2]``: the refinement problem (paper, section 5)
as an SMT-LIB 2 script (QF_LRA), the very text the refinement gives z3.

The script is satisfiable iff the scenario's time-optimal plan has a refinement with every car at
its goal by step N, at the scenario's timing tolerance. ``p.<car>.<k>`` is the position of a car
at step k, ``v.<car>.<k>`` its speed from step k to k + 1 (docs/traffic.md, "Refinement").
Without ``--horizon``: the largest horizon where approximate timing still matters (at most the
episode limit).
"""

from __future__ import annotations

import argparse
import sys

from swa.console import HelpFormatter, positive_int, write_text_atomic
from traffic.plan import Plan
from traffic.plan import solve as plan_solve
from traffic.refine import car_tasks, encode, horizon_cap
from traffic.scenario import Scenario


def smt2(scenario: Scenario, plan: Plan, horizon: int | None = None) -> str:
    """The SMT-LIB 2 script of the refinement of ``plan`` for ``horizon`` steps."""
    params = scenario.params
    tasks = car_tasks(scenario, plan)
    tolerance = params.timing_tolerance
    steps = horizon_cap(tasks, params, tolerance) if horizon is None else horizon
    enc = encode(tasks, params, steps, tolerance)
    header = [
        f"; refinement of scenario {scenario.name} ({scenario.source}), paper section 5",
        f"; horizon {steps} steps of {params.time_step} time units, timing tolerance {tolerance},"
        f" plan time {plan.time}",
        "; p.<car>.<k>: position along the car's path at step k; v.<car>.<k>: speed from step k to k+1",
        "; sat iff every car can be at its goal by the last step under the rules of section 2",
        "(set-logic QF_LRA)",
    ]
    return "\n".join(header) + "\n" + enc.script() + "(check-sat)\n"


def add_smt_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``traffic smt``; its handler takes the loaded scenario and the arguments."""
    p = subparsers.add_parser("smt", help="write the refinement problem as SMT-LIB 2", formatter_class=HelpFormatter)
    p.add_argument("scenario", help="scenario YAML (docs/traffic.md)")
    p.add_argument("--horizon", type=positive_int, metavar="N",
                   help="number of steps (default: the largest useful one)")
    p.add_argument("-o", "--output", help="output file (default: standard output)")
    p.set_defaults(handler=run_smt)


def run_smt(scenario: Scenario, args: argparse.Namespace) -> int:
    plan = plan_solve(scenario)
    if plan.status != "reached":
        print(f"no plan to refine (plan search: {plan.status})", file=sys.stderr)
        return plan.exit_code
    text = smt2(scenario, plan, args.horizon)
    if args.output is None:
        sys.stdout.write(text)
        return 0
    try:
        write_text_atomic(args.output, text)
    except OSError as exc:
        print(f"{args.output}: cannot write: {exc.strerror}", file=sys.stderr)
        return 2
    return 0
