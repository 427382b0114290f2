"""The semantics layer: a model compiled to integer tables, and its successor function.

Every constant is scaled by the common denominator of all constants of the model, so valuations
and global time are plain integers (exact arithmetic, no floats).

Time is **non-lazy** (event-driven, docs/design.md and the paper's appendix B): from a state the
successors are every discrete transition enabled now, plus ONE delay to the next *event point*,
the smallest positive delay at which some atom of a current location (outgoing guard or
invariant) changes truth value. A location of any process marked urgent forbids the delay.

A state is ``(locations, valuation, channels)``; global time is carried beside it, because two
states that differ only in global time are the same state, the later one being dominated.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from fractions import Fraction
from math import inf, lcm
from operator import itemgetter

from swa.model import Model

try:
    import swa._core as core_module
except ImportError:  # a checkout that pip has not built: the pure-Python path runs (docs/benchmarks.md)
    core_module = None

State = tuple[tuple[int, ...], tuple[int, ...], tuple[tuple[int, ...], ...]]
Action = tuple[tuple[int, int], ...] | None
"""A discrete action: ``((process, edge index), ...)`` (two pairs for a handshake); None is a delay."""

INF = inf
"""Larger than every integer: Python compares ``int`` with ``math.inf`` exactly, at any size, so no
fixed-width sentinel can collide with a scaled constant (constants may have 50 digits and the
common denominator of a model is unbounded)."""


@dataclass(frozen=True)
class _Config:
    """Per location vector: enabled-candidate edges and handshake pairs, and what a delay needs."""

    local: tuple
    pairs: tuple
    urgent: bool
    atoms: tuple[tuple[int, int], ...]
    invariants: tuple[tuple[int, int], ...]
    running: tuple[bool, ...]


@dataclass(frozen=True)
class CEdge:
    """A compiled edge; ``guard`` holds ``(clock, low, high)`` triples meaning low <= v <= high."""

    index: int
    target: int
    guard: tuple[tuple[int, int, int], ...]
    ops: tuple[tuple[int, bool, int], ...]
    resets: tuple[tuple[int, int], ...]
    label: int
    send: bool
    resets_shared: bool


def _scale_of(model: Model) -> int:
    dens = [1]
    for proc in model.processes:
        for loc in proc.locations:
            dens += [a.const.denominator for a in loc.invariant]
        for e in proc.edges:
            dens += [a.const.denominator for a in e.guard]
            dens += [r.value.denominator for r in e.resets]
    for bound in model.remaining:
        dens += [t.const.denominator for t in bound.terms] + [bound.offset.denominator]
        dens += [e.term.const.denominator for e in bound.sum]
    return lcm(*dens)


class Semantics:
    """A model compiled for fast exploration. Pure: it never mutates a state.

    ``core`` is the compiled hot path (:mod:`swa._core`) that the bounds, stores and successors
    use where they can, or None (``compiled=False``, or the extension is not built): the
    pure-Python reference then runs everywhere, with the same answers and state counts. With the
    core, and every scaled constant below 2**62, :meth:`successors` is ``swa._core.Successors``'
    (a list instead of a generator: its C loop is too fast for a limit to wait on)."""

    def __init__(self, model: Model, extrapolate: bool = True, compiled: bool = True) -> None:
        self.model = model
        self.core = core_module if compiled else None
        self.scale = _scale_of(model)
        self.clocks = model.all_clocks
        cidx = {c: i for i, c in enumerate(self.clocks)}
        self.clock_index = cidx
        self.channels = model.channels
        self.capacity = tuple(ch.capacity for ch in model.channels)
        chidx = {ch.name: i for i, ch in enumerate(model.channels)}
        self.symbols = tuple(ch.symbols for ch in model.channels)
        symidx = [{s: i for i, s in enumerate(ch.symbols)} for ch in model.channels]
        self.events = model.events
        evidx = {e: i for i, e in enumerate(model.events)}
        self.processes = model.processes
        self.location_names = tuple(tuple(loc.name for loc in p.locations) for p in model.processes)
        self.location_index = [{n: i for i, n in enumerate(names)} for names in self.location_names]
        self.max_const = self._max_constants(cidx) if extrapolate else (INF,) * len(self.clocks)
        units = self.units

        inv_users: dict[int, set[int]] = {}
        for pi, proc in enumerate(model.processes):
            for loc in proc.locations:
                for a in loc.invariant:
                    inv_users.setdefault(cidx[a.clock], set()).add(pi)

        self.stopped: list[tuple[tuple[int, ...], ...]] = []
        self.invariant: list[tuple[tuple[tuple[int, int], ...], ...]] = []
        self.urgent: list[tuple[bool, ...]] = []
        self.local_edges: list[tuple[tuple[CEdge, ...], ...]] = []
        self.sync_edges: list[tuple[tuple[CEdge, ...], ...]] = []
        self.atoms: list[tuple[tuple[tuple[int, int], ...], ...]] = []
        self.edges: list[tuple[CEdge, ...]] = []
        """Per process, its compiled edges by index in the model."""
        self.edge_source: list[tuple[int, ...]] = []
        for pi, proc in enumerate(model.processes):
            lidx = self.location_index[pi]
            self.stopped.append(tuple(tuple(cidx[c] for c in loc.stopped) for loc in proc.locations))
            self.invariant.append(
                tuple(tuple((cidx[a.clock], units(a.const)) for a in loc.invariant) for loc in proc.locations)
            )
            self.urgent.append(tuple(loc.urgent for loc in proc.locations))
            local: list[list[CEdge]] = [[] for _ in proc.locations]
            synced: list[list[CEdge]] = [[] for _ in proc.locations]
            atoms: list[set[tuple[int, int]]] = [
                set(invariant) for invariant in self.invariant[pi]
            ]
            for ei, e in enumerate(proc.edges):
                src = lidx[e.source]
                resets = tuple((cidx[r.clock], self._cap(cidx[r.clock], units(r.value))) for r in e.resets)
                # a reset of a clock that another process's invariants read must re-check those
                shared = any(inv_users.get(x, set()) - {pi} for x, _ in resets)
                ce = CEdge(
                    index=ei,
                    target=lidx[e.target],
                    guard=tuple(_interval(cidx[a.clock], a.op, units(a.const)) for a in e.guard),
                    ops=tuple((chidx[o.channel], o.push, symidx[chidx[o.channel]][o.symbol]) for o in e.channel_ops),
                    resets=resets,
                    label=evidx[e.sync.label] if e.sync else -1,
                    send=bool(e.sync and e.sync.send),
                    resets_shared=shared,
                )
                (synced if e.sync else local)[src].append(ce)
                atoms[src].update((cidx[a.clock], units(a.const)) for a in e.guard)
            self.local_edges.append(tuple(tuple(es) for es in local))
            self.edges.append(tuple(sorted((e for es in local + synced for e in es), key=lambda e: e.index)))
            self.edge_source.append(tuple(lidx[e.source] for e in proc.edges))
            self.sync_edges.append(tuple(tuple(es) for es in synced))
            self.atoms.append(tuple(tuple(sorted(s)) for s in atoms))
        self._configs: dict[tuple[int, ...], _Config] = {}
        compiled_successors = self.core.successors_for(self) if self.core else None
        if compiled_successors is not None:  # the same successors, in the same order, on int64 values
            self.successors = compiled_successors.successors
            self.running = compiled_successors.running

    # -- extrapolation -------------------------------------------------------------------
    def _max_constants(self, cidx: dict[str, int]) -> tuple[int, ...]:
        """Largest constant each clock is compared with (guards, invariants, declared bound)."""
        best = [0] * len(self.clocks)
        units = self.units

        def see(clock: str, const: Fraction) -> None:
            i = cidx[clock]
            best[i] = max(best[i], units(const))

        for proc in self.model.processes:
            for loc in proc.locations:
                for a in loc.invariant:
                    see(a.clock, a.const)
            for e in proc.edges:
                for a in e.guard:
                    see(a.clock, a.const)
        for bound in self.model.remaining:
            for t in bound.terms + tuple(e.term for e in bound.sum):
                if t.clock is not None:
                    see(t.clock, t.const)
        return tuple(best)

    def _cap(self, x: int, v: int) -> int:
        """Extrapolation above the largest constant (soundness: see :meth:`delay`)."""
        m = self.max_const[x]
        return m + 1 if v > m else v

    # -- states --------------------------------------------------------------------------
    def initial(self) -> State:
        locs = tuple(next(i for i, loc in enumerate(p.locations) if loc.initial) for p in self.processes)
        return (locs, (0,) * len(self.clocks), tuple(() for _ in self.channels))

    def invariants_hold(self, locs: tuple[int, ...], vals: tuple[int, ...], procs=None) -> bool:
        inv = self.invariant
        for p in range(len(locs)) if procs is None else procs:
            for x, c in inv[p][locs[p]]:
                if vals[x] > c:
                    return False
        return True

    def running(self, locs: tuple[int, ...]) -> tuple[bool, ...]:
        """Per clock, whether it runs in ``locs`` (no process there stops it)."""
        return self._config(locs).running

    def _config(self, locs: tuple[int, ...]) -> _Config:
        """What depends on the locations only, computed once per location vector."""
        cfg = self._configs.get(locs)
        if cfg is None:
            cfg = self._configs[locs] = self._build_config(locs)
        return cfg

    def _build_config(self, locs: tuple[int, ...]) -> _Config:
        local = tuple((p, e) for p, loc in enumerate(locs) for e in self.local_edges[p][loc])
        senders = [(p, e) for p, loc in enumerate(locs) for e in self.sync_edges[p][loc] if e.send]
        receivers = [(p, e) for p, loc in enumerate(locs) for e in self.sync_edges[p][loc] if not e.send]
        pairs = tuple((p, es, q, er) for p, es in senders for q, er in receivers if p != q and es.label == er.label)
        urgent = any(self.urgent[p][loc] for p, loc in enumerate(locs))
        stopped = {x for p, loc in enumerate(locs) for x in self.stopped[p][loc]}
        atoms = tuple(sorted({(x, c) for p, loc in enumerate(locs) for x, c in self.atoms[p][loc] if x not in stopped}))
        invariants = tuple((x, c) for p, loc in enumerate(locs) for x, c in self.invariant[p][loc] if x not in stopped)
        running = tuple(x not in stopped for x in range(len(self.clocks)))
        return _Config(local, pairs, urgent, atoms, invariants, running)

    def successors(self, state: State) -> Iterator[tuple[Action, State, int]]:
        """Every successor as ``(action, state, delay)``: discrete ones first, then the delay.

        A generator, so that a search can read its clock between two successors of a state
        with very many (``--timeout`` holds whatever the width of the model)."""
        vals = state[1]
        cfg = self._config(state[0])
        for p, e in cfg.local:
            if _guard_ok(e.guard, vals):
                nxt = self._fire(state, ((p, e),))
                if nxt is not None:
                    yield ((p, e.index),), nxt, 0
        for p, es, q, er in cfg.pairs:
            if _guard_ok(es.guard, vals) and _guard_ok(er.guard, vals):
                nxt = self._fire(state, ((p, es), (q, er)))
                if nxt is not None:
                    yield ((p, es.index), (q, er.index)), nxt, 0
        delayed = self._delay(state, cfg)
        if delayed is not None:
            yield None, delayed[0], delayed[1]

    def apply(self, state: State, action: Action) -> tuple[State, int] | None:
        """The successor of ``state`` by ``action`` and its delay, or None when it is not enabled."""
        if action is None:
            return self._delay(state, self._config(state[0]))
        moves = tuple((p, self.edges[p][ei]) for p, ei in action)
        if len(moves) == 2 and not (moves[0][1].label == moves[1][1].label >= 0
                                    and moves[0][1].send != moves[1][1].send):
            return None
        if any(state[0][p] != self.edge_source[p][e.index] or not _guard_ok(e.guard, state[1]) for p, e in moves):
            return None
        nxt = self._fire(state, moves)
        return None if nxt is None else (nxt, 0)

    def _fire(self, state: State, moves: tuple[tuple[int, CEdge], ...]) -> State | None:
        locs, vals, chans = state
        newlocs = list(locs)
        newvals = None
        shared = False
        if any(e.ops for _, e in moves):
            chans = channel_ops(chans, [e.ops for _, e in moves], self.capacity)
            if chans is None:
                return None
        for p, e in moves:
            if e.resets:
                if newvals is None:
                    newvals = list(vals)
                for x, r in e.resets:
                    newvals[x] = r
                shared = shared or e.resets_shared
            newlocs[p] = e.target
        tl = tuple(newlocs)
        tv = vals if newvals is None else tuple(newvals)
        if not self.invariants_hold(tl, tv, None if shared else (p for p, _ in moves)):
            return None
        return (tl, tv, chans)

    def _delay(self, state: State, cfg: _Config) -> tuple[State, int] | None:
        """The delay to the next event point, or None when no positive delay is possible.

        Extrapolation (soundness): a clock value above the largest constant M that the clock is
        ever compared with is replaced by M + 1 (in scaled units). Every guard or invariant atom
        on that clock, and every term ``c - x`` of the declared bound, has the same truth value
        (or, for the bound, a non-positive value) for all values above M, and keeps it while the
        clock grows; a reset overwrites the value. The capped clock yields no event point either
        way (``c - v < 0``), so the successors of both states are the same up to this clock.
        """
        if cfg.urgent:
            return None
        locs, vals, chans = state
        for x, c in cfg.invariants:
            if vals[x] >= c:
                return None
        best = INF
        for x, c in cfg.atoms:
            d = c - vals[x]
            if 0 < d < best:
                best = d
        if best is INF:
            return None
        mc = self.max_const
        newvals = tuple(
            (v + best if v + best <= m else m + 1) if run else v
            for v, run, m in zip(vals, cfg.running, mc, strict=True)
        )
        return (locs, newvals, chans), best

    def goal_test(self, goal: tuple[tuple[int, int], ...]) -> Callable[[tuple[int, ...]], bool]:
        """A fast predicate on location vectors for a compiled goal."""
        if not goal:
            return lambda locs: True
        get = itemgetter(*(p for p, _ in goal))
        want = tuple(loc for _, loc in goal) if len(goal) > 1 else goal[0][1]
        return lambda locs: get(locs) == want

    def compile_goal(self, goal) -> tuple[tuple[int, int], ...]:
        pidx = {p.name: i for i, p in enumerate(self.processes)}
        return tuple((pidx[g.process], self.location_index[pidx[g.process]][g.location]) for g in goal)

    # -- decoding ------------------------------------------------------------------------
    def fraction(self, v: int) -> Fraction:
        return Fraction(v, self.scale)

    def units(self, const: Fraction) -> int:
        """A constant of the model in scaled units: ``const * scale``, an integer because ``scale`` is a
        multiple of every denominator of the model (:func:`_scale_of`); exact, without a Fraction product."""
        return const.numerator * (self.scale // const.denominator)


def channel_ops(chans: tuple[tuple[int, ...], ...], ops: list[tuple[tuple[int, bool, int], ...]],
                capacity: tuple[int, ...]) -> tuple[tuple[int, ...], ...] | None:
    """The channels after the operations ``ops`` of the edges of one step, in order, or None when
    one cannot happen (a push onto a full channel, a pop of another symbol than the head)."""
    out = list(chans)
    for edge_ops in ops:
        for ch, push, sym in edge_ops:
            q = out[ch]
            if push:
                if len(q) >= capacity[ch]:
                    return None
                out[ch] = q + (sym,)
            else:
                if not q or q[0] != sym:
                    return None
                out[ch] = q[1:]
    return tuple(out)


def _interval(x: int, op: str, c: int) -> tuple[int, int, int]:
    """The atom ``x op c`` (``c`` in scaled units) as ``(x, low, high)``."""
    if op == "==":
        return (x, c, c)
    if op == "<=":
        return (x, -1, c)
    return (x, c, INF)


def _guard_ok(guard: tuple[tuple[int, int, int], ...], vals: tuple[int, ...]) -> bool:
    for x, lo, hi in guard:
        v = vals[x]
        if v < lo or v > hi:
            return False
    return True
