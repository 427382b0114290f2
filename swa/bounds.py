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

**Resource bound** (automatic too). For a mutually exclusive resource ``R`` proved by
:mod:`swa.resources` (at most one process holds it at any instant), every goal process ``J``
must still spend at least ``s_J`` time units holding ``R``, and before it first holds ``R`` again
at least ``head_J``, after it last releases ``R`` at least ``tail_J`` before reaching its goal
location. The holding intervals are disjoint, so for any set ``A`` of such processes the time
still needed is at least ``min_A head + sum_A s + min_A tail`` (the one-machine relaxation of
scheduling: the first interval starts no earlier than the smallest head, the last one ends
no later than the goal time minus the tail of its process). The bound is the maximum over the
sets ``A = {J : head_J >= h, tail_J >= q}``; taking, for any set, its smallest head and tail as
``h`` and ``q`` only adds processes, so these sets reach the maximum over all subsets (it is the
makespan of Jackson's preemptive schedule of the heads, holdings and tails, Carlier 1982: the
preemptive one-machine optimum). The lower bounds on time spent in
locations come from the *dwell* of a location ``l`` of ``J``: for a local clock ``x`` of ``J``
running in ``l``, ``J`` cannot leave ``l`` before ``x`` reaches ``c_min`` (the smallest lower
bound on ``x`` among the guards of ``l``'s outgoing edges), so it stays at least ``c_min - x``
(from the current value), or ``c_min - r`` on a new visit when every edge into ``l`` resets
``x`` to at most ``r``. ``s_J``, ``head_J`` and ``tail_J`` are shortest paths in ``J``'s location
graph with these dwells as weights (guards ignored: more paths, smaller minima). Only local
clocks of ``J`` are used: no other process can reset or stop them. A capped (extrapolated)
value is above every constant, so ``c_min - x`` is negative either way and counts 0.

Three facts of the current state sharpen the heads (each only raises a lower bound):

* *busy resource*: a holder ``K`` in a location of ``S_K`` holds ``R`` for at least its *rest*
  there (the time its dwell still forces), so no other process holds ``R`` before that time:
  every other process's head on ``R`` is at least ``busy_R``, the rest of ``R``'s current holder;
* *waiting for a busy resource*: a process ``J`` in a location outside ``S_J`` whose every outgoing
  edge enters ``S_J`` can leave it only by taking ``R``, which it cannot before ``busy_R`` (the
  holdings are disjoint; the handshake that takes ``R`` comes after the one that releases it):
  ``J``'s rest is at least ``busy_R``, and all of ``J``'s heads start from that rest;
* *the process itself*: ``J`` needs its rest plus the least dwell of a walk from its location to its
  goal location (fresh dwells of the locations entered, the goal's counting 0), whichever resource.

``busy_R`` is taken from the holder's own dwell (not raised by what the holder waits for), so the
bound does not depend on the order of the resources.

**Declared bounds** (``remaining >= max(c_i - x_i, ...) + c when P in {...}`` in the model) are
trusted; the search uses the largest that applies and the automatic bounds, whichever is larger.
"""

from __future__ import annotations

import heapq
from bisect import bisect_left
from collections.abc import Callable
from dataclasses import dataclass

from swa.resources import resources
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
    return _table_bound(_automatic_tables(sem, goal))


def _table_bound(tables: list[tuple[int, int, list]]) -> Bound:
    """The automatic bound of its tables (:func:`_automatic_tables`)."""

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


def _automatic_tables(sem: Semantics, goal: tuple[tuple[int, int], ...]) -> list[tuple[int, int, list]]:
    """Per goal process ``p`` and clock ``x`` it owns: ``(p, x, rows)``, ``rows[loc]`` either the
    bound at ``loc`` or ``(marks, cost per mark)`` for :func:`automatic_bound`."""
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
    return tables


def declared_bound(sem: Semantics) -> Bound | None:
    """The model's ``remaining >= ...`` declarations as a function of the state (scaled units):
    the largest ``max(0, terms) + offset`` (or, additive, ``sum of max(0, term) + offset``) among
    those whose conditions hold; None when the model declares none. With the compiled core
    (``sem.core``), ``swa._core.DeclaredBound`` on the same index (the same values; this
    function's Python bound where a constant is not below 2**62, or a state's sum leaves int64).
    """
    index = _declared_index(sem)
    if index is None:
        return None

    def bound(state: State) -> float:
        locs, vals, _ = state
        best = 0
        for p, per_location in index:
            for rest, terms, offset, sums in per_location[locs[p]] if p >= 0 else per_location:
                for q, allowed in rest:
                    if locs[q] not in allowed:
                        break
                else:
                    top = 0
                    for c, x in terms:
                        v = c if x is None else c - vals[x]
                        if v > top:
                            top = v
                    for q, row in sums:
                        entry = row[locs[q]]
                        if entry is not None:
                            c, x = entry
                            v = c if x is None else c - vals[x]
                            if v > 0:
                                top += v
                    if top + offset > best:
                        best = top + offset
        return best

    if sem.core:
        try:
            return sem.core.DeclaredBound(index, bound)
        except OverflowError:  # a declared constant past the core's int64 range: the Python bound
            pass
    return bound


def _declared_index(sem: Semantics) -> tuple | None:
    """The declarations of :func:`declared_bound`, filed for a state to read only those that its
    locations can switch on: ``(process, per location the declarations filed there)`` per process
    that files any, then ``(-1, the unconditional ones)``; each declaration ``(other conditions,
    terms, offset, sums)`` in scaled units. A conditional declaration is filed under its most
    selective condition (the one allowing the smallest share of its process's locations)."""
    pidx = {p.name: i for i, p in enumerate(sem.processes)}
    always: list = []
    filed: dict[int, list[list]] = {}
    for r in sem.model.remaining:
        conds = [(pidx[c.process], frozenset(sem.location_index[pidx[c.process]][n] for n in c.locations))
                 for c in r.when]
        terms = tuple(
            (sem.units(t.const), None if t.clock is None else sem.clock_index[t.clock]) for t in r.terms
        )
        offset = sem.units(r.offset)
        tables: dict[int, list] = {}
        for e in r.sum:
            p = pidx[e.process]
            row = tables.setdefault(p, [None] * len(sem.location_names[p]))
            row[sem.location_index[p][e.location]] = (
                sem.units(e.term.const), None if e.term.clock is None else sem.clock_index[e.term.clock])
        sums = tuple((p, tuple(row)) for p, row in tables.items())
        if not conds:
            always.append(((), terms, offset, sums))
            continue
        key = min(conds, key=lambda c: len(c[1]) / len(sem.location_names[c[0]]))
        rest = tuple(c for c in conds if c is not key)
        per_location = filed.setdefault(key[0], [[] for _ in sem.location_names[key[0]]])
        declaration = (rest, terms, offset, sums)
        for loc in key[1]:
            per_location[loc].append(declaration)
    if not always and not filed:
        return None
    index = tuple((p, tuple(tuple(ds) for ds in per_location)) for p, per_location in filed.items())
    if always:
        index += ((-1, tuple(always)),)
    return index


def _dwell(sem: Semantics, p: int) -> tuple[list[tuple[tuple[int, int], ...]], list[int]]:
    """Per location of ``p``: the ``(clock, c_min)`` pairs bounding the time still spent there from
    the current value, and the least time of a new visit (module docstring, "Resource bound")."""
    proc = sem.processes[p]
    local = [sem.clock_index[c] for c in proc.clocks]
    edges = [(sem.edge_source[p][e.index], e) for e in sem.edges[p]]
    current: list[tuple[tuple[int, int], ...]] = []
    fresh: list[int] = []
    for loc in range(len(proc.locations)):
        out = [e for s, e in edges if s == loc]
        into = [e for _, e in edges if e.target == loc]
        spec, visit = [], 0
        for x in local:
            if x in sem.stopped[p][loc] or not out:
                continue
            c_min = min(max([0] + [lo for cx, lo, _ in e.guard if cx == x]) for e in out)
            if c_min <= 0:
                continue
            spec.append((x, c_min))
            resets = [next((r for cx, r in e.resets if cx == x), None) for e in into]
            if into and None not in resets:
                visit = max(visit, c_min - max(resets))
        current.append(tuple(spec))
        fresh.append(visit)
    return current, fresh


def _shortest(back: list[list[int]], targets: dict[int, float], cost: list[float]) -> list[float]:
    """``d[l] = min(targets.get(l), min over arcs l -> l2 of cost[l2] + d[l2])`` (Dijkstra backwards;
    ``back[l2]``: the sources of the arcs into ``l2``)."""
    dist = [INF] * len(back)
    heap = []
    for t, d in targets.items():
        dist[t] = d
        heap.append((d, t))
    heapq.heapify(heap)
    while heap:
        d, loc = heapq.heappop(heap)
        if d > dist[loc]:
            continue
        nd = d + cost[loc]
        for prev in back[loc]:
            if nd < dist[prev]:
                dist[prev] = nd
                heapq.heappush(heap, (nd, prev))
    return dist


@dataclass(frozen=True)
class _Walks:
    """What the holder tables of one process share, whatever the resource: its locations' count,
    its arcs, its dwell specs and least visits (:func:`_dwell`), and per location the locations
    reachable from it (itself included)."""

    n: int
    back: list[list[int]]
    """Per location: the sources of the arcs into it."""
    current: list[tuple[tuple[int, int], ...]]
    fresh: list[int]
    reach: list[set[int]]
    out: list[set[int]]
    """Per location: the targets of its outgoing edges."""


def _walks(sem: Semantics, j: int) -> _Walks:
    n = len(sem.processes[j].locations)
    arcs = [(sem.edge_source[j][e.index], e.target) for e in sem.edges[j]]
    current, fresh = _dwell(sem, j)
    reach = [{loc} for loc in range(n)]
    out: list[set[int]] = [set() for _ in range(n)]
    back: list[list[int]] = [[] for _ in range(n)]
    for a, b in arcs:
        out[a].add(b)
        back[b].append(a)
    changed = True
    while changed:
        changed = False
        for a, b in arcs:
            if not reach[b] <= reach[a]:
                reach[a] |= reach[b]
                changed = True
    return _Walks(n, back, current, fresh, reach, out)


def _holder_table(walks: _Walks, goal_loc: int, holding: frozenset[int], whole: list[float]) -> tuple:
    """``(in S, s static, head static, tail static, current dwell spec, waits, whole)`` per location
    of a holder whose walks are ``walks``: ``waits`` when the location lies outside ``S`` and can only
    be left into ``S``, ``whole`` the least dwell of a walk to the goal (module docstring; the same for
    every resource: :func:`_whole`)."""
    n, back, current, fresh, reach = walks.n, walks.back, walks.current, walks.fresh, walks.reach
    inside = [loc in holding for loc in range(n)]
    # s: S-dwell of the intermediate locations of a walk to the goal (the goal itself counts 0)
    s_static = _shortest(back, {goal_loc: 0},
                         [fresh[loc] if inside[loc] and loc != goal_loc else 0 for loc in range(n)])
    # head: non-S dwell before the first location of S
    head = _shortest(back, dict.fromkeys(holding, 0), [0 if inside[loc] else fresh[loc] for loc in range(n)])
    # tail: non-S dwell on the way from a location of S to the goal; minimum over the S reachable
    non_s = _shortest(back, {goal_loc: 0}, [0 if inside[loc] or loc == goal_loc else fresh[loc] for loc in range(n)])
    tail = [min([non_s[h] for h in holding if h in reach[loc]] or [INF]) for loc in range(n)]
    waits = [loc not in holding and bool(walks.out[loc]) and walks.out[loc] <= holding for loc in range(n)]
    return tuple(inside), s_static, head, tail, current, waits, whole


def _whole(walks: _Walks, goal_loc: int) -> list[float]:
    """Per location of a holder, the least dwell of a walk from it to its goal (its table's ``whole``)."""
    fresh = walks.fresh
    return _shortest(walks.back, {goal_loc: 0}, [0 if loc == goal_loc else fresh[loc] for loc in range(walks.n)])


def resource_bound(sem: Semantics, goal: tuple[tuple[int, int], ...]) -> Bound | None:
    """The resource bound (module docstring) over every resource of :func:`swa.resources.resources`."""
    goal_of = {}
    for p, g in goal:
        goal_of.setdefault(p, g)
    tables = []
    walks: dict[int, tuple[_Walks, list[float]]] = {}  # per holder: its walks and their whole dwells
    for res in resources(sem):
        found = []
        for j, holding in res.holders:
            if j in goal_of:
                if j not in walks:
                    w = _walks(sem, j)
                    walks[j] = w, _whole(w, goal_of[j])
                w, whole = walks[j]
                found.append((j, goal_of[j], *_holder_table(w, goal_of[j], holding, whole)))
        rows = tuple(found)
        if rows:
            tables.append(rows)
    if not tables:
        return None

    plans: dict[tuple[int, ...], tuple | None] = {}
    # per resource, per holder j: per location of j, None (no entry), False (goal out of reach) or
    # (dwell spec, held, s, head, tail)
    cells = [tuple((j, tuple(_cell(loc, g, *table) for loc in range(len(table[0])))) for j, g, *table in rows)
             for rows in tables]

    def plan(locs: tuple[int, ...]) -> tuple | None:
        """What depends on the locations only: per process, its dwell spec (for the time left in
        its location), and per resource its candidate holders ``(process slot, held, s, head,
        tail, waits, whole)`` sorted by tail, descending. None: the goal is out of reach."""
        slot: dict[int, int] = {}
        specs = []
        per_resource = []
        for rows in cells:
            entries = []
            for j, row in rows:
                cell = row[locs[j]]
                if cell is None:
                    continue
                if cell is False:
                    return None
                if j not in slot:
                    slot[j] = len(specs)
                    specs.append(cell[0])
                entries.append((slot[j], *cell[1:]))
            entries.sort(key=lambda e: -e[4])
            if entries:
                per_resource.append(tuple(entries))
        return tuple(specs), tuple(per_resource)

    if sem.core:
        return sem.core.ResourceBound(plan, _resource_value, cells, len(sem.processes))

    def bound(state: State) -> float:
        locs, vals, _ = state
        p = plans.get(locs, False)
        if p is False:
            p = plans[locs] = plan(locs)
        if p is None:
            return INF
        return _resource_value(p, vals)

    return bound


def _cell(loc: int, g: int, in_s, s_static, head_static, tail_static, current, waits, whole) -> tuple | bool | None:
    """What a holder at ``loc`` adds to a resource's plan (:func:`resource_bound`): None when it is
    at its goal ``g`` or owes the resource nothing, False when the goal is out of its reach, else
    ``(dwell spec, held, s, head, tail, waits, whole)``."""
    if loc == g:
        return None
    if s_static[loc] == INF:
        return False
    if s_static[loc] <= 0 and not (in_s[loc] and current[loc]):
        return None
    return current[loc], in_s[loc], s_static[loc], head_static[loc], tail_static[loc], waits[loc], whole[loc]


def _resource_value(plan: tuple, vals: tuple[int, ...]) -> int:
    """The resource bound of a state with clock values ``vals`` from its location vector's plan
    (the reference of ``swa._core.ResourcePlan.value``; ``swa._core.ResourceBound`` keeps the plans
    compiled)."""
    specs, per_resource = plan
    rests = []
    for spec in specs:
        rest = 0
        for x, c in spec:
            if c - vals[x] > rest:
                rest = c - vals[x]
        rests.append(rest)
    # busy: per resource, its holder's rest; a process waiting for a busy resource rests till then
    busy = [max([rests[e[0]] for e in entries if e[1]] or [0]) for entries in per_resource]
    waited = list(rests)
    for entries, b in zip(per_resource, busy, strict=True):
        for k, _, _, _, _, waits, _ in entries:
            if waits and b > waited[k]:
                waited[k] = b
    best = 0
    for entries, b in zip(per_resource, busy, strict=True):
        jobs = []
        for k, held, s, head, tail, _, whole in entries:
            if waited[k] + whole > best:
                best = waited[k] + whole
            if held:
                s += waited[k]
                if s > 0:
                    jobs.append((0, s, tail))
            elif s > 0:
                jobs.append((max(waited[k] + head, b), s, tail))
        # max over the sets {head >= h and tail >= q} (sorted by tail, descending): they
        # reach the max over all subsets
        for h, _, _ in jobs:
            total = 0
            for h2, s, q in jobs:
                if h2 >= h:
                    total += s
                    if h + total + q > best:
                        best = h + total + q
    return best


def combined_bound(sem: Semantics, goal: tuple[tuple[int, int], ...], use_automatic: bool = True,
                   extra: Bound | None = None) -> Bound:
    """The largest of the automatic bounds (clocks, resources), the declared bound and ``extra`` (one
    more admissible bound, a caller's: :func:`swa.check.check`'s ``bound``); with the compiled core
    (``sem.core``), ``swa._core.Bound`` (the same values, ``extra`` called from it)."""
    tables = _automatic_tables(sem, goal) if use_automatic else []
    others = [b for b in (extra, resource_bound(sem, goal) if use_automatic else None, declared_bound(sem)) if b]
    parts = [_table_bound(tables), *others] if use_automatic else others
    if not parts:
        return lambda state: 0
    if len(parts) == 1:
        return parts[0]

    def bound(state: State) -> float:
        best = 0
        for part in parts:
            v = part(state)
            if v > best:
                if v == INF:  # the largest already
                    return v
                best = v
        return best

    if sem.core and use_automatic:
        try:
            return sem.core.Bound(tables, others, bound)
        except OverflowError:  # a constant of the tables past int64: the Python bound
            pass
    return bound
