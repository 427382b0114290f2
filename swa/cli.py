"""The ``swa`` command: a thin shell over the Python API (``check``, ``jobshop``, ``fmt``, ``dot``).

Exit codes: 0 goal reached, 1 goal *proved* unreachable (and nothing else), 2 bad input or usage,
3 a resource limit was hit, 70 an internal error (a bug of the checker: one line on stderr, the
traceback only with ``--debug``), so a crash can never be read as a proof. Bad input never shows
a Python traceback: errors are printed as ``file:line:col: error: message`` on stderr.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from swa import report
from swa.check import ALGORITHMS, OPTIMAL_ALGORITHMS, check
from swa.cli_arguments import positive_int, positive_seconds, positive_time
from swa.console import EXIT_BAD_INPUT, EXIT_LIMIT, Progress, run_main, write_text_atomic
from swa.deadline import TimeUp, alarm
from swa.errors import Diagnostic, ModelError
from swa.fmt import format_model
from swa.model import GoalAtom, Model
from swa.parser import load_with_warnings, parse_goal


class UsageError(Exception):
    """Bad input that is not a model diagnostic (missing Graphviz, unwritable output, flags)."""


def _load(path: str) -> Model:
    model, warnings = load_with_warnings(path)
    for w in warnings:
        print(w, file=sys.stderr)
    return model


def cmd_check(args: argparse.Namespace) -> int:
    def read() -> tuple[Model, tuple[GoalAtom, ...]]:
        model = _load(args.model)
        goal = parse_goal(args.goal, model) if args.goal is not None else model.goal
        if not goal:
            raise ModelError([Diagnostic(args.model, model.pos.line, model.pos.column,
                                         "no goal: declare `goal P.l && ...;` in the model or pass "
                                         "--goal \"P.l && ...\"")])
        return model, goal

    return _check(args, read)


def cmd_jobshop(args: argparse.Namespace) -> int:
    from swa.jobshop import jobshop_model, read_jobshop  # not on the path of `swa check`

    def read() -> tuple[Model, tuple[GoalAtom, ...]]:
        name, jobs = read_jobshop(args.instance)
        model = jobshop_model(jobs, name=name, bounds=not args.no_bounds)
        return model, model.goal

    if args.to_swa:
        sys.stdout.write(format_model(read()[0]))
        return 0
    return _check(args, read)


def _check(args: argparse.Namespace, read: Callable[[], tuple[Model, tuple[GoalAtom, ...]]]) -> int:
    """Read the model and its goal with ``read()``, check it as the options say and report."""
    if args.below is not None and not args.optimal:
        raise UsageError(f"swa {args.command}: error: --below needs --optimal")
    if args.optimal and args.algorithm not in (None, *OPTIMAL_ALGORITHMS):
        raise UsageError(f"swa {args.command}: error: --algorithm {args.algorithm} cannot prove optimality; with "
                         f"--optimal use one of: {', '.join(OPTIMAL_ALGORITHMS)}")
    # --timeout bounds the whole command: the search watches the clock itself (with the time left
    # after reading the model); the alarm, a little later, stops what does not (docs/json.md)
    began = time.perf_counter()
    model: Model | None = None
    goal: tuple[GoalAtom, ...] | None = None
    try:
        with alarm(None if args.timeout is None else args.timeout * 1.05 + 0.05):
            model, goal = read()
            line = Progress(f"swa {args.command}")
            with line:
                left = None if args.timeout is None else max(0.0, args.timeout - (time.perf_counter() - began))
                result = check(model, goal, optimal=args.optimal, algorithm=args.algorithm, timeout=left,
                               max_states=args.max_states, below=args.below,
                               progress=lambda stats: line.update(note=report.stats_line(stats, precision=1)))
    except TimeUp:
        return _unfinished(args, model, goal)
    document: dict[str, Any] | None = None
    if args.json or args.trace_out:
        document = report.to_json(result)
    _output(args, document, lambda: report.to_text(result))
    return result.exit_code


def _unfinished(args: argparse.Namespace, model: Model | None, goal: tuple[GoalAtom, ...] | None) -> int:
    """The report and exit code when the time limit rang before the search gave a result."""
    document = report.unfinished_json(model, goal) if args.json or args.trace_out else None
    _output(args, document, lambda: report.unfinished_text(model, goal, args.timeout))
    return EXIT_LIMIT


def _output(args: argparse.Namespace, document: dict[str, Any] | None, text: Callable[[], str]) -> None:
    """The result on stdout (``document`` as JSON with ``--json``, else ``text()``) and in ``--trace-out``."""
    if args.trace_out:
        try:
            write_text_atomic(args.trace_out, json.dumps(document, indent=2) + "\n")
        except OSError as exc:
            raise UsageError(f"{args.trace_out}: error: cannot write trace: {exc.strerror or exc}") from exc
    if args.json:
        print(json.dumps(document, indent=2))
    else:
        sys.stdout.write(text())


def cmd_fmt(args: argparse.Namespace) -> int:
    sys.stdout.write(format_model(_load(args.model)))
    return 0


def cmd_dot(args: argparse.Namespace) -> int:
    from swa.dot import DotError, render, to_dot  # not on the path of `swa check` (it starts Graphviz)

    text = to_dot(_load(args.model))
    if args.output is None:
        sys.stdout.write(text)
        return 0
    try:
        render(text, Path(args.output))
    except DotError as exc:
        raise UsageError(f"swa dot: error: {exc}") from exc
    except OSError as exc:
        raise UsageError(f"{args.output}: error: cannot write: {exc.strerror or exc}") from exc
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="swa",
        description="Model checker for networks of stopwatch automata with handshakes and FIFO channels.")
    parser.add_argument("--debug", action="store_true", help="show the Python traceback of an internal error")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("check", help="is the goal reachable, and how fast at best?",
                       description="Exit codes: 0 reached, 1 proved unreachable, 2 bad input, 3 limit hit, "
                                   "70 internal error.")
    p.add_argument("model", help="the .swa model file")
    p.add_argument("--goal", help='goal overriding the model\'s, e.g. "P.done && Q.idle"')
    _check_options(p)
    p.set_defaults(run=cmd_check)

    p = sub.add_parser("jobshop", help="the shortest schedule of a job shop in the standard text format",
                       description="Check a job-shop instance written in the standard text format (OR-Library, "
                                   "JSPLIB: a line 'jobs machines', then per job its 'machine duration' pairs, "
                                   "machines from 0; '#' starts a comment line) as the model of swa.jobshop; "
                                   "--optimal gives the optimal makespan. Exit codes as swa check.")
    p.add_argument("instance", help="the instance file, e.g. la01.txt")
    p.add_argument("--to-swa", action="store_true", help="print the model in the swa language instead of checking it")
    p.add_argument("--no-bounds", action="store_true",
                   help="without the declared lower bounds (remaining >= ...): the model models/jobshop/*.swa have")
    _check_options(p)
    p.set_defaults(run=cmd_jobshop)

    p = sub.add_parser("fmt", help="pretty-print a model")
    p.add_argument("model", help="the .swa model file")
    p.set_defaults(run=cmd_fmt)

    p = sub.add_parser("dot", help="draw the automata with Graphviz")
    p.add_argument("model", help="the .swa model file")
    p.add_argument("-o", "--output", metavar="FILE",
                   help="write FILE.dot, FILE.svg or FILE.png instead of printing")
    p.set_defaults(run=cmd_dot)
    return parser


def _check_options(p: argparse.ArgumentParser) -> None:
    """The options of a check: optimality, algorithm, output, limits."""
    p.add_argument("--optimal", action="store_true",
                   help="find the time-optimal trace (with dfs or astar); without it, stop at the first goal found")
    p.add_argument("--algorithm", choices=ALGORITHMS,
                   help="search algorithm (default: bfs, or astar with --optimal; bfs cannot prove optimality)")
    p.add_argument("--json", action="store_true", help="print the result as JSON (docs/json.md)")
    p.add_argument("--trace-out", metavar="FILE", help="also write the JSON result to FILE")
    p.add_argument("--timeout", type=positive_seconds, metavar="S",
                   help="stop after S seconds, reading the model included (exit 3)")
    p.add_argument("--max-states", type=positive_int, metavar="N",
                   help="stop after N stored states (exit 3)")
    p.add_argument("--below", type=positive_time, metavar="T",
                   help="with --optimal: search only for goals reached before time T (an exact number, e.g. 930 or"
                        " 153.4 or 3/2): the optimum when it is below T (exit 0), else proved none before T (exit 1)")


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return run_main("swa", lambda: _run(args), traceback_shown=args.debug)


def _run(args: argparse.Namespace) -> int:
    try:
        return args.run(args)
    except ModelError as exc:
        for d in exc.diagnostics:
            print(d, file=sys.stderr)
        return EXIT_BAD_INPUT
    except UsageError as exc:
        print(exc, file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
