"""The ``swa`` command: a thin shell over the Python API (``check``, ``fmt``, ``dot``).

Exit codes: 0 goal reached, 1 goal *proved* unreachable (and nothing else), 2 bad input or usage,
3 a resource limit was hit, 70 an internal error (a bug of the checker: one line on stderr, the
traceback only with ``--debug``), so a crash can never be read as a proof. Bad input never shows
a Python traceback: errors are printed as ``file:line:col: error: message`` on stderr.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
import traceback
from collections.abc import Callable
from pathlib import Path
from typing import Any

from swa import report
from swa.check import ALGORITHMS, OPTIMAL_ALGORITHMS, NoGoalError, Stats, check
from swa.dot import DotError, render, to_dot
from swa.errors import ModelError
from swa.fmt import format_model
from swa.model import Model
from swa.parser import load_with_warnings, parse_goal

EXIT_BAD_INPUT = 2
EXIT_INTERNAL = 70
"""EX_SOFTWARE of sysexits.h: an internal error, never a verdict."""
PROGRESS_AFTER_S = 2.0


class UsageError(Exception):
    """Bad input that is not a model diagnostic (missing goal, missing Graphviz, unwritable output)."""


def _load(path: str) -> Model:
    model, warnings = load_with_warnings(path)
    for w in warnings:
        print(w, file=sys.stderr)
    return model


def _progress_printer() -> tuple[Callable[[Stats], None] | None, Callable[[], None]]:
    """A progress callback drawing one live line on stderr (terminals only), and its eraser."""
    if not sys.stderr.isatty():
        return None, lambda: None
    shown = False

    def show(stats: Stats) -> None:
        nonlocal shown
        if stats.seconds >= PROGRESS_AFTER_S:
            sys.stderr.write("\r\x1b[K" + report.stats_line(stats, precision=1))
            sys.stderr.flush()
            shown = True

    def erase() -> None:
        if shown:
            sys.stderr.write("\r\x1b[K")
            sys.stderr.flush()

    return show, erase


def write_atomically(path: str, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file in the same folder and ``os.replace``."""
    target = Path(path)
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        os.chmod(tmp, 0o644)  # mkstemp makes it private; a trace is an ordinary output file
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def cmd_check(args: argparse.Namespace) -> int:
    if args.optimal and args.algorithm not in (None, *OPTIMAL_ALGORITHMS):
        raise UsageError(f"swa check: error: --algorithm {args.algorithm} cannot prove optimality; with --optimal "
                         f"use one of: {', '.join(OPTIMAL_ALGORITHMS)}")
    model = _load(args.model)
    goal = parse_goal(args.goal, model) if args.goal is not None else None
    show, erase = _progress_printer()
    try:
        result = check(model, goal, optimal=args.optimal, algorithm=args.algorithm, timeout=args.timeout,
                       max_states=args.max_states, progress=show)
    except NoGoalError as exc:
        raise UsageError(f"{args.model}: error: no goal: declare `goal P.l && ...;` in the model or pass "
                         "--goal \"P.l && ...\"") from exc
    finally:
        erase()
    document: dict[str, Any] | None = None
    if args.json or args.trace_out:
        document = report.to_json(result)
    if args.trace_out:
        try:
            write_atomically(args.trace_out, json.dumps(document, indent=2) + "\n")
        except OSError as exc:
            raise UsageError(f"{args.trace_out}: error: cannot write trace: {exc.strerror or exc}") from exc
    if args.json:
        print(json.dumps(document, indent=2))
    else:
        sys.stdout.write(report.to_text(result))
    return result.exit_code


def cmd_fmt(args: argparse.Namespace) -> int:
    sys.stdout.write(format_model(_load(args.model)))
    return 0


def cmd_dot(args: argparse.Namespace) -> int:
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


def _positive(kind: Callable[[str], float | int]) -> Callable[[str], Any]:
    """A finite, positive number (``nan``, ``inf``, 0 and negatives are refused: exit 2)."""
    def parse(text: str) -> float | int:
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
        if not math.isfinite(value) or value <= 0:
            raise argparse.ArgumentTypeError(f"must be a finite positive number: {text!r}")
        return value

    return parse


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
    p.add_argument("--optimal", action="store_true",
                   help="find the time-optimal trace (with dfs or astar); without it, stop at the first goal found")
    p.add_argument("--algorithm", choices=ALGORITHMS,
                   help="search algorithm (default: bfs, or astar with --optimal; bfs cannot prove optimality)")
    p.add_argument("--json", action="store_true", help="print the result as JSON (docs/json.md)")
    p.add_argument("--trace-out", metavar="FILE", help="also write the JSON result to FILE")
    p.add_argument("--timeout", type=_positive(float), metavar="S", help="stop after S seconds (exit 3)")
    p.add_argument("--max-states", type=_positive(int), metavar="N",
                   help="stop after N stored states (exit 3)")
    p.set_defaults(run=cmd_check)

    p = sub.add_parser("fmt", help="pretty-print a model")
    p.add_argument("model", help="the .swa model file")
    p.set_defaults(run=cmd_fmt)

    p = sub.add_parser("dot", help="draw the automata with Graphviz")
    p.add_argument("model", help="the .swa model file")
    p.add_argument("-o", "--output", metavar="FILE",
                   help="write FILE.dot, FILE.svg or FILE.png instead of printing")
    p.set_defaults(run=cmd_dot)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.run(args)
    except ModelError as exc:
        for d in exc.diagnostics:
            print(d, file=sys.stderr)
        return EXIT_BAD_INPUT
    except UsageError as exc:
        print(exc, file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("swa: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader (e.g. `| head`) went away: stop quietly, as a killed-by-SIGPIPE program would.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    except Exception as exc:  # noqa: BLE001 -- any other exception is a bug: exit 70, never 0/1
        if args.debug:
            traceback.print_exc()
        detail = str(exc).splitlines()[0] if str(exc) else ""
        print(f"swa: internal error: {type(exc).__name__}{': ' + detail if detail else ''} "
              f"(a bug of swa{'' if args.debug else '; rerun with --debug for the traceback'})", file=sys.stderr)
        return EXIT_INTERNAL


if __name__ == "__main__":
    sys.exit(main())
