"""Static analysis: mutually exclusive resources, found as place invariants of the network.

A *resource* is a process ``R`` whose every edge carries a handshake, with *held* locations
``H`` (its non-initial ones), together with, for every other process ``J``, a set ``S_J`` of
*holding* locations. The candidate sets are guessed by propagation (a location entered by an
edge that handshakes with an edge of ``R`` into ``H`` holds ``R``, and so does every location
reached from one by edges that do not hand ``R`` back), then **verified**: with the weight
``w(J, l) = 1`` for ``l`` in ``S_J`` and ``w(R, l) = -1`` for ``l`` in ``H``,

* the initial locations weigh 0 in total, and
* every edge that can fire alone, and every pair of edges that can handshake (same label,
  opposite directions, two processes), changes the total weight by 0.

Guards, invariants and channels are ignored, which only adds transitions to the check, so the
total weight is 0 in every reachable state: ``sum_J [J in S_J] = [R in H] <= 1``. At most one
process holds ``R`` at any instant — the intervals during which the processes hold ``R`` are
disjoint. A guess that fails the check is no resource (nothing is derived from it).
"""

from __future__ import annotations

from dataclasses import dataclass
from weakref import WeakKeyDictionary

from swa.semantics import CEdge, Semantics


@dataclass(frozen=True)
class Resource:
    process: int
    held: frozenset[int]
    """``H``: the resource's locations in which it is held."""
    holders: tuple[tuple[int, frozenset[int]], ...]
    """``(J, S_J)`` for every process with a non-empty ``S_J``."""


def _edges(sem: Semantics, p: int) -> list[tuple[int, CEdge]]:
    return [(sem.edge_source[p][e.index], e) for e in sem.edges[p]]


def _guess(sem: Semantics, r: int) -> Resource | None:
    n = len(sem.processes)
    r_edges = _edges(sem, r)
    if not r_edges or any(e.label < 0 for _, e in r_edges):
        return None
    init_r = next(i for i, loc in enumerate(sem.processes[r].locations) if loc.initial)
    held = frozenset(range(len(sem.processes[r].locations))) - {init_r}
    take = {(e.label, e.send) for s, e in r_edges if s not in held and e.target in held}
    give = {(e.label, e.send) for s, e in r_edges if s in held and e.target not in held}
    holders = []
    for j in range(n):
        if j == r:
            continue
        edges = _edges(sem, j)
        holding = {e.target for _, e in edges if e.label >= 0 and (e.label, not e.send) in take}
        frontier = list(holding)
        while frontier:
            loc = frontier.pop()
            for s, e in edges:
                if s == loc and e.target not in holding and not (e.label >= 0 and (e.label, not e.send) in give):
                    holding.add(e.target)
                    frontier.append(e.target)
        if holding:
            holders.append((j, frozenset(holding)))
    return Resource(r, held, tuple(holders)) if holders else None


def _verified(sem: Semantics, res: Resource) -> bool:
    weight = {res.process: {loc: -1 for loc in res.held}}
    for j, holding in res.holders:
        weight[j] = dict.fromkeys(holding, 1)

    def delta(p: int, source: int, e: CEdge) -> int:
        w = weight.get(p)
        return 0 if w is None else w.get(e.target, 0) - w.get(source, 0)

    total = sum(weight.get(p, {}).get(next(i for i, loc in enumerate(proc.locations) if loc.initial), 0)
                for p, proc in enumerate(sem.processes))
    if total != 0:
        return False
    by_label: dict[tuple[int, bool], list[tuple[int, int]]] = {}
    for p in range(len(sem.processes)):
        for s, e in _edges(sem, p):
            d = delta(p, s, e)
            if e.label < 0:
                if d != 0:
                    return False
            else:
                by_label.setdefault((e.label, e.send), []).append((p, d))
    for (label, send), moves in by_label.items():
        if not send:
            continue
        for p, d in moves:
            for q, d2 in by_label.get((label, False), ()):
                if p != q and d + d2 != 0:
                    return False
    return True


_FOUND: WeakKeyDictionary[Semantics, tuple[Resource, ...]] = WeakKeyDictionary()
"""The resources of each semantics, found once (the reduction, the bounds and the dominance ask)."""


def resources(sem: Semantics) -> tuple[Resource, ...]:
    """Every verified resource of the network (module docstring)."""
    found = _FOUND.get(sem)
    if found is None:
        guesses = (_guess(sem, r) for r in range(len(sem.processes)))
        found = _FOUND[sem] = tuple(res for res in guesses if res is not None and _verified(sem, res))
    return found
