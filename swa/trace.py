"""Timed traces: building them from a search's actions, and replaying them independently.

:func:`replay` re-executes a trace against the semantics written again, directly on the model
and without sharing code with :mod:`swa.semantics`, exactly: every value is an integer count of
``1 / unit``, a common denominator of the model's constants and the trace's delays and times that
it computes itself. Every trace the checker returns goes through it; a trace that does not
replay is a bug (:class:`TraceError`).
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from math import lcm

from swa.model import Edge, Model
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


class _Decoder:
    """Search states as :class:`Step` values: exact times and clock values, each distinct value one
    shared :class:`~fractions.Fraction` (a trace repeats few values many times)."""

    def __init__(self, sem: Semantics) -> None:
        self.sem = sem
        self.values: dict[int, Fraction] = {}

    def fraction(self, v: int) -> Fraction:
        f = self.values.get(v)
        if f is None:
            f = self.values[v] = self.sem.fraction(v)
        return f

    def step(self, state, t: int, delay: int, moves: tuple[Move, ...]) -> Step:
        sem, fraction = self.sem, self.fraction
        locs, vals, chans = state
        return Step(
            delay=fraction(delay),
            time=fraction(t),
            moves=moves,
            locations={p.name: names[li] for p, names, li in zip(sem.processes, sem.location_names, locs, strict=True)},
            clocks={c: fraction(v) for c, v in zip(sem.clocks, vals, strict=True)},
            channels={ch.name: tuple(ch.symbols[s] for s in q) for ch, q in zip(sem.channels, chans, strict=True)},
        )


def _label(edge: Edge) -> str | None:
    return None if edge.sync is None else edge.sync.label + ("!" if edge.sync.send else "?")


def realize(model: Model, actions: tuple[Action, ...]) -> tuple[Step, tuple[Step, ...]]:
    """The initial state, and the actions re-run from it without extrapolation (one
    :class:`~swa.semantics.Semantics` for both), merging delays into the next discrete step."""
    sem = Semantics(model, extrapolate=False, compiled=False)  # the Python successors: a few hundred steps
    decode = _Decoder(sem)
    state, t, pending = sem.initial(), 0, 0
    initial = decode.step(state, 0, 0, ())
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
        steps.append(decode.step(state, t, pending, moves))
        pending = 0
    if pending:
        raise TraceError("trace ends with a delay")
    return initial, tuple(steps)


# --- independent replay ---------------------------------------------------------------------

Key = tuple[str, str]
"""(process, location) by name."""


class _Tables:
    """The model read again for :func:`replay`, by process and location name, every constant an
    integer count of ``1 / unit`` (``unit``: a common denominator of the model's constants and of the
    trace's delays and times, so every value a replay reaches is such a count, exactly)."""

    def __init__(self, model: Model, steps: tuple[Step, ...]) -> None:
        dens = [1]
        for proc in model.processes:
            for loc in proc.locations:
                dens += [a.const.denominator for a in loc.invariant]
            for e in proc.edges:
                dens += [a.const.denominator for a in e.guard] + [r.value.denominator for r in e.resets]
        dens += [v.denominator for step in steps for v in (step.delay, step.time)]
        self.unit = lcm(*dens)
        units = self.units
        self.processes = tuple(p.name for p in model.processes)
        self.urgent: dict[Key, bool] = {}
        self.stopped: dict[Key, tuple[str, ...]] = {}
        self.invariant: dict[Key, tuple[tuple[str, str, int], ...]] = {}
        """(clock, op, constant) of the location's invariant."""
        self.atoms: dict[Key, tuple[tuple[str, int], ...]] = {}
        """(clock, constant) of the location's invariant and of its outgoing edges' guards."""
        self.edges: dict[Key, list[tuple[Edge, str | None, tuple, tuple]]] = {}
        """The location's outgoing edges: (edge, its handshake label, its guard as (clock, op,
        constant), its resets as (clock, value))."""
        for proc in model.processes:
            for loc in proc.locations:
                key = (proc.name, loc.name)
                self.urgent[key], self.stopped[key] = loc.urgent, loc.stopped
                self.invariant[key] = tuple((a.clock, a.op, units(a.const)) for a in loc.invariant)
                self.edges[key] = []
            for e in proc.edges:
                guard = tuple((a.clock, a.op, units(a.const)) for a in e.guard)
                resets = tuple((r.clock, units(r.value)) for r in e.resets)
                self.edges[proc.name, e.source].append((e, _label(e), guard, resets))
            for loc in proc.locations:
                key = (proc.name, loc.name)
                self.atoms[key] = tuple((x, c) for x, _, c in self.invariant[key]) + tuple(
                    (x, c) for _, _, guard, _ in self.edges[key] for x, _, c in guard)

    def units(self, value: Fraction) -> int:
        """``value * unit`` for a value whose denominator divides ``unit``."""
        return value.numerator * (self.unit // value.denominator)

    def clocks(self, clocks: dict[str, Fraction]) -> dict[str, int | None]:
        """Recorded clock values as counts of ``1 / unit`` (None: not a multiple of it, so unequal to
        every value a replay reaches)."""
        out: dict[str, int | None] = {}
        for c, v in clocks.items():
            q, r = divmod(self.unit, v.denominator)
            out[c] = None if r else v.numerator * q
        return out

    def stopped_in(self, locs: dict[str, str]) -> set[str]:
        return {c for p in self.processes for c in self.stopped[p, locs[p]]}

    def next_event(self, locs: dict[str, str], clocks: dict[str, int]) -> int | None:
        """Smallest positive delay at which an atom of a current location changes truth value."""
        stopped = set()
        for p in self.processes:
            if self.urgent[p, locs[p]]:
                return None
            stopped.update(self.stopped[p, locs[p]])
        best = None
        for p in self.processes:
            key = (p, locs[p])
            for x, c in self.atoms[key]:
                if x not in stopped and c - clocks[x] > 0 and (best is None or c - clocks[x] < best):
                    best = c - clocks[x]
            for x, _, c in self.invariant[key]:
                if x not in stopped and clocks[x] >= c:
                    return None
        return best


def _holds(op: str, v: int, const: int) -> bool:
    if op == "==":
        return v == const
    if op == "<=":
        return v <= const
    return v >= const


def replay(model: Model, steps: tuple[Step, ...], initial: Step | None = None) -> None:
    """Raise :class:`TraceError` unless every step is a legal successor of the previous state."""
    m = _Tables(model, steps)
    locs = {p.name: p.initial.name for p in model.processes}
    clocks = {c: 0 for c in model.all_clocks}
    chans: dict[str, tuple[str, ...]] = {ch.name: () for ch in model.channels}
    capacity = {ch.name: ch.capacity for ch in model.channels}
    now = 0
    if initial is not None and (initial.locations, m.clocks(initial.clocks), initial.channels) != (locs, clocks, chans):
        raise TraceError("initial state differs from the model's")
    for i, step in enumerate(steps):
        left = m.units(step.delay)
        while left > 0:
            d = m.next_event(locs, clocks)
            if d is None or d > left:
                raise TraceError(f"step {i}: delay {step.delay} does not end at an event point")
            stopped = m.stopped_in(locs)
            clocks = {c: v if c in stopped else v + d for c, v in clocks.items()}
            left -= d
            now += d
        if now != m.units(step.time):
            raise TraceError(f"step {i}: time {step.time} != {Fraction(now, m.unit)}")
        recorded = (step.locations, m.clocks(step.clocks), step.channels)
        locs, clocks, chans = _fire(m, i, step, recorded, locs, clocks, chans, capacity)
        if (locs, clocks, chans) != recorded:
            raise TraceError(f"step {i}: recorded state differs from the replayed one")


def _fire(m: _Tables, i, step, recorded, locs, clocks, chans, capacity):
    if len(step.moves) == 2:
        a, b = step.moves
        if not (a.label and b.label and a.label[:-1] == b.label[:-1] and {a.label[-1], b.label[-1]} == {"!", "?"}
                and a.process != b.process):
            raise TraceError(f"step {i}: two moves that are not a handshake")
    elif len(step.moves) != 1 or step.moves[0].label is not None:
        raise TraceError(f"step {i}: a single move must carry no handshake label")
    # try every matching edge combination; one must give the recorded state
    options = [[e for e in m.edges.get((mv.process, mv.source), ())
                if mv.source == locs[mv.process] and e[0].target == mv.target and e[1] == mv.label]
               for mv in step.moves]
    combos = [[e] for e in options[0]] if len(options) == 1 else [[e, f] for e in options[0] for f in options[1]]
    for combo in combos:
        result = _apply(m, combo, [mv.process for mv in step.moves], locs, clocks, chans, capacity)
        if result is not None and result == recorded:
            return result
    raise TraceError(f"step {i}: no enabled edge gives the recorded state for {step.moves}")


def _apply(m: _Tables, edges, procs, locs, clocks, chans, capacity):
    for _, _, guard, _ in edges:
        if not all(_holds(op, clocks[x], c) for x, op, c in guard):
            return None
    chans = dict(chans)
    clocks = dict(clocks)
    locs = dict(locs)
    for (e, _, _, resets), p in zip(edges, procs, strict=True):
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
        for x, value in resets:
            clocks[x] = value
        locs[p] = e.target
    for p in m.processes:
        if not all(_holds(op, clocks[x], c) for x, op, c in m.invariant[p, locs[p]]):
            return None
    return locs, clocks, chans
