"""The search layer: reachability (BFS) and time-optimal reachability (DFS branch-and-bound, A*).

All three explore the same non-lazy transition system (:mod:`swa.semantics`). A state is
identified by ``(locations, valuation, channels)``; reached again at a later (or equal) global
time it is *dominated* and not explored again (docs/design.md); in the left-shift class of
:mod:`swa.dominance` the optimal searches also drop a state whose activities started no earlier
than those of a stored one. Each returns a :class:`Found` with the
actions leading to the best goal state, which :mod:`swa.trace` turns into a replayed trace.
These loops are the reference: over the compiled stores, :func:`swa.check.check` runs their compiled
counterparts in ``swa._search`` (the same decisions in the same order, so the same answers, traces and
counts; tests/test_core.py compares them).

**Anytime dive.** With ``dive_after=N``, an optimal search that has explored ``N`` states
without finishing runs :func:`_dive`: beam searches of widths 1, 2, 4, ..., 64
(:data:`DIVE_WIDTHS`) from the initial state that keep, at every depth, the states with the
least time + bound (ties: least time), for a good goal fast (searches that end sooner never
pay for it). A search still running once it has explored twice the states it had when a dive
ended dives again, one beam twice as wide as the last (128, 256, ...: :func:`dive_widths`), so
the dives take about as many states as the search itself and a long run keeps improving its
best. These later beams are *diverse* (:func:`dive_diverse`): at each depth they keep only the best
ranked state of each location vector, then the width's best of those, so a wide beam spreads over
as many different discrete situations as it has room for instead of filling with one situation
reached at slightly different clock values (ft10: the first 60 s find 944 instead of 1,017–1,020;
docs/benchmarks.md, "Diverse dives"); the first dive is unchanged, so a search that ends before
its second dive (every model of tests/golden/states/) explores what it did before. The dives
stop once a beam did not have to drop a state (a wider one would keep the same) or the incumbent
meets the initial bound. A dive's best goal becomes the *incumbent* ``U``
(if better than the DFS's own): the DFS cuts every state with time + bound ``>= U`` (as it does
for a goal it found itself), A* pushes no successor with time + bound ``>= U`` and, once the least estimate in its queue
reaches ``U`` (or the queue runs dry), answers ``U``. **Soundness:** the dive only follows
successors of the (reduced) transition system from the initial state, so ``U`` is the time of
a real run (its actions are replayed by :mod:`swa.trace` like any other: which states a beam
keeps, diverse or not, decides only which runs it follows, never that they are runs); the bound is
admissible, so a cut state has no goal below ``U``, and the search returns either a goal
found below ``U`` (the least, as without the dive) or ``U`` itself when none exists. The dive
shares no store with the search: no dominance decision depends on it. It stops early once
``U`` meets the initial state's bound (then ``U`` is optimal, and the search proves it at once).

**Local search.** Every dive after the first (:func:`dive_improves`) ends with the local search of
:mod:`swa.improve` on the incumbent's run, for as many successor computations as the dive's
expansions and half of those since it last ran (counted as explored states): it reorders
dependent transitions on the run's critical chain and times each order (by an estimate while the
estimates agree with the semantics, else by a replay in the semantics), a tabu search that keeps
its place between dives (ft10: 930 within 161-208 CPU s, 938 before its compiled walk; docs/benchmarks.md,
"Local search on the incumbent's run" to "The compiled walk and its share"). **Soundness:** it lowers ``U`` only to the
time of a run it fired step by step in the semantics (its module docstring), so the argument above
holds as for a dive's goal; a search that ends before its second dive (every model of
tests/golden/states/) explores what it did before.

**A*'s order.** A* pops the least estimate (time + bound) first; among equal estimates the state
with more discrete steps on its path from the initial state, then the one reached earlier, then the
one pushed first. The step count heads for a goal on the plateaus of equal estimates that
max-of-remaining bounds create (as a depth-first order would); the time then puts an earlier
arrival at the same progress before a later one: only the earlier can dominate the later (time
dominance and the clock relation of :mod:`swa.dominance` both need ``t <= t'``), so the successors
of the earlier prune those of the later before they are expanded. (Ties by the later time first,
the order this replaced, expanded the later arrivals first: random 6×6 seed 2 took 263,383
explored states then, 104,020 now; docs/benchmarks.md.) **Soundness:** the
order among equal estimates is no part of A*'s argument. A goal is popped (or the incumbent
answered) only when no entry left has a smaller estimate; while a goal earlier than that exists,
its run from the initial state keeps a state, or a stored state dominating one (whose optimum is
no later), in the queue with an estimate no greater than its time (the bound is admissible). Which
order the stored states came in changes which states are pruned, never that a pruned state has a
stored one dominating it (:mod:`swa.dominance`, "Search").

**Below a time.** ``upper=U`` (scaled, for :func:`dfs` and :func:`astar`) starts the search with an
incumbent of time ``U`` and no run: the same cuts as a goal found at ``U``, so the search returns
the least goal time below ``U`` or, complete, none (no goal is reached before ``U``; the argument
above, with ``U`` given instead of found). A caller that holds a run of time ``U`` from elsewhere
(another model of the same system: :func:`traffic.plan.find_plan`) uses it to ask only for better.

**Lower bounds at a limit.** A search stopped by a limit reports ``Found.lower``: no goal is reached
before it (nor before ``time``, where smaller, or ``upper``). The least goal time ``T`` (below the
incumbent) is reached by a run whose states the search has not all finished with: take the first
state ``u`` of such a run that was not fully expanded (states cut as covered lead, by the
dominance's definition, to a run of that time from the covering state, which is then taken
instead; states cut by the bound have time + bound at least the incumbent). ``u`` is A*'s
frontier (the heap) or the state being expanded, DFS's child being explored or a child still
pending in a frame of the stack, and since the bound is admissible its estimate (time + bound) is
at most ``T``. So the least estimate over those, and the incumbent, bound ``T`` from below:
A* reports the least of the last estimate it popped and the heap's least; DFS the least of the
child it explores and the next child of each frame (children are sorted by estimate). It is the
quantity A* compares with the incumbent to stop, so it grows towards the optimum as A* runs; DFS's
is often the bound of the initial state for a long time. The dives and the local search only
lower the incumbent.
"""

from __future__ import annotations

import heapq
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

from swa.bounds import INF, Bound
from swa.dominance import ClockStore, TimeStore
from swa.improve import Improver
from swa.reduction import Reduced
from swa.semantics import Action, Semantics, State

Store = TimeStore | ClockStore


@dataclass
class Counters:
    explored: int = 0
    stored: int = 0


@dataclass(frozen=True)
class Found:
    """Outcome of a search: the best goal time (scaled) and the actions to reach it."""

    time: int | None
    actions: tuple[Action, ...]
    complete: bool
    """True when the search space was exhausted (so ``time`` is proven optimal / unreachability proven)."""
    limit: str | None
    lower: int | None = None
    """With a limit: a lower bound on the least goal time (scaled; module docstring, "Lower bounds at a
    limit"): none is below it, nor below ``time`` where that is smaller. None without a limit."""


@dataclass
class Incumbent:
    """The best goal found so far: its time (scaled; INF while none, or the search's ``upper``) and the
    actions to it (empty while none)."""

    time: float = INF
    actions: tuple[Action, ...] = ()

    def found(self, complete: bool, limit: str | None, lower: float | None = None) -> Found:
        """The search's outcome with this incumbent as its best goal (none while no goal was reached:
        ``time`` may then be a search's ``upper``); ``lower``, with a limit: the search's lower bound."""
        low = None if limit is None or lower is None else int(min(lower, self.time))
        return Found(int(self.time) if self.actions else None, self.actions, complete, limit, low)


DIVE_WIDTHS = (1, 2, 4, 8, 16, 32, 64)
"""The beam widths of the first dive (:func:`_dive`), tried in order."""


def dive_widths(stage: int) -> tuple[int, ...]:
    """The beam widths of dive number ``stage`` (0 first): :data:`DIVE_WIDTHS`, then one beam twice
    as wide as the last one before it (module docstring)."""
    return DIVE_WIDTHS if stage == 0 else (DIVE_WIDTHS[-1] << stage,)


def dive_diverse(stage: int) -> bool:
    """Whether the beams of dive number ``stage`` keep at most one state per location vector at each
    depth (every dive after the first: module docstring)."""
    return stage > 0


def dive_improves(stage: int) -> bool:
    """Whether dive number ``stage`` ends with the local search of :mod:`swa.improve` on the incumbent
    (every dive after the first: module docstring)."""
    return stage > 0


def improver_for(sem: Semantics | Reduced, is_goal: Callable) -> Improver:
    """The local search of :mod:`swa.improve` for a search over ``sem`` (the semantics, or its
    reduction: the local search re-times runs in the full semantics) to ``is_goal``."""
    return Improver(sem.sem if isinstance(sem, Reduced) else sem, is_goal)


def _first_per_locations(ranked: list) -> list:
    """Of ``ranked`` (``(state, ...)`` items, best first), the first item of each location vector."""
    met: set[tuple[int, ...]] = set()
    out = []
    for item in ranked:
        locations = item[0][0]
        if locations not in met:
            met.add(locations)
            out.append(item)
    return out


DIVE_AFTER = 10_000
"""The explored states after which :func:`swa.check.check`'s optimal searches dive (module docstring)."""


class LimitReached(Exception):
    """Raised by :meth:`Limits.tick` when a limit is hit; ``args[0]`` is ``timeout`` or ``max-states``."""


class Limits:
    """Time and state limits, plus the progress callback.

    :meth:`tick` is called for every state expanded *and every successor generated*, so the
    clock is read (every 16 calls) even inside the expansion of one state with a huge successor
    set: the time limit holds whatever the width of the model. ``clock`` (seconds) measures the
    time limit, the progress interval and :meth:`elapsed`: wall-clock time by default, or e.g.
    ``time.thread_time`` for a limit in CPU seconds of the searching thread (one that does not
    depend on the machine's load).
    """

    CLOCK_EVERY = 16

    def __init__(self, timeout: float | None, max_states: int | None,
                 progress: Callable[[Counters, float], None] | None,
                 clock: Callable[[], float] = time.perf_counter) -> None:
        self.clock = clock
        self.start = clock()
        self.deadline = None if timeout is None else self.start + timeout
        self.max_states = max_states
        self.progress = progress
        self.next_progress = self.start + 0.5
        self.calls = -1

    def tick(self, c: Counters) -> None:
        """Raise :class:`LimitReached` when a limit is hit."""
        if self.max_states is not None and c.stored >= self.max_states:
            raise LimitReached("max-states")
        self.calls += 1
        if self.calls % self.CLOCK_EVERY:
            return
        now = self.clock()
        if self.progress is not None and now >= self.next_progress:
            self.progress(c, now - self.start)
            self.next_progress = now + 0.5
        if self.deadline is not None and now >= self.deadline:
            raise LimitReached("timeout")

    def elapsed(self) -> float:
        """Seconds of :attr:`clock` since the limits were set."""
        return self.clock() - self.start


def _path(nodes: list[tuple[int, Action]], node: int) -> tuple[Action, ...]:
    """The actions from the initial state (node 0) to ``node`` in the tree of the states
    :func:`astar` pushed or :func:`bfs` met (each node: its parent's node and the action from it)."""
    actions = []
    while node > 0:
        node, action = nodes[node]
        actions.append(action)
    return tuple(reversed(actions))


def bfs(sem: Semantics, goal, limits: Limits, c: Counters) -> Found:
    """Plain breadth-first reachability: the first goal state found, with its time."""
    is_goal = sem.goal_test(goal)
    s0 = sem.initial()
    if is_goal(s0[0]):
        return Found(0, (), True, None)
    seen = {s0}
    nodes: list[tuple[int, Action]] = [(-1, None)]  # per state met: its parent's node and the action
    queue = deque([(s0, 0, 0)])  # (state, time, node)
    c.stored = 1
    try:
        while queue:
            limits.tick(c)
            s, t, node = queue.popleft()
            c.explored += 1
            for action, nxt, d in sem.successors(s):
                limits.tick(c)
                if nxt in seen:
                    continue
                seen.add(nxt)
                nodes.append((node, action))
                c.stored += 1
                if is_goal(nxt[0]):
                    return Found(t + d, _path(nodes, len(nodes) - 1), True, None)
                queue.append((nxt, t + d, len(nodes) - 1))
    except LimitReached as hit:
        return Found(None, (), False, hit.args[0])
    return Found(None, (), True, None)


def astar(sem: Semantics, goal, bound: Bound, limits: Limits, c: Counters, first: bool = False,
          store: Store | None = None, dive_after: int | None = None, upper: int | None = None) -> Found:
    """Best-first search on global time + an admissible bound (uniform cost when the bound is 0).

    States are re-opened when reached earlier than before, so an admissible (not necessarily
    consistent) bound suffices: the first goal state popped is time-optimal. Ties on the
    estimate go to the state with more discrete steps from the initial state (deepest first: on the
    plateaus that max-of-remaining bounds create, this heads for a goal instead of widening the
    frontier), then to the earlier time (module docstring, "A*'s order").
    With ``first``, the search stops at the first goal state generated (not proven optimal).
    ``store`` holds the states met and decides dominance (default: by time, :mod:`swa.dominance`).
    ``dive_after``: the explored states after which it dives, unless ``first`` (module docstring);
    ``upper``: only goal times below it (module docstring, "Below a time").
    """
    is_goal = sem.goal_test(goal)
    s0 = sem.initial()
    if is_goal(s0[0]):
        return Found(0, (), True, None)
    h0 = bound(s0)
    incumbent = Incumbent(INF if upper is None else upper)
    if h0 >= incumbent.time:
        return Found(None, (), True, None)
    dive_at, stage = None if first else dive_after, 0
    improver = None if dive_at is None else improver_for(sem, is_goal)
    best = TimeStore() if store is None else store
    best.add(s0, 0)
    nodes: list[tuple[int, Action]] = [(-1, None)]  # per pushed state: its parent's node and the action
    heap: list[tuple[float, int, int, int, State]] = [(h0, 0, 0, 0, s0)]  # (f, -steps, time, node, state)
    c.stored = 1
    f = h0
    try:
        while heap:
            limits.tick(c)
            if dive_at is not None and c.explored >= dive_at:
                dive_at = _dive(sem, is_goal, bound, h0, incumbent, limits, c, stage, improver)
                stage += 1
            f, neg_steps, t, node, s = heapq.heappop(heap)
            if f >= incumbent.time:
                break  # every estimate left is no better than the incumbent
            if not best.current(s, t):
                continue
            if is_goal(s[0]):
                return Found(t, _path(nodes, node), True, None)
            c.explored += 1
            for action, nxt, nt, h in _promising(sem, is_goal, bound, best, s, t, limits, c):
                if nt + h >= incumbent.time:
                    continue
                best.add(nxt, nt, action is not None)
                c.stored = len(best)
                nodes.append((node, action))
                if first and h == 0 and is_goal(nxt[0]):
                    return Found(nt, _path(nodes, len(nodes) - 1), True, None)
                heapq.heappush(heap, (nt + h, neg_steps - (action is not None), nt, len(nodes) - 1, nxt))
    except LimitReached as hit:  # the last popped state and the frontier bound the rest: "Lower bounds"
        return incumbent.found(False, hit.args[0], min(f, heap[0][0]) if heap else f)
    return incumbent.found(True, None)


def dfs(sem: Semantics, goal, bound: Bound, limits: Limits, c: Counters, first: bool = False,
        store: Store | None = None, dive_after: int | None = None, upper: int | None = None) -> Found:
    """The paper's depth-first branch-and-bound (appendix B, Algorithm "Time optimal reachability").

    ``explored`` holds each state with the earliest time it was explored at; a successor it
    covers (reached no earlier, or dominated by :mod:`swa.dominance`'s relation) is dominated.
    ``keepExploring`` is the admissible bound: a state whose time plus bound
    cannot beat the best solution so far is cut. Children are tried in order of time + bound,
    so good solutions come early and the cut bites sooner. With ``first``, the search stops at
    the first goal state reached (not proven optimal). ``store``, ``dive_after`` and ``upper`` as for
    :func:`astar`.
    """
    is_goal = sem.goal_test(goal)
    s0 = sem.initial()
    if is_goal(s0[0]):
        return Found(0, (), True, None)
    h0 = bound(s0)
    best = Incumbent(INF if upper is None else upper)
    if h0 >= best.time:
        return Found(None, (), True, None)
    dive_at, stage = None if first else dive_after, 0
    improver = None if dive_at is None else improver_for(sem, is_goal)
    explored = TimeStore() if store is None else store
    explored.add(s0, 0)
    c.stored = 1
    # stack frames: [state, time, children, next index, action that led here]
    stack: list[list] = []
    f = h0  # the estimate of the child being explored
    try:
        stack.append([s0, 0, _ordered(sem, is_goal, s0, 0, bound, explored, limits, c), 0, None])
        while stack:
            limits.tick(c)
            if dive_at is not None and c.explored >= dive_at:
                dive_at = _dive(sem, is_goal, bound, h0, best, limits, c, stage, improver)
                stage += 1
            frame = stack[-1]
            children = frame[2]
            if frame[3] >= len(children):
                stack.pop()
                continue
            f, nt, action, nxt = children[frame[3]]
            frame[3] += 1
            if f >= best.time:
                stack.pop()  # children are sorted by f: none of the rest can do better
                continue
            if is_goal(nxt[0]):
                best.time = nt
                best.actions = tuple(fr[4] for fr in stack[1:]) + (action,)
                if first:
                    break
                continue
            if explored.covers(nxt, nt, action is not None):
                continue
            explored.add(nxt, nt, action is not None)
            c.stored = len(explored)
            c.explored += 1
            stack.append([nxt, nt, _ordered(sem, is_goal, nxt, nt, bound, explored, limits, c), 0, action])
    except LimitReached as hit:  # the child being explored and the stack's next children: "Lower bounds"
        pending = [fr[2][fr[3]][0] for fr in stack if fr[3] < len(fr[2])]
        return best.found(False, hit.args[0], min([f, *pending]))
    return best.found(True, None)


def _dive(sem: Semantics, is_goal: Callable, bound: Bound, h0: float, best: Incumbent, limits: Limits,
          c: Counters, stage: int, improver: Improver) -> int | None:
    """Dive number ``stage`` (module docstring): beam searches of the widths :func:`dive_widths`
    from the initial state (whose bound is ``h0``), improving ``best``; each expanded state counts
    as explored. A state met again in a beam no earlier than before is dropped (each beam ends:
    a state comes back only earlier), and so is one whose time + bound cannot beat ``best``. With
    :func:`dive_diverse`, a depth keeps only the best ranked state of each location vector, then
    the width's best of those. Returns the explored count for the next dive, or None: no more
    dives (a beam never had to drop a state for its width, so a wider one would run the same, or
    ``best`` meets ``h0``). With :func:`dive_improves`, ``improver`` then searches for a better run
    near ``best``'s, for as many successor computations as the dive's expansions (and its share,
    :meth:`swa.improve.Improver.run`)."""
    s0 = sem.initial()
    start = c.explored
    for width in dive_widths(stage):
        if best.time <= h0:
            return None
        truncated = False
        seen = {s0: 0}
        level: list[tuple[float, int, State, tuple[Action, ...]]] = [(h0, 0, s0, ())]
        while level:
            below: dict[State, tuple[float, int, tuple[Action, ...]]] = {}
            for _, t, s, actions in level:
                limits.tick(c)
                c.explored += 1
                for action, nxt, d in sem.successors(s):
                    limits.tick(c)
                    nt = t + d
                    if is_goal(nxt[0]):
                        if nt < best.time:
                            best.time, best.actions = nt, actions + (action,)
                        continue
                    known = seen.get(nxt)
                    if known is not None and known <= nt:
                        continue
                    seen[nxt] = nt
                    f = nt + bound(nxt)
                    if f < best.time:
                        below[nxt] = (f, nt, actions + (action,))
            ranked = sorted(below.items(), key=lambda item: (item[1][0], item[1][1]))
            if dive_diverse(stage):
                ranked = _first_per_locations(ranked)
            truncated = truncated or len(ranked) > width
            level = [(f, nt, nxt, actions) for nxt, (f, nt, actions) in ranked[:width] if f < best.time]
        if not truncated:
            return None  # a wider beam would keep the same states
    if best.time > h0 and dive_improves(stage):
        improver.run(best, c.explored - start, limits, c)
    return None if best.time <= h0 else 2 * c.explored


def _ordered(sem: Semantics, is_goal: Callable, s: State, t: int, bound: Bound, explored: Store,
             limits: Limits, c: Counters) -> list[tuple]:
    """Successors as ``(time + bound, time, action, state)``, best first.

    Successors already dominated (explored no later) or with an infinite bound are dropped here,
    before their bound is computed; a dominated state stays dominated, so this loses nothing.
    """
    out = [(nt + h, nt, i, action, nxt)
           for i, (action, nxt, nt, h) in enumerate(_promising(sem, is_goal, bound, explored, s, t, limits, c))]
    out.sort(key=lambda x: (x[0], x[2]))
    return [(f, nt, action, nxt) for f, nt, _, action, nxt in out]


def _promising(sem: Semantics, is_goal: Callable, bound: Bound, seen: Store, s: State, t: int,
               limits: Limits, c: Counters):
    """Successors ``(action, state, time, bound)`` not dominated in ``seen`` and with a finite
    bound; goal states get bound 0. Shared by A* and the DFS."""
    covers = seen.covers
    for action, nxt, d in sem.successors(s):
        limits.tick(c)
        nt = t + d
        if covers(nxt, nt, action is not None):
            continue
        h = 0 if is_goal(nxt[0]) else bound(nxt)
        if h != INF:
            yield action, nxt, nt, h
