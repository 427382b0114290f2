"""The search layer: reachability (BFS) and time-optimal reachability (DFS branch-and-bound, A*).

All three explore the same non-lazy transition system (:mod:`swa.semantics`). A state is
identified by ``(locations, valuation, channels)``; reached again at a later (or equal) global
time it is *dominated* and not explored again (DESIGN.md). Each returns a :class:`Found` with the
actions leading to the best goal state, which :mod:`swa.trace` turns into a replayed trace.
"""

from __future__ import annotations

import heapq
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

from swa.bounds import INF, Bound
from swa.semantics import Action, Semantics, State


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


class LimitReached(Exception):
    """Raised by :meth:`Limits.tick` when a limit is hit; ``args[0]`` is ``timeout`` or ``max-states``."""


class Limits:
    """Time and state limits, plus the progress callback.

    :meth:`tick` is called for every state expanded *and every successor generated*, so the
    clock is read (every 16 calls) even inside the expansion of one state with a huge successor
    set: the time limit holds whatever the width of the model.
    """

    CLOCK_EVERY = 16

    def __init__(self, timeout: float | None, max_states: int | None,
                 progress: Callable[[Counters, float], None] | None) -> None:
        self.start = time.perf_counter()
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
        now = time.perf_counter()
        if self.progress is not None and now >= self.next_progress:
            self.progress(c, now - self.start)
            self.next_progress = now + 0.5
        if self.deadline is not None and now >= self.deadline:
            raise LimitReached("timeout")


Seen = dict[State, tuple[tuple[int, int], ...]]
"""Per state, its entries ``(time, rank)``: a time it was reached at and the rank of the step that
led there at that instant (-1: after a delay, or none; see :meth:`Semantics.successors`). The
entries form an antichain: none dominates another. A state has at most one entry per rank
and each new entry has a smaller time than the entry of its rank it replaces, so the searches
terminate."""


def dominated(seen: Seen, state: State, t: int, last: int) -> bool:
    """Whether ``state`` reached at ``t`` after ``last`` is no better than an entry in ``seen``:
    reached no later, with no fewer steps allowed (``-1`` allows all; an equal rank the same)."""
    for t0, k0 in seen.get(state, ()):
        if t0 <= t and (k0 == -1 or k0 == last):
            return True
    return False


def remember(seen: Seen, state: State, t: int, last: int) -> bool:
    """Add the entry ``(t, last)`` (not dominated), dropping those it dominates; True if ``state``
    is new."""
    old = seen.get(state)
    if old is None:
        seen[state] = ((t, last),)
        return True
    seen[state] = ((t, last),) + tuple(e for e in old if not (t <= e[0] and (last == -1 or last == e[1])))
    return False


def _path(node) -> tuple[Action, ...]:
    """The actions of a search node ``(parent node, action)``, from the initial state."""
    actions = []
    while node is not None:
        node, action = node
        actions.append(action)
    actions.pop()  # the root's (None) action
    return tuple(reversed(actions))


def bfs(sem: Semantics, goal, limits: Limits, c: Counters) -> Found:
    """Plain breadth-first reachability: the first goal state found, with its time."""
    is_goal = sem.goal_test(goal)
    s0 = sem.initial()
    if is_goal(s0[0]):
        return Found(0, (), True, None)
    seen: Seen = {s0: ((0, -1),)}
    queue = deque([(s0, 0, -1, (None, None))])
    c.stored = 1
    try:
        while queue:
            limits.tick(c)
            s, t, last, node = queue.popleft()
            c.explored += 1
            for action, nxt, d, rank in sem.successors(s, last):
                limits.tick(c)
                if dominated(seen, nxt, t + d, rank):
                    continue
                c.stored += remember(seen, nxt, t + d, rank)
                child = (node, action)
                if is_goal(nxt[0]):
                    return Found(t + d, _path(child), True, None)
                queue.append((nxt, t + d, rank, child))
    except LimitReached as hit:
        return Found(None, (), False, hit.args[0])
    return Found(None, (), True, None)


def astar(sem: Semantics, goal, bound: Bound, limits: Limits, c: Counters, first: bool = False) -> Found:
    """Best-first search on global time + an admissible bound (uniform cost when the bound is 0).

    States are re-opened when reached earlier than before, so an admissible (not necessarily
    consistent) bound suffices: the first goal state popped is time-optimal. Ties on the
    estimate go to the state with the larger time (deepest first): on the plateaus that
    max-of-remaining bounds create, this heads for a goal instead of widening the frontier.
    A popped entry is skipped when a dominating entry of its state replaced it.
    With ``first``, the search stops at the first goal state generated (not proven optimal).
    """
    is_goal = sem.goal_test(goal)
    s0 = sem.initial()
    if is_goal(s0[0]):
        return Found(0, (), True, None)
    h0 = bound(s0)
    if h0 == INF:
        return Found(None, (), True, None)
    best: Seen = {s0: ((0, -1),)}
    heap: list[tuple] = [(h0, 0, 0, s0, -1, (None, None))]  # (f, -time, tie, state, last rank, node)
    tie = 1
    c.stored = 1
    try:
        while heap:
            limits.tick(c)
            _, neg_t, _, s, last, node = heapq.heappop(heap)
            t = -neg_t
            if (t, last) not in best[s]:
                continue  # replaced by an entry that dominates it
            if is_goal(s[0]):
                return Found(t, _path(node), True, None)
            c.explored += 1
            for action, nxt, nt, rank, h in _promising(sem, is_goal, bound, best, s, t, last, limits, c):
                c.stored += remember(best, nxt, nt, rank)
                child = (node, action)
                if first and h == 0 and is_goal(nxt[0]):
                    return Found(nt, _path(child), True, None)
                heapq.heappush(heap, (nt + h, -nt, tie, nxt, rank, child))
                tie += 1
    except LimitReached as hit:
        return Found(None, (), False, hit.args[0])
    return Found(None, (), True, None)


def dfs(sem: Semantics, goal, bound: Bound, limits: Limits, c: Counters, first: bool = False) -> Found:
    """The paper's depth-first branch-and-bound (appendix B, Algorithm "Time optimal reachability").

    ``explored`` maps a state to the earliest time it was explored at; a successor reached no
    earlier is dominated. ``keepExploring`` is the admissible bound: a state whose time plus bound
    cannot beat the best solution so far is cut. Children are tried in order of time + bound,
    so good solutions come early and the cut bites sooner. With ``first``, the search stops at
    the first goal state reached (not proven optimal).
    """
    is_goal = sem.goal_test(goal)
    s0 = sem.initial()
    if is_goal(s0[0]):
        return Found(0, (), True, None)
    if bound(s0) == INF:
        return Found(None, (), True, None)
    best_time: float = INF
    best_actions: tuple[Action, ...] = ()
    explored: Seen = {s0: ((0, -1),)}
    c.stored = 1
    # stack frames: [children, next index, action that led here]
    try:
        stack: list[list] = [[_ordered(sem, is_goal, s0, 0, -1, bound, explored, limits, c), 0, None]]
        while stack:
            limits.tick(c)
            frame = stack[-1]
            children = frame[0]
            if frame[1] >= len(children):
                stack.pop()
                continue
            f, nt, action, nxt, rank = children[frame[1]]
            frame[1] += 1
            if f >= best_time:
                stack.pop()  # children are sorted by f: none of the rest can do better
                continue
            if is_goal(nxt[0]):
                best_time = nt
                best_actions = tuple(fr[2] for fr in stack[1:]) + (action,)
                if first:
                    break
                continue
            if dominated(explored, nxt, nt, rank):
                continue
            c.stored += remember(explored, nxt, nt, rank)
            c.explored += 1
            stack.append([_ordered(sem, is_goal, nxt, nt, rank, bound, explored, limits, c), 0, action])
    except LimitReached as hit:
        return Found(None if best_time == INF else int(best_time), best_actions, False, hit.args[0])
    return Found(None if best_time == INF else int(best_time), best_actions, True, None)


def _ordered(sem: Semantics, is_goal: Callable, s: State, t: int, last: int, bound: Bound, explored: Seen,
             limits: Limits, c: Counters) -> list[tuple]:
    """Successors as ``(time + bound, time, action, state, rank)``, best first.

    Successors already dominated or with an infinite bound are dropped here, before their bound
    is computed; a dominated state stays dominated, so this loses nothing.
    """
    out = [(nt + h, nt, i, action, nxt, rank)
           for i, (action, nxt, nt, rank, h) in enumerate(_promising(sem, is_goal, bound, explored, s, t, last,
                                                                      limits, c))]
    out.sort(key=lambda x: (x[0], x[2]))
    return [(f, nt, action, nxt, rank) for f, nt, _, action, nxt, rank in out]


def _promising(sem: Semantics, is_goal: Callable, bound: Bound, seen: Seen, s: State, t: int, last: int,
               limits: Limits, c: Counters):
    """Successors ``(action, state, time, rank, bound)`` not dominated by ``seen`` and with a finite
    bound; goal states get bound 0. Shared by A* and the DFS."""
    for action, nxt, d, rank in sem.successors(s, last):
        limits.tick(c)
        nt = t + d
        if dominated(seen, nxt, nt, rank):
            continue
        h = 0 if is_goal(nxt[0]) else bound(nxt)
        if h != INF:
            yield action, nxt, nt, rank, h
