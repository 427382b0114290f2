"""Random small networks of stopwatch automata (hypothesis strategies) and hand-built models."""

from __future__ import annotations

from dataclasses import replace
from fractions import Fraction

from hypothesis import strategies as st

from swa.model import (
    Atom,
    BoundTerm,
    Channel,
    ChannelOp,
    Edge,
    GoalAtom,
    Location,
    LocationSet,
    Model,
    Process,
    Remaining,
    Reset,
    SumEntry,
    Sync,
)

EVENTS = ("a", "b")
CHANNEL = Channel("q", 2, ("s", "t"))


@st.composite
def atoms(draw, clocks, ops=("==", "<=", ">=")):
    clock = draw(st.sampled_from(clocks))
    op = draw(st.sampled_from(ops))
    low = 0 if op == "<=" else 1
    return Atom(clock, op, Fraction(draw(st.integers(low, 4)), draw(st.sampled_from([1, 2]))))


@st.composite
def processes(draw, name: str, global_clocks: tuple[str, ...]):
    local = tuple(f"{name}.x{i}" for i in range(draw(st.integers(1, 2))))
    clocks = local + global_clocks
    n = draw(st.integers(2, 4))
    names = [f"l{i}" for i in range(n)]
    locations = tuple(
        Location(
            names[i],
            initial=i == 0,
            urgent=draw(st.booleans()) and draw(st.booleans()) and draw(st.booleans()),
            invariant=(draw(atoms(clocks, ops=("<=",))),) if draw(st.integers(0, 3)) == 0 else (),
            stopped=(draw(st.sampled_from(clocks)),) if i and draw(st.integers(0, 2)) == 0 else (),
        )
        for i in range(n)
    )
    # a chain l0 -> l1 -> ... keeps the goal (a late location) often reachable; extra edges add choice
    pairs = [(names[i], names[i + 1]) for i in range(n - 1)]
    pairs += [(draw(st.sampled_from(names)), draw(st.sampled_from(names))) for _ in range(draw(st.integers(0, 4)))]
    edges = []
    for source, target in pairs:
        sync = None
        if draw(st.integers(0, 4)) == 0:
            sync = Sync(draw(st.sampled_from(EVENTS)), draw(st.booleans()))
        ops = ()
        if draw(st.integers(0, 4)) == 0:
            ops = (ChannelOp("q", draw(st.booleans()), draw(st.sampled_from(CHANNEL.symbols))),)
        resets = tuple(
            Reset(c, Fraction(draw(st.integers(0, 2))))
            for c in sorted(set(draw(st.lists(st.sampled_from(local), max_size=2))))
        )
        guard = tuple(draw(st.lists(atoms(clocks, ops=("==", ">=", ">=", "<=")), min_size=1, max_size=2)))
        edges.append(Edge(source, target, guard=guard, sync=sync, channel_ops=ops, resets=resets))
    return Process(name, clocks=local, locations=locations, edges=tuple(edges))


@st.composite
def models(draw):
    global_clocks = ("g",) if draw(st.booleans()) else ()
    procs = tuple(draw(processes(f"P{i}", global_clocks)) for i in range(draw(st.integers(1, 3))))
    goal = []
    for p in procs:
        if not goal or draw(st.booleans()):
            goal.append(GoalAtom(p.name, draw(st.sampled_from([loc.name for loc in p.locations[1:]][-2:]))))
    return Model("random", clocks=global_clocks, events=EVENTS, channels=(CHANNEL,), processes=procs,
                 goal=tuple(goal))


@st.composite
def declared_models(draw, base):
    """A model of the strategy ``base`` with one to four random ``remaining`` declarations (max and
    additive forms, conditions on random location sets, constants 0 to 6 in halves): often
    inadmissible, so they test that the engines evaluate them alike (swa.bounds.declared_bound),
    not the optimum."""
    model = draw(base)
    clocks = (*model.clocks, *(c for p in model.processes for c in p.clocks))

    def term():
        const = Fraction(draw(st.integers(0, 6)), draw(st.sampled_from([1, 2])))
        return BoundTerm(const, draw(st.sampled_from((None, *clocks))))

    def location_set(proc):
        names = [loc.name for loc in proc.locations]
        return LocationSet(proc.name, tuple(draw(st.lists(st.sampled_from(names), min_size=1, unique=True))))

    declarations = []
    for _ in range(draw(st.integers(1, 4))):
        when = tuple(location_set(draw(st.sampled_from(model.processes))) for _ in range(draw(st.integers(0, 2))))
        offset = Fraction(draw(st.integers(-2, 2)))
        if draw(st.booleans()):
            declarations.append(Remaining(tuple(term() for _ in range(draw(st.integers(1, 3)))), offset, when))
            continue
        chosen = {}
        for _ in range(draw(st.integers(1, 3))):
            proc = draw(st.sampled_from(model.processes))
            chosen[proc.name, draw(st.sampled_from(proc.locations)).name] = term()
        entries = tuple(SumEntry(p, loc, t) for (p, loc), t in chosen.items())
        declarations.append(Remaining((), offset, when, sum=entries))
    return replace(model, remaining=tuple(declarations))


def jobshop_model(jobs: list[list[tuple[int, int]]]) -> Model:
    """A non-preemptive job shop built directly as a model (machines taken by handshakes)."""
    procs, goal, machines = [], [], sorted({m for ops in jobs for m, _ in ops})
    for j, ops in enumerate(jobs):
        name, x = f"J{j}", f"J{j}.x"
        locs, edges, prev = [Location("start", initial=True)], [], "start"
        for i, (m, d) in enumerate(ops):
            locs += [Location(f"op{i}", invariant=(Atom(x, "<=", Fraction(d)),)), Location(f"done{i}")]
            edges += [
                Edge(prev, f"op{i}", sync=Sync(f"take{m}", True), resets=(Reset(x, Fraction(0)),)),
                Edge(f"op{i}", f"done{i}", guard=(Atom(x, ">=", Fraction(d)),), sync=Sync(f"free{m}", True)),
            ]
            prev = f"done{i}"
        procs.append(Process(name, clocks=(x,), locations=tuple(locs), edges=tuple(edges)))
        goal.append(GoalAtom(name, prev))
    for m in machines:
        procs.append(Process(f"M{m}", locations=(Location("idle", initial=True), Location("busy")),
                             edges=(Edge("idle", "busy", sync=Sync(f"take{m}", False)),
                                    Edge("busy", "idle", sync=Sync(f"free{m}", False)))))
    events = tuple(f"{k}{m}" for m in machines for k in ("take", "free"))
    return Model("jobshop", events=events, processes=tuple(procs), goal=tuple(goal))


@st.composite
def resource_models(draw):
    """Random networks of jobs sharing machines (``take_m!``/``release_m!`` handshakes with
    free/busy machine processes), with random guards, invariants, resets and stopped clocks:
    often a place invariant makes the machines mutually exclusive resources, sometimes a stray
    edge breaks it. They exercise the resource bound, the dominance and the partial-order
    reduction on the structure those mechanisms look for."""
    n_machines = draw(st.integers(1, 2))
    procs = []
    for j in range(draw(st.integers(2, 3))):
        name, x = f"J{j}", f"J{j}.x"
        n = draw(st.integers(3, 5))
        names = [f"l{i}" for i in range(n)]
        pairs = [(names[i], names[i + 1]) for i in range(n - 1)]
        pairs += [(draw(st.sampled_from(names)), draw(st.sampled_from(names))) for _ in range(draw(st.integers(0, 1)))]
        edges = []
        machine = 0
        for k, (source, target) in enumerate(pairs):
            if k >= n - 1:  # an extra edge: anything, it may break the machines' mutual exclusion
                kind, machine = draw(st.sampled_from(["take", "release", "none"])), draw(st.integers(0, n_machines - 1))
            elif k % 2 == 0:
                kind, machine = "take", draw(st.integers(0, n_machines - 1))
            else:
                kind = "release"
            sync = None if kind == "none" else Sync(f"{kind}{machine}", True)
            guard = tuple(draw(st.lists(atoms((x,), ops=(">=", ">=", ">=", "==", "<=")), max_size=1)))
            resets = (Reset(x, Fraction(draw(st.integers(0, 1)))),) if draw(st.integers(0, 3)) else ()
            edges.append(Edge(source, target, guard=guard, sync=sync, resets=resets))
        locations = tuple(
            Location(names[i], initial=i == 0,
                     invariant=(draw(atoms((x,), ops=("<=",))),) if draw(st.integers(0, 3)) == 0 else (),
                     stopped=(x,) if i % 2 == 0 and draw(st.integers(0, 3)) == 0 else ())
            for i in range(n)
        )
        procs.append(Process(name, clocks=(x,), locations=locations, edges=tuple(edges)))
    goal = tuple(GoalAtom(p.name, p.locations[-1].name) for p in procs)
    for m in range(n_machines):
        procs.append(Process(f"M{m}", locations=(Location("free", initial=True), Location("busy")),
                             edges=(Edge("free", "busy", sync=Sync(f"take{m}", False)),
                                    Edge("busy", "free", sync=Sync(f"release{m}", False)))))
    events = tuple(f"{k}{m}" for m in range(n_machines) for k in ("take", "release"))
    return Model("resources", events=events, processes=tuple(procs), goal=goal)


@st.composite
def left_shift_models(draw):
    """Random networks built to be in the left-shift class of :mod:`swa.dominance` (a random
    constant guard or a channel may still make a goal unreachable): jobs whose locations are
    passive (clock stopped) or timed (``x <= d``, left at ``x == d`` or ``x >= d``), entered by the
    chain edge only, which takes a machine (a lease released when the timed location ends) or
    nothing; handshakes between jobs and a channel on the other edges, random resets and guards
    on stopped clocks."""
    n_jobs = draw(st.integers(2, 3))
    procs, used = [], set()
    for j in range(n_jobs):
        name, x = f"J{j}", f"J{j}.x"
        n = draw(st.integers(3, 6))
        timed = [False] + [draw(st.booleans()) for _ in range(1, n - 1)] + [False]
        durations = [Fraction(draw(st.integers(1, 4)), draw(st.sampled_from([1, 2]))) for _ in range(n)]
        locations = tuple(
            Location(f"l{i}", initial=i == 0,
                     invariant=(Atom(x, "<=", durations[i]),) if timed[i] else (),
                     stopped=() if timed[i] else (x,))
            for i in range(n))
        pairs = [(i, i + 1) for i in range(n - 1)]
        for _ in range(draw(st.integers(0, 2))):
            a, b = sorted(draw(st.lists(st.integers(0, n - 1), min_size=2, max_size=2, unique=True)))
            if not timed[b]:
                pairs.append((a, b))
        edges, taken = [], {}
        for source, target in pairs:
            resets = (Reset(x, Fraction(0)),) if timed[target] or draw(st.booleans()) else ()
            if timed[source]:
                guard = (Atom(x, draw(st.sampled_from([">=", "=="])), durations[source]),)
                sync = Sync(f"release{taken[source]}", True) if source in taken else None
                edges.append(Edge(f"l{source}", f"l{target}", guard=guard, sync=sync, resets=resets))
                continue
            kinds = ["none", "take", "take"] if timed[target] else ["none", "none", "hand", "chan"]
            kind = draw(st.sampled_from(kinds))
            sync, ops, guard = None, (), ()
            if kind == "take":
                taken[target] = draw(st.integers(0, 1))
                used.add(taken[target])
                sync = Sync(f"take{taken[target]}", True)
            elif kind == "hand":
                sync = Sync(draw(st.sampled_from(EVENTS)), draw(st.booleans()))
            elif kind == "chan":
                ops = (ChannelOp("q", draw(st.booleans()), draw(st.sampled_from(CHANNEL.symbols))),)
            if draw(st.integers(0, 3)) == 0:
                guard = (Atom(x, draw(st.sampled_from([">=", "<="])), Fraction(draw(st.integers(0, 2)))),)
            edges.append(Edge(f"l{source}", f"l{target}", guard=guard, sync=sync, channel_ops=ops, resets=resets))
        procs.append(Process(name, clocks=(x,), locations=locations, edges=tuple(edges)))
    for m in sorted(used):
        procs.append(Process(f"M{m}", locations=(Location("free", initial=True), Location("busy")),
                             edges=(Edge("free", "busy", sync=Sync(f"take{m}", False)),
                                    Edge("busy", "free", sync=Sync(f"release{m}", False)))))
    events = EVENTS + tuple(f"{k}{m}" for m in range(2) for k in ("take", "release"))
    goal = tuple(GoalAtom(p.name, p.locations[-1].name) for p in procs[:n_jobs])
    return Model("leftshift", events=events, channels=(CHANNEL,), processes=tuple(procs), goal=goal)
