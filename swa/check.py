"""The checking API: reachability and time-optimal reachability of a goal, with a replayed trace."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from fractions import Fraction

import swa.search as python_loops
from swa.bounds import Bound, combined_bound
from swa.console import EXIT_LIMIT, EXIT_NEGATIVE, EXIT_OK
from swa.dominance import TimeStore, store_for
from swa.memory import deep_size
from swa.model import GoalAtom, Model
from swa.reduction import Reduced
from swa.search import DIVE_AFTER, Counters, Found, Limits, Store, bfs
from swa.semantics import Semantics
from swa.trace import Step, TraceError, realize, replay

try:
    import swa._search as compiled_loops
except ImportError:  # a checkout that pip has not built: the pure-Python loops run
    compiled_loops = None

ALGORITHMS = ("bfs", "dfs", "astar")
OPTIMAL_ALGORITHMS = ("dfs", "astar")


@dataclass(frozen=True)
class Stats:
    algorithm: str
    states_explored: int
    states_stored: int
    seconds: float
    dominance: str = "time"
    """``time`` (same state, later) or ``clock`` (the left-shift relation of :mod:`swa.dominance`)."""
    store_bytes: int | None = None
    """With ``measure_memory``: the deep size of the store of states at the end (:mod:`swa.memory`)."""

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
    below: Fraction | None = None
    """The search's ``below``: goals only before this time were searched for."""
    lower_bound: Fraction | None = None
    """With ``optimal``, when a limit stopped the search (no ``below``): no goal is reached before this
    time (:mod:`swa.search`, "Lower bounds at a limit"); else None."""

    @property
    def exit_code(self) -> int:
        return {"reached": EXIT_OK, "unreachable": EXIT_NEGATIVE, "limit": EXIT_LIMIT}[self.status]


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
    reduce: bool = True,
    clock_dominance: bool = True,
    measure_memory: bool = False,
    compiled: bool = True,
    clock: Callable[[], float] = time.perf_counter,
    bound: Bound | None = None,
    below: Fraction | int | None = None,
) -> Result:
    """Is ``goal`` (default: the model's) reachable, and, with ``optimal``, how fast at best?

    With ``optimal``, ``dfs`` (the paper's branch-and-bound) or ``astar`` (the default) find the
    time-optimal trace; ``bfs`` cannot (ValueError). Without it, every algorithm stops at the
    first goal state it finds (default ``bfs``) and the time is that of the trace found.
    ``timeout`` (seconds) must be finite and >= 0, ``max_states`` an integer >= 1 (ValueError).
    ``use_automatic_bound=False`` (no automatic bounds and no anytime dive, :mod:`swa.search`),
    ``reduce=False`` (no partial-order reduction,
    :mod:`swa.reduction`) and ``clock_dominance=False`` (time dominance only, :mod:`swa.dominance`)
    give the plain reference search the strong one is cross-checked against. ``measure_memory``
    fills ``stats.store_bytes`` (dfs, astar; a walk over every stored state at the end).
    ``compiled=False`` runs the pure-Python engine alone (the reference the compiled core,
    :mod:`swa._core`, is cross-checked against: same answers, same state counts).
    ``clock`` measures ``timeout`` and ``stats.seconds``: wall-clock seconds by default,
    ``time.thread_time`` for CPU seconds of the calling thread (:class:`swa.search.Limits`).
    ``bound``: one more admissible lower bound on the time still needed from a state (in the scaled
    units of :class:`swa.semantics.Semantics`; ``INF`` for a state from which the goal is unreachable,
    which the search then drops), trusted like a declared bound; dfs and astar use the largest.
    ``below`` (with ``optimal``; a number > 0): only goals reached before that time are searched for,
    as if a run of that time were known (:mod:`swa.search`, "Below a time"): status ``reached`` with
    the optimum when it is below, ``unreachable`` (``reachable`` None, ``below`` in the result) when no
    goal is reached before it.
    """
    goal = model.goal if goal is None else goal
    if not goal:
        raise NoGoalError("no goal: declare `goal P.l && ...;` in the model or pass one")
    algorithm = algorithm or ("astar" if optimal else "bfs")
    if algorithm not in ALGORITHMS:
        raise ValueError(f"unknown algorithm {algorithm!r}; expected one of {', '.join(ALGORITHMS)}")
    if optimal and algorithm not in OPTIMAL_ALGORITHMS:
        raise ValueError(f"algorithm {algorithm!r} cannot prove optimality; with optimal use one of "
                         f"{', '.join(OPTIMAL_ALGORITHMS)}")
    if timeout is not None and not (isinstance(timeout, int | float) and math.isfinite(timeout) and timeout >= 0):
        raise ValueError(f"timeout must be a finite number of seconds >= 0, not {timeout!r}")
    if max_states is not None and not (isinstance(max_states, int) and max_states >= 1):
        raise ValueError(f"max_states must be an integer >= 1, not {max_states!r}")
    if below is not None and not (optimal and isinstance(below, int | Fraction) and below > 0):
        raise ValueError(f"below must be a positive exact time, with optimal, not {below!r}")

    def report(c: Counters, seconds: float) -> None:
        if progress is not None:
            progress(Stats(algorithm, c.explored, c.stored, seconds))

    limits = Limits(timeout, max_states, report, clock)  # the time limit counts compiling and bounds too
    sem = Semantics(model, compiled=compiled)
    overflow = sem.core.WordOverflow if sem.core else ()
    try:
        counters, store, found = _search(sem, goal, algorithm, optimal, limits, use_automatic_bound, reduce,
                                         clock_dominance, bound, below)
    except overflow:  # a time past int64 in a compiled store: the exact engine, from the start
        sem = Semantics(model, compiled=False)
        counters, store, found = _search(sem, goal, algorithm, optimal, limits, use_automatic_bound, reduce,
                                         clock_dominance, bound, below)
    stats = Stats(algorithm, counters.explored, counters.stored, limits.elapsed(),
                  store.relation, deep_size(store.containers()) if measure_memory and len(store) else None)
    initial, trace = realize(model, found.actions if found.time is not None else ())
    if found.time is not None:
        replay(model, trace)
        last = trace[-1] if trace else initial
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
        reachable=True if found.time is not None else (False if found.complete and below is None else None),
        optimal=optimal and found.complete and found.time is not None,
        time=None if found.time is None else sem.fraction(found.time),
        trace=trace,
        initial=initial,
        stats=stats,
        limit=found.limit,
        below=None if below is None else Fraction(below),
        lower_bound=sem.fraction(found.lower) if optimal and found.lower is not None and below is None else None,
    )


def _search(sem: Semantics, goal: tuple[GoalAtom, ...], algorithm: str, optimal: bool, limits: Limits,
            use_automatic_bound: bool, reduce: bool, clock_dominance: bool,
            extra: Bound | None, below: Fraction | int | None) -> tuple[Counters, Store, Found]:
    """One run of ``algorithm`` on ``sem`` (the options as for :func:`check`; ``extra``: its ``bound``)."""
    cgoal = sem.compile_goal(goal)
    explore = Reduced(sem, cgoal) if reduce else sem
    counters = Counters()
    if algorithm == "bfs":
        return counters, TimeStore(), bfs(explore, cgoal, limits, counters)
    bound = combined_bound(sem, cgoal, use_automatic_bound, extra)
    store = store_for(sem, cgoal, clock_dominance)
    compiled = sem.core is not None and compiled_loops is not None and compiled_loops.runs(store)
    loops = compiled_loops if compiled else python_loops  # swa._search: the same search over compiled stores
    search = loops.dfs if algorithm == "dfs" else loops.astar
    upper = None if below is None else math.ceil(Fraction(below) * sem.scale)  # integer times t < upper
    found = search(explore, cgoal, bound, limits, counters, first=not optimal, store=store,
                   dive_after=DIVE_AFTER if use_automatic_bound else None, upper=upper)
    return counters, store, found
