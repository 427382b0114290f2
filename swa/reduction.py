"""Partial-order reduction: forced steps at one instant are fired first, alone.

At a state ``s`` where process ``P`` *blocks time* (its location is urgent, or an invariant
``x <= c`` of its location on a running local clock ``x`` of ``P`` has ``x >= c``), no delay is
possible until ``P`` moves: only ``P`` resets its local clocks. Let ``T`` be the steps that move
``P`` from its location ``l`` (its edges, each with every partner edge for a handshake). The
reduced system fires only the enabled steps of ``T`` at ``s`` (a *persistent set*), when:

1. every partner process ``Q`` of a handshake of ``T`` is *frozen* until ``P`` moves: ``Q`` has no
   edge from its location, or ``Q`` is a mutually exclusive resource (:mod:`swa.resources`) held
   by ``P`` (``l`` in ``S_P``) whose every edge from its location releases it, so that its only
   possible partner is its unique holder ``P``;
2. every step of ``T`` is *independent* of every edge of every other process: it writes no clock
   they read (guards, invariants) or write, reads no clock they write, and uses none of their
   channels;
3. ``P`` is in the goal at another location than ``l``: every run to a goal state moves ``P``
   out of ``l``, so it fires a step of ``T``, and no goal state occurs before it does. (A ``P``
   that is not in the goal at all is not reduced: a goal can then be reached while ``P`` never
   moves, and the reduced system, firing only ``T`` — a self-loop of ``P``, say — would never
   reach it; found by tests/test_strength.py, kept as tests/regression/forced_loop_off_goal.swa.)

**Soundness.** Take any run from ``s`` to a goal state; by condition 3 it fires a step of
``T``. Until the first one fires, time cannot
pass, ``P`` and the frozen partners stay where they are, and the other processes' steps
(``w``) neither change the enabledness of a step of ``T`` (condition 2: no clock, channel or
location it depends on changes) nor, by the same independence, depend on it. So the run is
``w a rest`` with ``a`` in ``T`` enabled at ``s``, and ``a w rest`` is a run too, reaching the
same states after ``a w`` as after ``w a``, at the same instant; no goal state is skipped (none
exists while ``P`` is at ``l``, condition 3), and the run left after ``a`` is one step shorter. By induction on the
length of a time-optimal run, the reduced system reaches every goal at the least time of the
full one. The reduction depends on the state only (no search history), so the searches'
dominance by time applies unchanged. If ``T`` has no enabled step, nothing is reduced.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable

from swa.resources import resources
from swa.semantics import Action, CEdge, Semantics, State


def _mask(bits) -> int:
    m = 0
    for b in bits:
        m |= 1 << b
    return m


class Reduced:
    """:class:`Semantics` with the forced-step reduction for ``goal`` (module docstring); every
    attribute but :meth:`successors` is the underlying semantics'."""

    def __init__(self, sem: Semantics, goal: tuple[tuple[int, int], ...]) -> None:
        self.sem = sem
        n = len(sem.processes)
        self.goal = {}
        for p, g in goal:
            self.goal.setdefault(p, g)
        self.edges = [[(sem.edge_source[p][e.index], e) for e in sem.edges[p]] for p in range(n)]
        chidx = {ch.name: i for i, ch in enumerate(sem.channels)}

        def reads(p: int, src: int, e: CEdge) -> int:
            inv = sem.invariant[p][src] + sem.invariant[p][e.target]
            return _mask([x for x, _, _ in e.guard] + [x for x, _ in inv])

        def chans(p: int, e: CEdge) -> int:
            return _mask(chidx[o.channel] for o in sem.processes[p].edges[e.index].channel_ops)

        self.print = [[(reads(p, s, e), _mask(x for x, _ in e.resets), chans(p, e)) for s, e in self.edges[p]]
                      for p in range(n)]
        # per process: every clock its edges and invariants read, write, every channel it uses
        self.total = []
        for p in range(n):
            r = _mask(x for inv in sem.invariant[p] for x, _ in inv)
            w = c = 0
            for rr, ww, cc in self.print[p]:
                r, w, c = r | rr, w | ww, c | cc
            self.total.append((r, w, c))
        self.partners: dict[tuple[int, bool], list[tuple[int, int, CEdge]]] = {}
        for p in range(n):
            for i, (_, e) in enumerate(self.edges[p]):
                if e.label >= 0:
                    self.partners.setdefault((e.label, e.send), []).append((p, i, e))
        self.resources = {r.process: r for r in resources(sem)}
        self.holders = {q: dict(r.holders) for q, r in self.resources.items()}
        self.leaving = [[[e for s, e in self.edges[p] if s == loc] for loc in range(len(sem.location_names[p]))]
                        for p in range(n)]
        # per edge: its partner edges (q, j) in other processes, and the partner processes
        self.partner_edges = [[[(q, j) for q, j, _ in self.partners.get((e.label, not e.send), ()) if q != p]
                               if e.label >= 0 else None for _, e in self.edges[p]] for p in range(n)]
        self.candidates = [[self._candidate(p, loc) for loc in range(len(sem.location_names[p]))] for p in range(n)]
        s0 = Semantics.initial(sem)
        self.active = sem.invariants_hold(s0[0], s0[1])
        self._plans: dict[tuple[int, ...], tuple] = {}
        self._forced = sem.core.forced if sem.core else forced

    def __getattr__(self, name: str):
        return getattr(self.sem, name)

    def _candidate(self, p: int, loc: int) -> tuple | None:
        """What does not depend on the other processes' locations: ``(blocking invariant atoms,
        urgent, partner processes, local steps independent, handshake steps)`` of ``p`` at ``loc``
        (a handshake step ``(q, j, independent)`` counts when ``q`` is at the source of its edge
        ``j``; independence: condition 2 against every process but ``p`` and its partners), or None
        when ``p`` never forces there (it is at its goal location, not in the goal (condition 3),
        blocks no time, or has no edge)."""
        sem = self.sem
        g = self.goal.get(p)
        if g is None or g == loc:
            return None
        local = {sem.clock_index[c] for c in sem.processes[p].clocks}
        blocking = tuple((x, c) for x, c in sem.invariant[p][loc] if x in local and x not in sem.stopped[p][loc])
        urgent = sem.urgent[p][loc]
        out = [i for i, (s, _) in enumerate(self.edges[p]) if s == loc]
        if not (blocking or urgent) or not out:
            return None
        partners = sorted({q for i in out for q, _ in self.partner_edges[p][i] or ()})
        r_all = w_all = c_all = 0
        for o in range(len(self.total)):
            if o != p and o not in partners:
                r, w, c = self.total[o]
                r_all, w_all, c_all = r_all | r, w_all | w, c_all | c

        def independent(*prints: tuple[int, int, int]) -> bool:
            r = w = c = 0
            for rr, ww, cc in prints:
                r, w, c = r | rr, w | ww, c | cc
            return not (w & (r_all | w_all) or r & w_all or c & c_all)

        local_ok = all(independent(self.print[p][i]) for i in out if self.partner_edges[p][i] is None)
        handshakes = tuple((q, j, independent(self.print[p][i], self.print[q][j]))
                           for i in out for q, j in self.partner_edges[p][i] or ())
        return blocking, urgent, tuple(partners), local_ok, handshakes

    def _frozen(self, q: int, locs: tuple[int, ...], p: int) -> bool:
        here = self.leaving[q][locs[q]]
        if not here:
            return True
        res = self.resources.get(q)
        if res is None or locs[q] not in res.held:
            return False
        holding = self.holders[q].get(p)
        return (holding is not None and locs[p] in holding
                and all(e.target not in res.held for e in here))

    def _plan(self, locs: tuple[int, ...]) -> tuple:
        """Per process that may force: ``(p, blocking invariant atoms, urgent)``, for ``locs``."""
        plan = []
        for p, loc in enumerate(locs):
            candidate = self.candidates[p][loc]
            if candidate is None:
                continue
            blocking, urgent, partners, local_ok, handshakes = candidate
            if not local_ok:
                continue
            for q in partners:
                if not self._frozen(q, locs, p):
                    break
            else:
                for q, j, ok in handshakes:
                    if not ok and self.edges[q][j][0] == locs[q]:
                        break
                else:
                    plan.append((p, blocking, urgent))
        return tuple(plan)

    def successors(self, state: State) -> Iterable[tuple[Action, State, int]]:
        """The steps of the first process that forces (module docstring), else every successor."""
        if self.active:
            plan = self._plans.get(state[0])
            if plan is None:
                plan = self._plans[state[0]] = self._plan(state[0])
            if plan:
                found = self._forced(plan, state, self.sem.successors)
                if found is not None:
                    return found
        return self.sem.successors(state)


def forced(plan: tuple, state: State, successors: Callable[[State], Iterable]) -> list | None:
    """The successors of ``state`` by the first process of ``plan`` that forces (blocks time: it is
    urgent or an invariant of its plan is reached), if it has any; every successor when a process
    forces but none has; None when no process forces. (The reference of ``swa._core.forced``.)"""
    vals = state[1]
    everything = None
    for p, blocking, urgent in plan:
        if urgent or any(vals[x] >= c for x, c in blocking):
            if everything is None:
                everything = list(successors(state))
            steps = [s for s in everything if s[0] is not None and any(q == p for q, _ in s[0])]
            if steps:
                return steps
    return everything
