"""The local search on the incumbent's run (swa.improve): better runs, real runs, the same on both engines."""

from __future__ import annotations

import pytest
import random_models
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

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


def _replayed(model, budget: int) -> tuple[int, int, list, tuple]:
    """:func:`_improve` on both engines, which must agree, and the improved path realized and
    replayed by the independent checker (swa.trace), ending at the reported time: the first time,
    the improved one, the replayed steps and the improved path."""
    fast, pure = _improve(model, True, budget), _improve(model, False, budget)
    assert fast == pure
    first, best, actions = fast
    assert best <= first
    _, steps = realize(model, actions)
    replay(model, steps)
    assert steps[-1].time == Semantics(model).fraction(best)
    return first, best, steps, actions


def test_the_local_search_finds_a_better_run_that_replays_on_both_engines():
    """5 x 4 job shop (seed 3, optimum 39): the first schedule found takes 48; moving operations of
    its critical chain gives 39, a run the independent replay accepts ending at 39; both engines
    take the same steps."""
    shop = jobshop.jobshop_model(jobshop.random_jobshop(5, 4, seed=3), bounds=False)
    first, best, steps, _ = _replayed(shop, 3000)
    assert (first, best) == (48, 39)
    assert all(steps[-1].locations[f"J{i}"] == "done" for i in range(1, 6))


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
    _, _, steps, actions = _replayed(LOCKED, 200)
    assert steps[-1].locations["C"] == "done"
    improver, _ = _unlimited(LOCKED)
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


def _unlimited(model) -> tuple[Improver, list]:
    """An improver on ``model`` with no budget limit, and the discrete transitions of the first goal
    of a depth-first search with no bound."""
    sem = Semantics(model)
    goal = sem.compile_goal(model.goal)
    limits, counters = search.Limits(None, None, None), search.Counters()
    first = search.dfs(sem, goal, lambda state: 0, limits, counters, first=True)
    improver = Improver(sem, sem.goal_test(goal))
    improver.spent, improver.budget, improver.limits, improver.c = 0, 10**12, limits, counters
    return improver, [a for a in first.actions if a is not None]


def _walk(model, steps: int, seed: int):
    """An improver on ``model`` with no budget limit, and ``steps`` random neighbours from the first
    goal of a depth-first search (fewer where a run has none): each one's order."""
    import random

    improver, actions = _unlimited(model)
    run = improver.replay(actions, None)
    rng, orders = random.Random(seed), []
    for _ in range(steps):
        options = list(improver.moves(run))
        if not options:
            break
        order = options[rng.randrange(len(options))][1]
        orders.append(order)
        run = improver.replay(order, None) or run
    return improver, orders


def _compiled(improver: Improver, actions: list):
    """``actions`` as an order of the compiled walk (:class:`swa._improve.Walk`: their codes), with the
    walk loaded; None where it is not built."""
    from array import array

    if improver.walk is None:
        return None
    links = improver.links
    for action in actions:
        links.timing(action)
    improver.walk.load(links.tables)
    return array("q", [links.codes[a] for a in actions])


def _as_actions(improver: Improver, moves: list) -> list:
    """The compiled walk's neighbours with codes read back as actions."""
    of = improver.links.actions
    return [((r, tuple(of[k] for k in a), tuple(of[k] for k in b)), [of[k] for k in order])
            for (r, a, b), order in moves]


def _same_walk(improver: Improver, actions: list, caps) -> None:
    """The compiled walk's estimate, makespans (capped by each of ``caps``: a function of the
    estimate's time) and neighbours of the order ``actions`` are the Python ones."""
    codes = _compiled(improver, actions)
    python = improver.estimate(actions, None)
    if codes is None:
        return
    fast = improver.walk.estimate(codes, None)
    assert (fast.actions, fast.times, fast.time) == (python.actions, python.times, python.time)
    assert [[(fast.preds[m], fast.things[m]) for m in range(fast.offsets[i], fast.offsets[i + 1])]
            for i in range(len(fast.codes))] == python.preds
    for cap in caps(python.time):
        expected = improver.makespan(actions, cap)
        assert improver.walk.makespan(codes, cap) == expected
        capped = improver.walk.estimate(codes, cap)
        assert (None if capped is None else capped.time) == expected
    assert _as_actions(improver, improver.walk.moves(fast)) == list(improver.moves(python))


def test_estimates_of_job_shop_orders_are_their_replays():
    """On a job shop every estimate is the replay: the same transitions, firing times and makespan;
    the compiled walk (where built) gives the Python walk's estimates, makespans with and without a
    cap, and neighbours."""
    shop = jobshop.jobshop_model(jobshop.random_jobshop(6, 5, seed=4), bounds=False)
    improver, orders = _walk(shop, 60, seed=1)
    for order in orders:
        guess, real = improver.estimate(order, None), improver.replay(order, None)
        assert (guess.actions, guess.times, guess.time) == (real.actions, real.times, real.time)
        assert improver.makespan(order, None) == real.time
        _same_walk(improver, order, lambda t: (None, t, t + 1, t - 1, 0))


def test_the_compiled_walk_is_the_python_one_on_locks_and_shops():
    """LOCKED (handshakes, a channel, a lock's cycle), the preemptive job shop (stopwatches) and
    random job shops of 3-8 jobs on 2-5 machines: along random walks, the compiled walk's estimates,
    makespans and neighbours are the Python walk's."""
    pytest.importorskip("swa._improve")
    shops = [jobshop.jobshop_model(jobshop.random_jobshop(3 + seed % 6, 2 + seed % 4, seed=seed), bounds=False)
             for seed in range(10)]
    preemptive = parse(open("models/jobshop/preemptive.swa").read())
    neighbours = 0
    for model in [LOCKED, preemptive, *shops]:
        improver, orders = _walk(model, 15, seed=3)
        for order in orders:
            _same_walk(improver, order, lambda t: (None, t, t + 1, 1))
            neighbours += len(list(improver.moves(improver.estimate(order, None))))
    assert neighbours > 1000


def _steps(model, compiled: bool, steps: int) -> list:
    """The first ``steps`` moves of the tabu search from the first goal of a depth-first search
    with no bound, on the compiled walk or the Python one: the current run's time and transitions
    after each."""
    improver, actions = _unlimited(model)
    if not compiled:
        improver.walk = None
    incumbent = search.Incumbent(improver.replay(actions, None).time, tuple(actions))
    improver.run(incumbent, 0, improver.limits, improver.c)  # its start, no move
    assert improver.fast == compiled
    out = []
    for _ in range(steps):
        improver._step(incumbent)
        out.append((improver.current.time, improver.current.actions))
    return out + [incumbent.time]


def test_the_compiled_walk_takes_the_python_walks_steps(monkeypatch):
    """Random job shops, kicks every 30 moves without a better run: the compiled walk and the Python
    walk make the same moves, the same kicks (one seeded generator), the same runs."""
    import swa.improve as improve

    monkeypatch.setattr(improve, "STALL", 30)
    pytest.importorskip("swa._improve")  # built by make: else only the Python walk
    for jobs, machines, seed in ((6, 4, 1), (8, 5, 2), (10, 5, 3)):
        shop = jobshop.jobshop_model(jobshop.random_jobshop(jobs, machines, seed=seed), bounds=False)
        fast, pure = _steps(shop, True, 150), _steps(shop, False, 150)
        assert fast == pure
        assert fast[-1] < fast[0][0]


def test_where_estimates_are_wrong_only_replayed_runs_are_reported():
    """A preemptive job shop (stopwatches: a job's clock stops while it waits): estimates that count
    every clock as running disagree with some replays. Whatever the local search decides, what it
    reports replays in the independent checker at its time, the same on both engines."""
    model = parse(open("models/jobshop/preemptive.swa").read())
    _replayed(model, 3000)
    improver, orders = _walk(model, 40, seed=2)
    times = [(improver.estimate(order, None), improver.replay(order, None)) for order in orders]
    assert any(real is None or guess.time != real.time for guess, real in times)


def test_goes_back_to_kicked_best_runs_and_reports_only_real_runs(monkeypatch):
    """With a short stall (20 moves), the tabu search goes back to its best run moved by random
    neighbours often; it still reports only runs that replay, the same on both engines."""
    import swa.improve as improve

    monkeypatch.setattr(improve, "STALL", 20)
    kicks = []
    real_kick = Improver._kick
    monkeypatch.setattr(Improver, "_kick", lambda self: (kicks.append(self.best.time), real_kick(self)))
    shop = jobshop.jobshop_model(jobshop.random_jobshop(8, 5, seed=6), bounds=False)
    first, best, _, _ = _replayed(shop, 20000)
    assert best < first and len(kicks) >= 10


def test_the_local_search_gets_a_share_of_what_was_counted_since_it_last_ran():
    """With no budget of its own, after 3,000 successor computations of a search, the local search
    spends 1,500 more (SHARE = 2; every move's estimates charged), then nothing when called again
    at once."""
    import swa.improve as improve

    shop = jobshop.jobshop_model(jobshop.random_jobshop(8, 5, seed=6), bounds=False)
    improver, actions = _unlimited(shop)
    incumbent = search.Incumbent(improver.replay(actions, None).time, tuple(actions))
    counters = search.Counters(explored=3000)
    improver.run(incumbent, 0, improver.limits, counters)
    assert improve.SHARE == 2 and 1500 <= counters.explored - 3000 < 1600
    spent = counters.explored
    improver.run(incumbent, 0, improver.limits, counters)
    assert counters.explored == spent


def test_constants_past_int64_take_the_exact_python_makespans():
    """Durations of 2**70 time units: no compiled makespan (its tables are int64), the same steps in
    exact integers: the same schedule as with durations of 1 unit, scaled, on both engines."""
    jobs = jobshop.random_jobshop(5, 4, seed=3)
    small = _improve(jobshop.jobshop_model(jobs, bounds=False), True, 3000)
    big = [[(m, d * 2**70) for m, d in job] for job in jobs]
    first, best, _, _ = _replayed(jobshop.jobshop_model(big, bounds=False), 3000)
    assert (first, best) == (small[0] * 2**70, small[1] * 2**70) == (48 * 2**70, 39 * 2**70)


@pytest.mark.slow
@settings(max_examples=60, deadline=None, suppress_health_check=list(HealthCheck))
@given(random_models.models(), st.randoms(use_true_random=False))
def test_the_compiled_walk_is_the_python_one_on_random_models(model, rng):
    """Random networks (shared clocks, handshakes, channels): for any order of a run's transitions,
    the compiled walk's estimate, makespans (capped or not: None once a firing time reaches the cap)
    and neighbours are the Python walk's."""
    improver, actions = _unlimited(model)
    for _ in range(5):
        rng.shuffle(actions)
        _same_walk(improver, actions, lambda t: (None, t, t + 1, 1))


SHARED = parse("""
system shared;
clock g;
process A {
  location a0 initial;
  location a1;
  location a2;
  edge a0 -> a1 { guard g >= 2; }
  edge a1 -> a2 { guard g >= 5; }
}
process B {
  location b0 initial;
  location b1;
  edge b0 -> b1 { guard g >= 1; }
}
goal A.a2 && B.b1;
""")
"""A clock ``g`` that two processes read and nobody resets: reading it is no reset."""


def test_reading_a_shared_clock_does_not_restart_it():
    """B fires at 1 reading ``g``; A's edges still wait for ``g`` to reach 2 and 5 from time 0 (the
    compiled makespan once counted the read as a reset: 3 and 6)."""
    improver, _ = _unlimited(SHARED)
    b, a1, a2 = ((1, 0),), ((0, 0),), ((0, 1),)
    assert improver.estimate([b, a1, a2], None).times == [1, 2, 5]
    assert improver.makespan([b, a1, a2], None) == 5 == improver.replay([b, a1, a2], None).time
    codes = _compiled(improver, [b, a1, a2])
    if codes is not None:
        assert improver.walk.estimate(codes, None).times == [1, 2, 5]
