"""The search layer: reachability (BFS) and time-optimal reachability (DFS branch-and-bound, A*).

All three explore the same non-lazy transition system (:mod:`swa.semantics`). A state is
identified by ``(locations, valuation, channels)``; reached again at a later (or equal) global
time it is *dominated* and not explored again (docs/design.md). Each returns a :class:`Found` with the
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


class Limits:
    """Time and state limits, plus the progress callback; checked every 256 expansions."""

    def __init__(self, timeout: float | None, max_states: int | None,
                 progress: Callable[[Counters, float], None] | None) -> None:
        self.start = time.perf_counter()
        self.deadline = None if timeout is None else self.start + timeout
        self.max_states = max_states
        self.progress = progress
        self.next_progress = self.start + 0.5
        self.hit: str | None = None

    def exceeded(self, c: Counters) -> bool:
        if self.max_states is not None and c.stored >= self.max_states:
            self.hit = "max-states"
            return True
        if c.explored & 255:
            return False
        now = time.perf_counter()
        if self.progress is not None and now >= self.next_progress:
            self.progress(c, now - self.start)
            self.next_progress = now + 0.5
        if self.deadline is not None and now >= self.deadline:
            self.hit = "timeout"
            return True
        return False


def _path(parents: dict, key: State) -> tuple[Action, ...]:
    actions = []
    while True:
        parent, action = parents[key]
        if parent is None:
            break
        actions.append(action)
        key = parent
    return tuple(reversed(actions))


def bfs(sem: Semantics, goal, limits: Limits, c: Counters) -> Found:
    """Plain breadth-first reachability: the first goal state found, with its time."""
    is_goal = sem.goal_test(goal)
    s0 = sem.initial()
    if is_goal(s0[0]):
        return Found(0, (), True, None)
    parents: dict[State, tuple[State | None, Action]] = {s0: (None, None)}
    times = {s0: 0}
    queue = deque([s0])
    c.stored = 1
    while queue:
        if limits.exceeded(c):
            return Found(None, (), False, limits.hit)
        s = queue.popleft()
        c.explored += 1
        t = times[s]
        for action, nxt, d in sem.successors(s):
            if nxt in parents:
                continue
            parents[nxt] = (s, action)
            times[nxt] = t + d
            c.stored += 1
            if is_goal(nxt[0]):
                return Found(t + d, _path(parents, nxt), True, None)
            queue.append(nxt)
    return Found(None, (), True, None)


def astar(sem: Semantics, goal, bound: Bound, limits: Limits, c: Counters) -> Found:
    """Best-first search on global time + an admissible bound (uniform cost when the bound is 0).

    States are re-opened when reached earlier than before, so an admissible (not necessarily
    consistent) bound suffices: the first goal state popped is time-optimal. Ties on the
    estimate go to the state with the larger time (deepest first): on the plateaus that
    max-of-remaining bounds create, this heads for a goal instead of widening the frontier.
    """
    is_goal = sem.goal_test(goal)
    s0 = sem.initial()
    h0 = bound(s0)
    if h0 == INF:
        return Found(None, (), True, None)
    best: dict[State, int] = {s0: 0}
    parents: dict[State, tuple[State | None, Action]] = {s0: (None, None)}
    heap: list[tuple[float, int, int, State]] = [(h0, 0, 0, s0)]  # (f, -time, tie, state)
    tie = 1
    c.stored = 1
    while heap:
        if limits.exceeded(c):
            return Found(None, (), False, limits.hit)
        _, neg_t, _, s = heapq.heappop(heap)
        t = -neg_t
        if t > best[s]:
            continue
        if is_goal(s[0]):
            return Found(t, _path(parents, s), True, None)
        c.explored += 1
        for action, nxt, nt, h in _promising(sem, is_goal, bound, best, s, t):
            if nxt not in best:
                c.stored += 1
            best[nxt] = nt
            parents[nxt] = (s, action)
            heapq.heappush(heap, (nt + h, -nt, tie, nxt))
            tie += 1
    return Found(None, (), True, None)


def dfs(sem: Semantics, goal, bound: Bound, limits: Limits, c: Counters) -> Found:
    """The paper's depth-first branch-and-bound (appendix B, Algorithm "Time optimal reachability").

    ``explored`` maps a state to the earliest time it was explored at; a successor reached no
    earlier is dominated. ``keepExploring`` is the admissible bound: a state whose time plus bound
    cannot beat the best solution so far is cut. Children are tried in order of time + bound,
    so good solutions come early and the cut bites sooner.
    """
    is_goal = sem.goal_test(goal)
    s0 = sem.initial()
    if is_goal(s0[0]):
        return Found(0, (), True, None)
    if bound(s0) == INF:
        return Found(None, (), True, None)
    best_time: float = INF
    best_actions: tuple[Action, ...] = ()
    explored: dict[State, int] = {s0: 0}
    c.stored = 1
    # stack frames: [state, time, children, next index, action that led here]
    stack: list[list] = [[s0, 0, _ordered(sem, is_goal, s0, 0, bound, explored), 0, None]]
    while stack:
        if limits.exceeded(c):
            return Found(None if best_time == INF else int(best_time), best_actions, False, limits.hit)
        frame = stack[-1]
        children = frame[2]
        if frame[3] >= len(children):
            stack.pop()
            continue
        f, nt, action, nxt = children[frame[3]]
        frame[3] += 1
        if f >= best_time:
            stack.pop()  # children are sorted by f: none of the rest can do better
            continue
        if is_goal(nxt[0]):
            best_time = nt
            best_actions = tuple(fr[4] for fr in stack[1:]) + (action,)
            continue
        seen = explored.get(nxt)
        if seen is not None and seen <= nt:
            continue
        if seen is None:
            c.stored += 1
        explored[nxt] = nt
        c.explored += 1
        stack.append([nxt, nt, _ordered(sem, is_goal, nxt, nt, bound, explored), 0, action])
    return Found(None if best_time == INF else int(best_time), best_actions, True, None)


def _ordered(sem: Semantics, is_goal: Callable, s: State, t: int, bound: Bound, explored: dict) -> list[tuple]:
    """Successors as ``(time + bound, time, action, state)``, best first.

    Successors already dominated (explored no later) or with an infinite bound are dropped here,
    before their bound is computed; a dominated state stays dominated, so this loses nothing.
    """
    out = [(nt + h, nt, i, action, nxt)
           for i, (action, nxt, nt, h) in enumerate(_promising(sem, is_goal, bound, explored, s, t))]
    out.sort(key=lambda x: (x[0], x[2]))
    return [(f, nt, action, nxt) for f, nt, _, action, nxt in out]


def _promising(sem: Semantics, is_goal: Callable, bound: Bound, seen: dict, s: State, t: int):
    """Successors ``(action, state, time, bound)`` not dominated by ``seen`` (a state reached no
    later) and with a finite bound; goal states get bound 0. Shared by A* and the DFS."""
    for action, nxt, d in sem.successors(s):
        nt = t + d
        old = seen.get(nxt)
        if old is not None and old <= nt:
            continue
        h = 0 if is_goal(nxt[0]) else bound(nxt)
        if h != INF:
            yield action, nxt, nt, h
