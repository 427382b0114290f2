"""Turn a :class:`swa.check.Result` into the JSON document (docs/json.md) or human-readable text.

Pure functions: no printing, no files. Times, delays and clock values are exact rationals
written as strings (``"55"``, ``"212/5"``), never floats, except the convenience ``time_float``.
"""

from __future__ import annotations

from fractions import Fraction
from typing import Any

from swa.check import Result, Stats
from swa.model import GoalAtom, Model
from swa.trace import Step


def exact(value: Fraction) -> str:
    """An exact rational as a string: ``"55"``, ``"212/5"``."""
    return str(Fraction(value))


def readable(value: Fraction) -> str:
    """An exact rational, with its decimal value when it is not an integer: ``"212/5 (42.4)"``."""
    value = Fraction(value)
    if value.denominator == 1:
        return str(value.numerator)
    return f"{value} ({float(value):.6g})"


def goal_text(goal: tuple[GoalAtom, ...]) -> str:
    """``"P.a && Q.b"``."""
    return " && ".join(f"{a.process}.{a.location}" for a in goal)


def _state(step: Step) -> dict[str, Any]:
    return {
        "locations": dict(step.locations),
        "clocks": {c: exact(v) for c, v in step.clocks.items()},
        "channels": {q: list(content) for q, content in step.channels.items()},
    }


def _step(step: Step) -> dict[str, Any]:
    moves = [
        {"process": m.process, "source": m.source, "target": m.target, "label": m.label}
        for m in step.moves
    ]
    return {"delay": exact(step.delay), "time": exact(step.time), "transition": moves, **_state(step)}


def _stats(stats: Stats) -> dict[str, Any]:
    return {
        "algorithm": stats.algorithm,
        "states_explored": stats.states_explored,
        "states_stored": stats.states_stored,
        "dominance": stats.dominance,
        "seconds": round(stats.seconds, 6),
    }


def to_json(result: Result) -> dict[str, Any]:
    """The ``--json`` document of a result (the contract of docs/json.md)."""
    return {
        "model": result.model.name,
        "goal": goal_text(result.goal),
        "status": result.status,
        "reachable": result.reachable,
        "optimal": result.optimal,
        "time": None if result.time is None else exact(result.time),
        "time_float": None if result.time is None else float(result.time),
        "limit": result.limit,
        "below": None if result.below is None else exact(result.below),
        "lower_bound": None if result.lower_bound is None else exact(result.lower_bound),
        "initial": _state(result.initial),
        "trace": [_step(s) for s in result.trace],
        "stats": _stats(result.stats),
    }


def unfinished_json(model: Model | None, goal: tuple[GoalAtom, ...] | None) -> dict[str, Any]:
    """The ``--json`` document when the time limit rang before the search gave a result (while the
    model was read, checked or compiled): the keys of :func:`to_json`, ``model``, ``goal`` (when
    known), ``initial`` and ``stats`` null."""
    return {
        "model": None if model is None else model.name,
        "goal": None if goal is None else goal_text(goal),
        "status": "limit",
        "reachable": None,
        "optimal": False,
        "time": None,
        "time_float": None,
        "limit": "timeout",
        "below": None,
        "lower_bound": None,
        "initial": None,
        "trace": [],
        "stats": None,
    }


def unfinished_text(model: Model | None, goal: tuple[GoalAtom, ...] | None, seconds: float) -> str:
    """The human report of the same case."""
    head = [] if model is None or goal is None else [f"model {model.name}, goal {goal_text(goal)}"]
    what = "reading the model" if model is None else "the search"
    return "\n".join(head + [f"LIMIT (timeout): {seconds:g} s ran out before {what} ended, "
                             "reachability unknown"]) + "\n"


def verdict(result: Result) -> str:
    """The first line of the human report."""
    if result.status == "reached":
        how = "proven optimal" if result.optimal else "not proven optimal (the first goal found; see --optimal)"
        return f"REACHED at time {readable(result.time)}, {how}"
    if result.status == "unreachable" and result.below is not None:
        return f"UNREACHABLE BEFORE {readable(result.below)} (proved: no goal state is reached before that time)"
    if result.status == "unreachable":
        return "UNREACHABLE (proved: the state space was exhausted)"
    lower = "" if result.lower_bound is None else f"; no goal before {readable(result.lower_bound)} (proved)"
    if result.time is not None:
        return f"LIMIT ({result.limit}): best time found {readable(result.time)}, not proven optimal{lower}"
    return f"LIMIT ({result.limit}): no goal state found, reachability unknown{lower}"


def _move(step: Step) -> str:
    parts = []
    for m in step.moves:
        label = f" [{m.label}]" if m.label else ""
        parts.append(f"{m.process}: {m.source} -> {m.target}{label}")
    return ", ".join(parts)


def _valuation(step: Step) -> str:
    clocks = " ".join(f"{c}={v}" for c, v in step.clocks.items())
    channels = " ".join(f"{q}=[{','.join(content)}]" for q, content in step.channels.items())
    return "  ".join(s for s in (clocks, channels) if s)


def trace_lines(result: Result) -> list[str]:
    """One line per step: time, delay, the moving process(es), then clocks and channels after it."""
    rows = [(exact(s.time), exact(s.delay), _move(s), _valuation(s)) for s in result.trace]
    tw = max([len("time")] + [len(r[0]) for r in rows])
    dw = max([len("delay")] + [len(r[1]) for r in rows])
    mw = max([len("(initial)")] + [len(r[2]) for r in rows])
    lines = [f"  {'time':>{tw}}  {'delay':>{dw}}  {'move':<{mw}}  clocks/channels after"]
    lines.append(f"  {'0':>{tw}}  {'':>{dw}}  {'(initial)':<{mw}}  {_valuation(result.initial)}".rstrip())
    lines += [f"  {t:>{tw}}  {d:>{dw}}  {m:<{mw}}  {v}".rstrip() for t, d, m, v in rows]
    return lines


def stats_line(stats: Stats, precision: int = 3) -> str:
    """``algorithm: N states explored, M stored, S s, R states/s`` (also the live progress line)."""
    return (
        f"{stats.algorithm}: {stats.states_explored:,} states explored, {stats.states_stored:,} stored, "
        f"{stats.seconds:.{precision}f} s, {stats.states_per_second:,.0f} states/s"
    )


def to_text(result: Result) -> str:
    """The human report: verdict, trace (when there is one), statistics."""
    lines = [f"model {result.model.name}, goal {goal_text(result.goal)}", verdict(result)]
    if result.trace or result.status == "reached" or result.time is not None:
        n = len(result.trace)
        lines.append(f"trace ({n} step{'' if n == 1 else 's'}):")
        lines += trace_lines(result)
    lines.append(f"stats: {stats_line(result.stats)}")
    return "\n".join(lines) + "\n"
