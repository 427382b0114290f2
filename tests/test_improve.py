"""The local search on the incumbent's run (swa.improve): better runs, real runs, the same on both engines."""

from __future__ import annotations

from swa import jobshop, search
from swa.improve import Improver, swap
from swa.parser import parse
from swa.semantics import Semantics
from swa.trace import realize, replay


def _improve(model, compiled: bool, budget: int) -> tuple[int, int, tuple]:
    """The first goal of a depth-first search with no bound, then the local search from it: their
    times and the improved path."""
    sem = Semantics(model, compiled=compiled)
    goal = sem.compile_goal(model.goal)
    limits, counters = search.Limits(None, None, None), search.Counters()
    first = search.dfs(sem, goal, lambda state: 0, limits, counters, first=True)
    incumbent = search.Incumbent(first.time, first.actions)
    Improver(sem, sem.goal_test(goal)).run(incumbent, budget, limits, counters)
    return first.time, incumbent.time, incumbent.actions


def test_the_local_search_finds_a_better_run_that_replays_on_both_engines():
    """5 x 4 job shop (seed 3, optimum 39): the first schedule found takes 48; moving operations of
    its critical chain gives 39, a run the independent replay accepts ending at 39; both engines
    take the same steps."""
    shop = jobshop.jobshop_model(jobshop.random_jobshop(5, 4, seed=3), bounds=False)
    fast, pure = _improve(shop, True, 3000), _improve(shop, False, 3000)
    assert fast == pure
    first, best, actions = fast
    assert (first, best) == (48, 39)
    _, steps = realize(shop, actions)
    replay(shop, steps)
    assert steps[-1].time == 39 and all(steps[-1].locations[f"J{i}"] == "done" for i in range(1, 6))


def _client(name: str, hold: int, idle: str, push: str) -> str:
    """A client of the lock: it takes it from ``idle`` (a location body), holds it ``hold``, releases it."""
    return f"""process {name} {{
  clock x;
  location idle initial {{ {idle} }}
  location crit {{ invariant x <= {hold}; }}
  location done {{ stop x; }}
  edge idle -> crit {{ sync acq!; reset x := 0; }}
  edge crit -> done {{ guard x >= {hold}; sync rel!; {push} reset x := 0; }}
}}
"""


LOCKED = parse("""
system locked;
event acq, rel;
channel q capacity 2 symbols a, b;
process Lock {
  location free initial;
  location taken;
  edge free -> taken { sync acq?; }
  edge taken -> free { sync rel?; }
}
""" + _client("P1", 4, "stop x;", "push q(a);") + _client("P2", 1, "stop x;", "push q(b);")
               + _client("P3", 2, "invariant x <= 5;", "") + """
process C {
  location start initial;
  location got;
  location done;
  edge start -> got { pop q(a); }
  edge got -> done { pop q(b); }
}
goal C.done && P3.done;
""")
"""Three clients of a lock (handshakes); P1's release pushes ``a`` and P2's ``b`` into a FIFO that C
empties in the order ``a, b``, and P3 must take the lock by time 5: P2 before P1 cannot be replayed
(C cannot pop), nor P3 after both (its invariant)."""


def test_reorderings_that_are_no_run_are_skipped():
    """On LOCKED, some neighbours of the first run need a transition that depends on the moved
    segment (the channel orders the releases) or cannot be replayed: they are dropped, and what the
    local search reports is a run that replays, the same on both engines."""
    fast, pure = _improve(LOCKED, True, 200), _improve(LOCKED, False, 200)
    assert fast == pure
    first, best, actions = fast
    assert best <= first
    _, steps = realize(LOCKED, actions)
    replay(LOCKED, steps)
    assert steps[-1].time == best and steps[-1].locations["C"] == "done"
    sem = Semantics(LOCKED)
    improver = Improver(sem, sem.goal_test(sem.compile_goal(LOCKED.goal)))
    improver.spent, improver.budget = 0, 200
    improver.limits, improver.c = search.Limits(None, None, None), search.Counters()
    run = improver.retime([a for a in actions if a is not None], None)
    chains = {}
    for i, action in enumerate(run.actions):
        if any(p == 0 for p, _ in action):
            chains.setdefault(0, []).append(i)
    lock = chains[0]  # the lock's transitions: acquire, release, per client in turn
    segments = [lock[k:k + 2] for k in range(0, len(lock), 2)]
    outcomes = []
    for a, b in zip(segments, segments[1:], strict=False):
        order = swap(run, a, b, 0, improver.links)
        outcomes.append(None if order is None else improver.retime(order, None))
    assert None in outcomes
