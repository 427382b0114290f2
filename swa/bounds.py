"""Admissible lower bounds on the time still needed to reach the goal (A* and keepExploring).

**Automatic bound** (derived from the model). Take a goal atom ``P.g`` and a clock ``x`` that only
``P`` resets (or nobody does). Every clock runs at rate 0 or 1, so the global time that elapses
is at least the total *increase* of ``x``. Track a *high-water mark* ``m``, a lower bound on the
current value of ``x`` (it is exact right after a reset ``x := r``). Along any run of ``P`` to
``g``, an edge whose guard needs ``x >= c`` (or ``x == c``) with ``c > m`` forces ``x`` to grow by
at least ``c - m`` before it fires, and raises ``m`` to ``c``; a guard ``x <= c`` (or ``x == c``) with
``c < m`` can never fire again before a reset. A reset sets ``m := r`` at no cost. Summing these
increases along a path is a lower bound on the time the path takes: between two resets the
increases telescope to (largest lower bound reached) - (value after the reset), which the clock
must really climb. The minimum over the paths of ``P``'s graph from its current location is found
by Dijkstra on the finite graph of ``(location, m)`` with ``m`` among the constants of ``x``; a
current value between two constants is rounded *up* to the next one (a higher start never
costs more, so the bound stays below the truth). A location from which ``g`` is unreachable in
``P``'s graph gets an infinite bound: the state is pruned. Handshakes, channels and other
processes only remove runs, so the bound holds for the network. The bound of a state is the
maximum over goal atoms and their clocks.

**Declared bounds** (``remaining >= max(c_i - x_i, ...) + c when P in {...}`` in the model) are
trusted; the search uses the largest that applies and the automatic bound, whichever is larger.
"""

from __future__ import annotations

import heapq
from bisect import bisect_left
from collections.abc import Callable

from swa.semantics import INF, Semantics, State

Bound = Callable[[State], float]


def _clock_table(sem: Semantics, p: int, goal_loc: int, x: int | None) -> tuple[list[int], list[list[float]]]:
    """Dijkstra from the goal backwards over ``(location, m)``; returns (marks, cost[loc][mark])."""
    proc = sem.processes[p]
    n_loc = len(proc.locations)
    edges = [e for es in sem.local_edges[p] for e in es] + [e for es in sem.sync_edges[p] for e in es]
    source_of = {}
    for li, es in enumerate(sem.local_edges[p]):
        for e in es:
            source_of[id(e)] = li
    for li, es in enumerate(sem.sync_edges[p]):
        for e in es:
            source_of[id(e)] = li
    marks = {0}
    if x is not None:
        for e in edges:
            for cx, lo, hi in e.guard:
                if cx == x:
                    if lo >= 0:
                        marks.add(lo)
                    if hi is not INF:
                        marks.add(hi)
            for cx, r in e.resets:
                if cx == x:
                    marks.add(r)
    marks_sorted = sorted(marks) + [INF]  # last mark: above every constant
    mi = {m: i for i, m in enumerate(marks_sorted)}
    # reverse graph over (loc, mark index)
    rev: dict[tuple[int, int], list[tuple[tuple[int, int], int]]] = {}
    for e in edges:
        src = source_of[id(e)]
        lo_need, hi_allow = -1, INF
        if x is not None:
            for cx, lo, hi in e.guard:
                if cx == x:
                    lo_need = max(lo_need, lo)
                    hi_allow = min(hi_allow, hi)
        reset = next((r for cx, r in e.resets if cx == x), None) if x is not None else None
        for k, m in enumerate(marks_sorted):
            m2 = max(m, lo_need)
            if m2 > hi_allow:
                continue
            cost = m2 - m if m2 > m else 0
            after = mi[reset] if reset is not None else mi[m2]
            rev.setdefault((e.target, after), []).append(((src, k), cost))
    dist = [[INF] * len(marks_sorted) for _ in range(n_loc)]
    heap = [(0, goal_loc, k) for k in range(len(marks_sorted))]
    for k in range(len(marks_sorted)):
        dist[goal_loc][k] = 0
    while heap:
        d, loc, k = heapq.heappop(heap)
        if d > dist[loc][k]:
            continue
        for (sl, sk), c in rev.get((loc, k), ()):
            nd = d + c
            if nd < dist[sl][sk]:
                dist[sl][sk] = nd
                heapq.heappush(heap, (nd, sl, sk))
    return marks_sorted, dist


def automatic_bound(sem: Semantics, goal: tuple[tuple[int, int], ...]) -> Bound:
    """The automatic admissible bound (module docstring), in scaled time units."""
    resetters: dict[int, set[int]] = {}
    for p in range(len(sem.processes)):
        for es in list(sem.local_edges[p]) + list(sem.sync_edges[p]):
            for e in es:
                for x, _ in e.resets:
                    resetters.setdefault(x, set()).add(p)
    # per goal process and clock: for each location, either a constant or (marks, cost per mark)
    tables: list[tuple[int, int, list[float | tuple[list[int], list[float]]]]] = []
    for p, g in goal:
        used = set()
        for es in list(sem.local_edges[p]) + list(sem.sync_edges[p]):
            for e in es:
                used.update(cx for cx, _, _ in e.guard)
        owned = sorted(x for x in used if resetters.get(x, set()) <= {p})
        # with no owned clock, the clock-free table still prunes locations that cannot reach g
        for x in owned or [None]:
            marks, dist = _clock_table(sem, p, g, x)
            rows = [row[0] if len(set(row)) == 1 else (marks, row) for row in dist]
            tables.append((p, 0 if x is None else x, rows))

    def bound(state: State) -> float:
        locs, vals, _ = state
        best = 0
        for p, x, rows in tables:
            row = rows[locs[p]]
            d = row if row.__class__ is not tuple else row[1][bisect_left(row[0], vals[x])]
            if d > best:
                best = d
        return best

    return bound


def declared_bound(sem: Semantics) -> Bound | None:
    """The model's ``remaining >= ...`` declarations as a function of the state (scaled units):
    the largest ``max(0, terms) + offset`` among those whose conditions hold.

    A conditional declaration is filed under its most selective condition (the one allowing the
    smallest share of its process's locations), so a state only looks at the declarations that
    its locations can switch on.
    """
    pidx = {p.name: i for i, p in enumerate(sem.processes)}
    always: list = []
    filed: dict[int, list[list]] = {}
    for r in sem.model.remaining:
        conds = [(pidx[c.process], frozenset(sem.location_index[pidx[c.process]][n] for n in c.locations))
                 for c in r.when]
        terms = tuple(
            (int(t.const * sem.scale), None if t.clock is None else sem.clock_index[t.clock]) for t in r.terms
        )
        offset = int(r.offset * sem.scale)
        if not conds:
            always.append(((), terms, offset))
            continue
        key = min(conds, key=lambda c: len(c[1]) / len(sem.location_names[c[0]]))
        rest = tuple(c for c in conds if c is not key)
        per_location = filed.setdefault(key[0], [[] for _ in sem.location_names[key[0]]])
        for loc in key[1]:
            per_location[loc].append((rest, terms, offset))
    if not always and not filed:
        return None
    # (process, declarations per location), and (-1, the unconditional ones)
    index = tuple((p, tuple(tuple(ds) for ds in per_location)) for p, per_location in filed.items())
    if always:
        index += ((-1, tuple(always)),)

    def bound(state: State) -> float:
        locs, vals, _ = state
        best = 0
        for p, per_location in index:
            for rest, terms, offset in per_location[locs[p]] if p >= 0 else per_location:
                for q, allowed in rest:
                    if locs[q] not in allowed:
                        break
                else:
                    top = 0
                    for c, x in terms:
                        v = c if x is None else c - vals[x]
                        if v > top:
                            top = v
                    if top + offset > best:
                        best = top + offset
        return best

    return bound


def combined_bound(sem: Semantics, goal: tuple[tuple[int, int], ...], use_automatic: bool = True) -> Bound:
    """The larger of the automatic and the declared bound."""
    parts = [b for b in (automatic_bound(sem, goal) if use_automatic else None, declared_bound(sem)) if b]
    if not parts:
        return lambda state: 0
    if len(parts) == 1:
        return parts[0]
    a, b = parts

    def bound(state: State) -> float:
        return max(a(state), b(state))

    return bound
