"""Clock dominance: a state whose activities started no later dominates (static class below).

The searches store every state with the earliest time it was reached; a state reached no earlier
with equal locations, channels and clocks is *dominated* (:class:`TimeStore`). This module adds a
stronger relation, in the spirit of Abdeddaïm and Maler's domination test for job shops (CAV
2001), for networks that a static analysis puts in the **left-shift class**:

1. every clock used by the network is local: the guards, invariants, resets and ``stop``s of one
   process only mention it;
2. no location is urgent;
3. every location of every process is *passive* (every clock of the process is stopped there) or
   *timed*: exactly one clock ``x`` of the process runs there, the invariant has ``x <= d``, and
   every outgoing edge has a guard that holds at ``x == d`` and nowhere below (``x >= d`` or
   ``x == d``; other atoms of the guard on ``x`` true at ``d``, none on other clocks) - the
   process leaves a timed location exactly ``d`` after it would have ``x == 0``;
4. an edge leaving a timed location has no channel operation, the invariant of its target holds
   after it whatever happened before (every atom on a clock it resets to a value that satisfies
   it, or on ``x``, satisfied by ``d``), and a handshake only as the release of a *lease*: a
   verified mutually exclusive resource ``R`` (:mod:`swa.resources`) with one held location
   ``h``, no clocks, no channel operations, no edge from ``h`` to ``h``, every edge with the
   complementary label belonging to ``R`` and starting in ``h``, and the timed location among
   the process's holding locations;
5. no goal atom names a timed location; every timed location has an outgoing edge;
6. the location graph of every process is acyclic, except the leases' (whose every edge
   handshakes with acyclic processes), so every discrete step moves an acyclic process forward.

**Relation.** ``(L, v, C)`` reached at ``t`` dominates ``(L, v', C)`` reached at ``t'`` when
``t <= t'``, every stopped clock has the same value, and every running clock (the ``x`` of a
timed location) started no later: ``t - v(x) <= t' - v'(x)``.

**Soundness** (within the engine's event-driven semantics, docs/design.md). Take a run from the
dominated state to a goal state and its discrete events; each event keeps its processes'
order, its channels' order and its handshake partner. Schedule the same events from the
dominating state: an event of a timed location at ``(entry time) + d - (x at entry)`` (for the
activities under way: ``t + d - v(x) <= t' + d - v'(x)``), every other event as soon as its
predecessors (same process, partner, channel) have happened, or at ``t``. By induction along
that order every event is scheduled no later than in the given run, and every process sees
the same clock values at each of its events (passive events read stopped clocks; timed ones
fire at ``x == d``; resets are constants). The schedule is a run of the event-driven semantics:
guards and invariants hold (same local values), channels hold the same words at each
operation, the partner of a lease release is ready (``R`` is held by exactly the releasing
process, condition 4, and moves only with its holder), and each scheduled instant is an event
point (a timed location's ``x == d``) or the instant of an earlier event, so the delays between
them are delays to event points; no delay is blocked (no urgency; the only tight invariants are
those of scheduled timed events). Timed events of activities that the given run had not ended
before its goal may fall inside the new schedule: they are enabled whenever they are due
(conditions 3 and 4) and touch nothing another event reads but the lease, which the given run
leaves held to the end; no goal atom is a timed location (condition 5), so the goal state still
occurs, no later. Hence the optimum from the dominating state is no later: pruning the
dominated state keeps the optimum, and the searches' cut is as in the paper. A network outside
the class gets the time dominance only (:func:`left_shift_class` says why).

**Search.** A state dominates its own delay successor (same starts, later time), whose
exploration is the way forward, so the stores apply the relation only to states reached by a
discrete step; delay successors get the time dominance (same state, no earlier), which is a
one-step simulation. Pruning is then exact, by induction on ``(M, k)``: ``M`` the longest
number of discrete steps left to the acyclic processes (condition 6; equal for states with the
same locations, and smaller after every discrete step), ``k`` the delays before the next
discrete step of a run. A pruned state has an explored dominating one (the stores keep a
Pareto front; an entry dropped from it is dominated by the one that replaced it); the replay
of the pruned state's run from there starts with a discrete step (``M`` drops) or a delay
(``k`` drops; a delay successor is pruned only by an equal state reached earlier, whose future
is the same).
"""

from __future__ import annotations

from dataclasses import dataclass
from operator import itemgetter, le

from swa.resources import resources
from swa.semantics import Semantics, State


class TimeStore:
    """The states met so far with the earliest time of each: ``(L, v, C)`` at ``t`` covers itself
    at any ``t' >= t``."""

    relation = "time"

    def __init__(self) -> None:
        self.times: dict[State, int] = {}

    def covers(self, state: State, t: int, discrete: bool = True) -> bool:
        """Whether a stored state dominates ``state`` at ``t`` (reached by a discrete step or a delay)."""
        old = self.times.get(state)
        return old is not None and old <= t

    def add(self, state: State, t: int, discrete: bool = True) -> None:
        self.times[state] = t

    def current(self, state: State, t: int) -> bool:
        """Whether ``state`` at ``t`` is still stored (not superseded by an earlier arrival)."""
        return self.times.get(state) == t

    def containers(self) -> object:
        """What the store holds (for :func:`swa.memory.deep_size`)."""
        return self.times

    def __len__(self) -> int:
        return len(self.times)


class ClockStore:
    """Pareto sets of ``(t, start times of the running clocks)`` per locations, channels and
    stopped clocks (the relation of the module docstring)."""

    relation = "clock"

    def __init__(self, sem: Semantics, used: frozenset[int]) -> None:
        self.sem = sem
        self.used = used
        self.buckets: dict[tuple, list[tuple[int, tuple[int, ...], State, bool]]] = {}
        self.live: dict[State, int] = {}
        self._split: dict[tuple[int, ...], tuple] = {}

    def _parts(self, state: State, t: int) -> tuple[tuple, tuple[int, ...]]:
        """The bucket of ``state`` (locations, channels, stopped clocks) and its start times."""
        locs, vals, chans = state
        split = self._split.get(locs)
        if split is None:
            running = self.sem.running(locs)
            split = self._split[locs] = (_getter([i for i, r in enumerate(running) if not r and i in self.used]),
                                         _getter([i for i, r in enumerate(running) if r and i in self.used]))
        stopped, started = split
        return (locs, chans, stopped(vals)), tuple([t - v for v in started(vals)])

    def covers(self, state: State, t: int, discrete: bool = True) -> bool:
        """Time dominance for every state; the clock relation only for a state reached by a
        discrete step (a delay successor is dominated by its own predecessor: see the module
        docstring, "Search")."""
        key, starts = self._parts(state, t)
        for t0, starts0, old, _ in self.buckets.get(key, ()):
            if t0 <= t and (old == state or discrete and all(map(le, starts0, starts))):
                return True
        return False

    def add(self, state: State, t: int, discrete: bool = True) -> None:
        """Store ``state`` at ``t``, dropping the entries it dominates (under the rule of :meth:`covers`)."""
        key, starts = self._parts(state, t)
        kept = []
        for entry in self.buckets.get(key, ()):
            t0, starts0, old, old_discrete = entry
            if t <= t0 and (old == state or old_discrete and all(map(le, starts, starts0))):
                if self.live.get(old) == t0:
                    del self.live[old]
            else:
                kept.append(entry)
        kept.append((t, starts, state, discrete))
        self.buckets[key] = kept
        self.live[state] = t

    def current(self, state: State, t: int) -> bool:
        return self.live.get(state) == t

    def containers(self) -> object:
        """What the store holds (for :func:`swa.memory.deep_size`)."""
        return self.buckets, self.live

    def __len__(self) -> int:
        return len(self.live)


def _getter(indices: list[int]):
    """``vals -> tuple(vals[i] for i in indices)``, fast."""
    if not indices:
        return lambda vals: ()
    if len(indices) == 1:
        i = indices[0]
        return lambda vals: (vals[i],)
    return itemgetter(*indices)


@dataclass(frozen=True)
class ClassCheck:
    """Whether the network is in the left-shift class; ``reason`` says which condition fails."""

    member: bool
    reason: str
    used: frozenset[int] = frozenset()
    """The clocks some guard, invariant, reset or ``stop`` mentions (the others never matter)."""


def left_shift_class(sem: Semantics, goal: tuple[tuple[int, int], ...]) -> ClassCheck:
    """The static analysis of the module docstring (conditions 1 to 6)."""
    n = len(sem.processes)
    names = [p.name for p in sem.processes]
    users: dict[int, set[int]] = {}
    for p in range(n):
        for loc, inv in enumerate(sem.invariant[p]):
            for x, _ in inv:
                users.setdefault(x, set()).add(p)
            for x in sem.stopped[p][loc]:
                users.setdefault(x, set()).add(p)
        for e in sem.edges[p]:
            for x, _, _ in e.guard:
                users.setdefault(x, set()).add(p)
            for x, _ in e.resets:
                users.setdefault(x, set()).add(p)
    for x, ps in users.items():
        if len(ps) > 1:
            return ClassCheck(False, f"clock {sem.clocks[x]} is used by several processes")
    own = [sorted(x for x, ps in users.items() if p in ps) for p in range(n)]
    if any(u for us in sem.urgent for u in us):
        return ClassCheck(False, "a location is urgent")
    leases = {r.process: r for r in resources(sem) if len(r.held) == 1 and _clockless(sem, r)}
    timed: dict[tuple[int, int], tuple[int, int]] = {}
    for p in range(n):
        for loc in range(len(sem.location_names[p])):
            where = f"{names[p]}.{sem.location_names[p][loc]}"
            running = [x for x in own[p] if x not in sem.stopped[p][loc]]
            if not running:
                continue
            if len(running) > 1:
                return ClassCheck(False, f"{where}: several clocks run")
            x = running[0]
            bounds = [c for y, c in sem.invariant[p][loc] if y == x]
            if not bounds:
                return ClassCheck(False, f"{where}: its running clock has no invariant")
            timed[(p, loc)] = (x, min(bounds))
    for (p, loc), (x, d) in timed.items():
        where = f"{names[p]}.{sem.location_names[p][loc]}"
        out = [e for e in sem.edges[p] if sem.edge_source[p][e.index] == loc]
        if not out:
            return ClassCheck(False, f"{where}: a timed location without an outgoing edge")
        if (p, loc) in goal:
            return ClassCheck(False, f"{where}: a goal atom names a timed location")
        for e in out:
            if any(y != x for y, _, _ in e.guard):
                return ClassCheck(False, f"{where}: an edge out of it reads another clock")
            if not e.guard or not all(lo <= d <= hi for _, lo, hi in e.guard) or max(lo for _, lo, _ in e.guard) < d:
                return ClassCheck(False, f"{where}: an edge out of it may leave before x == {sem.fraction(d)}")
            if e.ops:
                return ClassCheck(False, f"{where}: an edge out of it uses a channel")
            after = dict(e.resets)
            for y, c in sem.invariant[p][e.target]:
                value = after.get(y, d if y == x else None)
                if value is None or value > c:
                    return ClassCheck(False, f"{where}: the invariant of {sem.location_names[p][e.target]} "
                                             "may fail after an edge out of it")
            if e.label >= 0 and not _lease_release(sem, leases, p, loc, e):
                return ClassCheck(False, f"{where}: a handshake out of it that is no lease release")
    cyclic = {p for p in range(n) if _has_cycle(sem, p)}
    for r in cyclic:
        if r not in leases or not _clockless(sem, leases[r]) or any(
                q in cyclic for f in sem.edges[r] for q in range(n) if q != r
                for g in sem.edges[q] if g.label == f.label and g.send != f.send):
            return ClassCheck(False, f"{names[r]}: its locations form a cycle "
                                     "(and it is no lease of acyclic processes)")
    return ClassCheck(True, "left-shift class", frozenset(users))


def _lease_release(sem: Semantics, leases: dict, p: int, loc: int, e) -> bool:
    """Condition 4's lease: the complementary edges all belong to one resource, from its held location."""
    partners = [(q, f) for q in range(len(sem.processes)) if q != p for f in sem.edges[q]
                if f.label == e.label and f.send != e.send]
    owners = {q for q, _ in partners}
    if len(owners) != 1:
        return False
    r = owners.pop()
    res = leases.get(r)
    if res is None or loc not in dict(res.holders).get(p, frozenset()):
        return False
    (h,) = res.held
    return _clockless(sem, res) and all(sem.edge_source[r][f.index] == h for _, f in partners)


def _clockless(sem: Semantics, res) -> bool:
    """A resource with one held location ``h``, no guards, resets, invariants, channel
    operations, and no edge from ``h`` to ``h``: it only moves with its holder (condition 4)."""
    r = res.process
    (h,) = res.held
    edges = sem.edges[r]
    if any(f.guard or f.resets or f.ops for f in edges) or any(sem.invariant[r]):
        return False
    return not any(sem.edge_source[r][f.index] == h and f.target == h for f in edges)


def _has_cycle(sem: Semantics, p: int) -> bool:
    """Whether the location graph of process ``p`` has a cycle (a self-loop included)."""
    succ: dict[int, set[int]] = {}
    for e in sem.edges[p]:
        succ.setdefault(sem.edge_source[p][e.index], set()).add(e.target)
    state = dict.fromkeys(range(len(sem.location_names[p])), 0)  # 0 new, 1 on the path, 2 done
    for root in state:
        if state[root]:
            continue
        stack = [(root, iter(succ.get(root, ())))]
        state[root] = 1
        while stack:
            node, it = stack[-1]
            nxt = next(it, None)
            if nxt is None:
                state[node] = 2
                stack.pop()
            elif state[nxt] == 1:
                return True
            elif state[nxt] == 0:
                state[nxt] = 1
                stack.append((nxt, iter(succ.get(nxt, ()))))
    return False


def store_for(sem: Semantics, goal: tuple[tuple[int, int], ...],
              clock_dominance: bool = True) -> TimeStore | ClockStore:
    """The strongest sound store for ``sem``: :class:`ClockStore` in the left-shift class. With the
    compiled core (``sem.core``) and clocks extrapolated below int64, its packed-key counterpart
    (``swa._core.ClockStore``, ``swa._core.TimeStore``: the same decisions)."""
    member = left_shift_class(sem, goal) if clock_dominance else None
    packer = sem.core.packer_for(sem) if sem.core else None
    if member is not None and member.member:
        return ClockStore(sem, member.used) if packer is None else sem.core.ClockStore(sem, member.used, packer)
    return TimeStore() if packer is None else sem.core.TimeStore(packer)


__all__ = ["ClassCheck", "ClockStore", "TimeStore", "left_shift_class", "store_for"]
