"""The checking API: reachability and time-optimal reachability of a goal, with a replayed trace."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from fractions import Fraction

from swa.bounds import combined_bound
from swa.model import GoalAtom, Model
from swa.search import Counters, Limits, astar, bfs, dfs
from swa.semantics import Semantics
from swa.trace import Step, TraceError, initial_step, realize, replay

ALGORITHMS = ("bfs", "dfs", "astar")


@dataclass(frozen=True)
class Stats:
    algorithm: str
    states_explored: int
    states_stored: int
    seconds: float

    @property
    def states_per_second(self) -> float:
        return self.states_explored / self.seconds if self.seconds > 0 else 0.0


@dataclass(frozen=True)
class Result:
    """What a check found. ``time`` is exact; ``optimal`` means proven time-optimal."""

    model: Model
    goal: tuple[GoalAtom, ...]
    status: str
    """``reached``, ``unreachable`` (proved) or ``limit`` (a resource limit stopped the search)."""
    reachable: bool | None
    optimal: bool
    time: Fraction | None
    trace: tuple[Step, ...]
    initial: Step
    stats: Stats
    limit: str | None = None

    @property
    def exit_code(self) -> int:
        return {"reached": 0, "unreachable": 1, "limit": 3}[self.status]


class NoGoalError(ValueError):
    """The model declares no goal and none was given."""


def check(
    model: Model,
    goal: tuple[GoalAtom, ...] | None = None,
    *,
    optimal: bool = False,
    algorithm: str | None = None,
    timeout: float | None = None,
    max_states: int | None = None,
    progress: Callable[[Stats], None] | None = None,
    use_automatic_bound: bool = True,
) -> Result:
    """Is ``goal`` (default: the model's) reachable, and, with ``optimal``, how fast at best?

    ``bfs`` answers reachability only (its time is that of the trace it found); ``dfs`` (the
    paper's branch-and-bound) and ``astar`` find the time-optimal trace.
    """
    goal = model.goal if goal is None else goal
    if not goal:
        raise NoGoalError("no goal: declare `goal P.l && ...;` in the model or pass one")
    algorithm = algorithm or ("astar" if optimal else "bfs")
    if algorithm not in ALGORITHMS:
        raise ValueError(f"unknown algorithm {algorithm!r}; expected one of {', '.join(ALGORITHMS)}")
    sem = Semantics(model)
    cgoal = sem.compile_goal(goal)
    counters = Counters()

    def report(c: Counters, seconds: float) -> None:
        if progress is not None:
            progress(Stats(algorithm, c.explored, c.stored, seconds))

    limits = Limits(timeout, max_states, report)
    if algorithm == "bfs":
        found = bfs(sem, cgoal, limits, counters)
    else:
        bound = combined_bound(sem, cgoal, use_automatic_bound)
        search = dfs if algorithm == "dfs" else astar
        found = search(sem, cgoal, bound, limits, counters)
    stats = Stats(algorithm, counters.explored, counters.stored, time.perf_counter() - limits.start)
    trace: tuple[Step, ...] = ()
    if found.time is not None:
        trace = realize(model, found.actions)
        replay(model, trace)
        last = trace[-1] if trace else initial_step(model)
        if last.time != sem.fraction(found.time):
            raise TraceError(f"trace ends at {last.time}, search reported {sem.fraction(found.time)}")
        if any(last.locations[g.process] != g.location for g in goal):
            raise TraceError("trace does not end in the goal")
    if not found.complete:
        status = "limit"
    else:
        status = "reached" if found.time is not None else "unreachable"
    return Result(
        model=model,
        goal=goal,
        status=status,
        reachable=True if found.time is not None else (False if found.complete else None),
        optimal=found.complete and found.time is not None and algorithm != "bfs",
        time=None if found.time is None else sem.fraction(found.time),
        trace=trace,
        initial=initial_step(model),
        stats=stats,
        limit=found.limit,
    )
