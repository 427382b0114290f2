"""Timed traces: building them from a search's actions, and replaying them independently.

:func:`replay` re-executes a trace against the semantics written again, directly on the model
with exact fractions and without sharing code with :mod:`swa.semantics`. Every trace the
checker returns goes through it; a trace that does not replay is a bug (:class:`TraceError`).
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

from swa.model import Atom, Edge, Model
from swa.semantics import Action, Semantics


class TraceError(AssertionError):
    """A trace that is not a run of the model: always a bug of the checker."""


@dataclass(frozen=True)
class Move:
    process: str
    source: str
    target: str
    label: str | None
    """``a!`` / ``a?`` for a handshake, None otherwise."""


@dataclass(frozen=True)
class Step:
    """A delay (possibly 0) followed by a discrete transition, and the state after both."""

    delay: Fraction
    time: Fraction
    moves: tuple[Move, ...]
    locations: dict[str, str]
    clocks: dict[str, Fraction]
    channels: dict[str, tuple[str, ...]]


def _decode(sem: Semantics, state, t: int, delay: int, moves: tuple[Move, ...]) -> Step:
    locs, vals, chans = state
    return Step(
        delay=sem.fraction(delay),
        time=sem.fraction(t),
        moves=moves,
        locations={p.name: names[li] for p, names, li in zip(sem.processes, sem.location_names, locs, strict=True)},
        clocks={c: sem.fraction(v) for c, v in zip(sem.clocks, vals, strict=True)},
        channels={ch.name: tuple(ch.symbols[s] for s in q) for ch, q in zip(sem.channels, chans, strict=True)},
    )


def _label(edge: Edge) -> str | None:
    return None if edge.sync is None else edge.sync.label + ("!" if edge.sync.send else "?")


def initial_step(model: Model) -> Step:
    sem = Semantics(model, extrapolate=False)
    return _decode(sem, sem.initial(), 0, 0, ())


def realize(model: Model, actions: tuple[Action, ...]) -> tuple[Step, ...]:
    """Re-run the actions without extrapolation, merging delays into the next discrete step."""
    sem = Semantics(model, extrapolate=False)
    state, t, pending = sem.initial(), 0, 0
    steps = []
    for action in actions:
        moved = sem.apply(state, action)
        if moved is None:
            raise TraceError(f"action {action} is not enabled after {len(steps)} steps")
        state, d = moved
        t += d
        if action is None:
            pending += d
            continue
        moves = tuple(
            Move(sem.processes[p].name, e.source, e.target, _label(e))
            for p, ei in action
            for e in [sem.processes[p].edges[ei]]
        )
        steps.append(_decode(sem, state, t, pending, moves))
        pending = 0
    if pending:
        raise TraceError("trace ends with a delay")
    return tuple(steps)


# --- independent replay ---------------------------------------------------------------------

def _holds(atom: Atom, v: Fraction) -> bool:
    if atom.op == "==":
        return v == atom.const
    if atom.op == "<=":
        return v <= atom.const
    return v >= atom.const


def _next_event(model: Model, locs: dict[str, str], clocks: dict[str, Fraction]) -> Fraction | None:
    """Smallest positive delay at which an atom of a current location changes truth value."""
    stopped = set()
    for proc in model.processes:
        loc = proc.location(locs[proc.name])
        if loc.urgent:
            return None
        stopped.update(loc.stopped)
    candidates = []
    for proc in model.processes:
        loc = proc.location(locs[proc.name])
        atoms = list(loc.invariant) + [a for e in proc.edges if e.source == loc.name for a in e.guard]
        for a in atoms:
            if a.clock not in stopped and a.const - clocks[a.clock] > 0:
                candidates.append(a.const - clocks[a.clock])
        for a in loc.invariant:
            if a.clock not in stopped and clocks[a.clock] >= a.const:
                return None
    return min(candidates) if candidates else None


def replay(model: Model, steps: tuple[Step, ...], initial: Step | None = None) -> None:
    """Raise :class:`TraceError` unless every step is a legal successor of the previous state."""
    locs = {p.name: p.initial.name for p in model.processes}
    clocks = {c: Fraction(0) for c in model.all_clocks}
    chans: dict[str, tuple[str, ...]] = {ch.name: () for ch in model.channels}
    capacity = {ch.name: ch.capacity for ch in model.channels}
    now = Fraction(0)
    if initial is not None and (initial.locations, initial.clocks, initial.channels) != (locs, clocks, chans):
        raise TraceError("initial state differs from the model's")
    for i, step in enumerate(steps):
        left = step.delay
        while left > 0:
            d = _next_event(model, locs, clocks)
            if d is None or d > left:
                raise TraceError(f"step {i}: delay {step.delay} does not end at an event point")
            stopped = {c for p in model.processes for c in p.location(locs[p.name]).stopped}
            clocks = {c: v if c in stopped else v + d for c, v in clocks.items()}
            left -= d
            now += d
        if now != step.time:
            raise TraceError(f"step {i}: time {step.time} != {now}")
        locs, clocks, chans = _fire(model, i, step, locs, clocks, chans, capacity)
        if (locs, clocks, chans) != (step.locations, step.clocks, step.channels):
            raise TraceError(f"step {i}: recorded state differs from the replayed one")


def _fire(model, i, step, locs, clocks, chans, capacity):
    if len(step.moves) == 2:
        a, b = step.moves
        if not (a.label and b.label and a.label[:-1] == b.label[:-1] and {a.label[-1], b.label[-1]} == {"!", "?"}
                and a.process != b.process):
            raise TraceError(f"step {i}: two moves that are not a handshake")
    elif len(step.moves) != 1 or step.moves[0].label is not None:
        raise TraceError(f"step {i}: a single move must carry no handshake label")
    # try every matching edge combination; one must give the recorded state
    options = [[e for e in model.process(m.process).edges
                if e.source == m.source == locs[m.process] and e.target == m.target and _label(e) == m.label]
               for m in step.moves]
    combos = [[e] for e in options[0]] if len(options) == 1 else [[e, f] for e in options[0] for f in options[1]]
    for combo in combos:
        result = _apply(model, combo, [m.process for m in step.moves], locs, clocks, chans, capacity)
        if result is not None and result == (step.locations, step.clocks, step.channels):
            return result
    raise TraceError(f"step {i}: no enabled edge gives the recorded state for {step.moves}")


def _apply(model, edges, procs, locs, clocks, chans, capacity):
    for e in edges:
        if not all(_holds(a, clocks[a.clock]) for a in e.guard):
            return None
    chans = dict(chans)
    clocks = dict(clocks)
    locs = dict(locs)
    for e, p in zip(edges, procs, strict=True):
        for op in e.channel_ops:
            q = chans[op.channel]
            if op.push:
                if len(q) >= capacity[op.channel]:
                    return None
                chans[op.channel] = q + (op.symbol,)
            else:
                if not q or q[0] != op.symbol:
                    return None
                chans[op.channel] = q[1:]
        for r in e.resets:
            clocks[r.clock] = r.value
        locs[p] = e.target
    for proc in model.processes:
        if not all(_holds(a, clocks[a.clock]) for a in proc.location(locs[proc.name]).invariant):
            return None
    return locs, clocks, chans
