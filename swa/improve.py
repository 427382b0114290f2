"""Local search on the incumbent's run: reorder its dependent transitions, re-time them in the semantics.

The anytime part of the optimal searches (:mod:`swa.search`, the dives) finds runs to a goal; this
module improves one the way job-shop heuristics improve a schedule (van Laarhoven, Aarts and
Lenstra's swaps of adjacent critical operations; Nowicki and Smutnicki's tabu search), written for
any network of stopwatch automata.

**Runs as partial orders.** A run's discrete transitions (its actions without the delays) are
ordered by *dependence*: two transitions are dependent when they move a common process, use a
common channel, or touch a common *shared clock* (one that two or more processes reset, read or
stop: they reset it, a guard or an invariant of theirs reads it, or they change whether it runs);
other pairs commute. Each transition's predecessors are, per thing it touches, the last earlier
transition that touches it too (:class:`Links`). :meth:`Improver.retime` re-times an order of
transitions exactly, in the semantics itself: from the initial state, it fires a transition whose
predecessors have all fired and which :meth:`~swa.semantics.Semantics.successors` offers now
(the earliest in the order first), and when none is offered it takes the delay to the next event
point; it stops at the first goal state. So every transition fires at the first event point where
it is enabled after its predecessors: for a job shop, every operation as early as its job and its
machine allow (a semi-active schedule). An order that cannot be replayed (nothing to fire and no
delay, a cycle, a transition never enabled) or that reaches no goal before the time it has to
beat is not a run, and is dropped.

**Neighbours.** The *critical chain* of a re-timed run walks back from its last transition
through the predecessor that bound each one's firing time: one that fired at the same instant
(it enabled it), else the last to fire (a clock it reset made it wait). A link of the chain where
``j`` enabled ``i`` through a process ``r`` (``i`` fired at the instant ``j`` did, both moving
``r``) is a conflict resolved one way; the links of one stretch of the chain through ``r`` (its
*block*) cut ``r``'s local run into *segments* ``S1 .. Sk`` that each start and end in one
location (a machine's ``free -> busy -> free``: one operation each). A neighbour puts a segment of
the block before all those before it, or after all those after it (:meth:`Improver.candidates`;
for two segments, the swap of adjacent critical operations on one machine; the moves of
Balas-Vazacopoulos and Zhang et al. at the block's ends): the segments ``B`` with everything they
depend on after the start of ``A`` (the segments they pass) are moved before ``A`` (:func:`swap`;
none when that would need ``A`` itself, a cycle; only processes whose edges form a cycle have
segments). :class:`Improver` runs a tabu search over them (the best neighbour not tabu, or one
better than the best run so far; a move that puts the segments ``B`` before the segments ``A``
makes it tabu for :data:`TENURE` moves to put any segment of ``A`` before any of ``B`` again, the
attribute of Nowicki and Smutnicki's tabu list, so a move is not undone by another move of the
same segments). After :data:`STALL` moves without a better run, or when every neighbour is tabu
or no run, it goes back to the best run moved by :data:`KICK` random neighbours, with a new tabu
list (an iterated tabu search; the generator has a fixed seed, so both engines take the same
steps). It passes every better run to the incumbent.

**Estimates first.** Replaying an order in the semantics costs one successor computation per
step (about 19 µs on ft10's 200 transitions: 4 ms an order). So the tabu search walks on
*estimates* instead (:meth:`Improver.estimate`): each transition fires at the latest of its
predecessors' firing times and, per lower bound ``x >= c`` (or ``x == c``) of its guards, the time
the clock ``x`` reaches ``c`` counted from the transition that last reset it earlier in the order
(from 0 at time 0 when none did), as if every clock ran; a pass over the order, the firing order
being by time, then position. Where the clocks behave so (a job shop's: each operation's clock runs
from its start to its end, no invariant is the only reason to wait, no channel content decides)
this is the time the semantics gives; it is used only after it gave exactly the replay's run on
the incumbent's run, and a run better than the incumbent goes to it only after its replay in the
semantics gave the same time (:meth:`Improver._offer`): at the first disagreement the search
re-times every later order in the semantics, as without estimates (a stopwatch, an invariant, a
channel, a goal before the last transition). An estimate counts one successor computation per
:data:`ESTIMATE_STEPS` transitions (about as much work), against the budget and as explored states.

**The compiled walk.** Where it is built (:mod:`swa._improve`), the estimates, their makespans and
the neighbours are computed in C on arrays of the actions' *codes* (:class:`Links`), the same
values in the same order: the tabu search takes the same steps as with this module's methods,
which stay its reference and its fallback (tests/test_improve.py compares both on random job shops
and random networks). It runs only where no time of any order of the start run's transitions can
leave ``int64`` (:meth:`swa._improve.Walk.bounded`). It chooses each move in C too
(:meth:`swa._improve.Walk.step`: the makespans of all neighbours, the tabu test and the aspiration
of :meth:`Improver._choose`), so an estimate costs about 5 µs instead of 100 (ft10's 200
transitions), and counts as :data:`COMPILED_STEPS` says.

**Budget.** :meth:`Improver.run` gets the dive's expansions and a :data:`SHARE`-th of the successor
computations counted since it last ran, so the local search keeps a share of a long run's time
whatever the dives' schedule (about a sixth on ft10).

**Soundness.** Every run it reports was produced by firing, one at a time, successors the
semantics offered (:meth:`~swa.semantics.Semantics.successors`, the search's own) from the
initial state to a goal state, with their delays: it is a run of the model, and its time is the
sum of those delays, exact (integers of the semantics' scaled units). :func:`swa.check.check`
realizes and replays it independently (:mod:`swa.trace`) as every trace. The local search only
ever lowers the incumbent, the time of a real run: the exhaustive search it runs beside cuts a
state when its time + an admissible bound reaches that time, so a cut state has no goal below a
real run's time, and the search still answers the least goal time (or that no goal is below
``upper``) exactly as without it. It shares no store with the search. Which neighbours it tries,
the dependence relation included, decides only which runs it finds, never that they are runs.
"""

from __future__ import annotations

import random
from array import array
from collections import deque
from collections.abc import Callable, Iterator
from typing import TYPE_CHECKING

from swa.semantics import Action, Semantics, State

if TYPE_CHECKING:  # swa.search imports this module
    from swa.search import Counters, Incumbent, Limits

TENURE = 10
"""Moves after which the reverse of a move is allowed again (Nowicki and Smutnicki use 8; on ft10
from the first depth-first schedule, 90-150 CPU s of the local search alone, never going back:
937 with 10, 947 with 14, 944 with 8 to 14 drawn for each move)."""

STALL = 3000
"""Moves without a better run after which the tabu search goes back to the best run, moved by
:data:`KICK` random neighbours."""

KICK = 15
"""Random neighbours taken from the best run when the tabu search goes back to it. On ft10, from the
938 run its search has after 2.5 CPU s, 120 CPU s of the local search alone (tenure 10, after
3,000 moves): 930, 934 and 938 with three seeds of the generator, 938 with 10, 20 or 30 random
neighbours (after 3,000, 5,000 or 1,000 moves); in 60 CPU s, 938 with Nowicki and Smutnicki's back
jump to elite runs instead (after 500 or 2,000 moves, 5 or 20 of them)."""

ESTIMATE_STEPS = 16
"""Transitions of an order that one estimate of the Python walk counts as one successor computation,
about what a replayed step costs."""

SHARE = 2
"""Of the successor computations counted since the local search last ran (the exhaustive search's
and the dives'), it gets 1/SHARE more (ft10, 30 CPU s of `swa check --optimal`: 5.2 CPU s of
local search; 1.0 with the dives' expansions alone)."""

COMPILED_FIXED = 250
COMPILED_STEPS = 750
"""An estimate of the compiled walk of ``n`` transitions counts as ``(n + COMPILED_FIXED) /
COMPILED_STEPS`` successor computations: a unit is about 10 µs of the walk (4.5, 5.5 and 7.5 µs an
estimate on job shops of 72, 200 and 300 transitions), about an expansion of the compiled search
on 6 × 6 job shops, half of one on ft10."""


class Links:
    """What each discrete action of ``sem`` touches (:func:`touches`), computed once per action."""

    def __init__(self, sem: Semantics) -> None:
        self.sem = sem
        n, channels = len(sem.processes), len(sem.channels)
        users: list[set[int]] = [set() for _ in sem.clocks]
        for p, edges in enumerate(sem.edges):
            for e in edges:
                for x, *_ in e.guard + e.resets:
                    users[x].add(p)
            for loc in range(len(sem.location_names[p])):
                for x, _ in sem.invariant[p][loc]:
                    users[x].add(p)
                for x in sem.stopped[p][loc]:
                    users[x].add(p)
        self.shared = frozenset(x for x, who in enumerate(users) if len(who) > 1)
        self.clock_base = n + channels
        self.cache: dict[Action, tuple[int, ...]] = {}
        self.timing_cache: dict[Action, tuple] = {}
        self.touched_cache: dict[Action, frozenset[int]] = {}
        self.codes: dict[Action, int] = {}
        """Per action met by :meth:`timing`, its code: its row of :attr:`tables`."""
        self.actions: list[Action] = []
        """The action of each code."""
        self.tables: tuple[array, ...] | None = tuple(array("q", [0] if k in (0, 2, 5, 8) else []) for k in range(12))
        """:meth:`timing` as ``int64`` arrays for the compiled walk (:class:`swa._improve.Walk`): offsets
        and things; offsets, clocks and bounds of the lower bounds; offsets, clocks and values of the
        resets; offsets, processes, sources and targets of the moves (None once a constant is past
        ``int64``: then the walk is the Python one)."""

    def timing(self, action: Action) -> tuple[tuple[int, ...], tuple[tuple[int, int], ...], tuple]:
        """What ``action`` touches (:meth:`touches`), the lower bounds ``(x, c)`` of its guards
        (``c > 0``) and its resets ``(x, value)``, in the semantics' scaled units (module docstring,
        "Estimates first")."""
        out = self.timing_cache.get(action)
        if out is None:
            edges = [self.sem.edges[p][ei] for p, ei in action]
            out = self.timing_cache[action] = (
                self.touches(action),
                tuple((x, low) for e in edges for x, low, _ in e.guard if low > 0),
                tuple(r for e in edges for r in e.resets))
            if self.tables is not None:
                try:
                    self._code(action, *out)
                except OverflowError:  # a constant past int64: no compiled walk for this model
                    self.tables = None
        return out

    def _code(self, action: Action, things: tuple[int, ...], lows: tuple, resets: tuple) -> None:
        """Gives ``action`` its code and its rows of :attr:`tables` (OverflowError past ``int64``)."""
        sem = self.sem
        rows = [[things], [[x for x, _ in lows], [c for _, c in lows]],
                [[x for x, _ in resets], [v for _, v in resets]],
                [[p for p, _ in action], [sem.edge_source[p][ei] for p, ei in action],
                 [sem.edges[p][ei].target for p, ei in action]]]
        arrays = [[array("q", column) for column in row] for row in rows]  # OverflowError before any table changes
        self.codes[action] = len(self.actions)
        self.actions.append(action)
        for off, row in zip((0, 2, 5, 8), arrays, strict=True):
            self.tables[off].append(self.tables[off][-1] + len(row[0]))
            for k, column in enumerate(row):
                self.tables[off + 1 + k].extend(column)

    def touched(self, action: Action) -> frozenset[int]:
        """:meth:`touches` as a set."""
        out = self.touched_cache.get(action)
        if out is None:
            out = self.touched_cache[action] = frozenset(self.touches(action))
        return out

    def touches(self, action: Action) -> tuple[int, ...]:
        """What ``action`` touches, as ints: its processes ``p``, its channels ``n + c``, its shared
        clocks ``n + channels + x`` (module docstring)."""
        out = self.cache.get(action)
        if out is None:
            sem, n = self.sem, len(self.sem.processes)
            found = set()
            for p, ei in action:
                e, src = sem.edges[p][ei], sem.edge_source[p][ei]
                found.add(p)
                found.update(n + ch for ch, _, _ in e.ops)
                clocks = {x for x, *_ in e.guard + e.resets}
                clocks.update(x for x, _ in sem.invariant[p][src] + sem.invariant[p][e.target])
                clocks.update(set(sem.stopped[p][src]) ^ set(sem.stopped[p][e.target]))
                found.update(self.clock_base + x for x in clocks & self.shared)
            out = self.cache[action] = tuple(sorted(found))
        return out


class Run:
    """A re-timed run: its transitions in firing order (``actions``), per transition its firing time,
    its predecessors ``(index, thing)`` (indices into ``actions``), the state after it and the length
    of the path up to it; the whole path with its delays (``path``: what the search reports) and its
    time. An estimate (:meth:`Improver.estimate`) has no states, ends nor path (None)."""

    __slots__ = ("actions", "times", "preds", "states", "ends", "path", "time")

    def __init__(self, actions, times, preds, states, ends, path, time) -> None:
        self.actions: list[Action] = actions
        self.times: list[int] = times
        self.preds: list[list[tuple[int, int]]] = preds
        self.states: list[State] = states
        self.ends: list[int] = ends
        self.path: tuple[Action, ...] = path
        self.time: int = time


class Improver:
    """The tabu search of the module docstring on the runs of ``sem`` to ``is_goal``.

    :meth:`run` continues it from the incumbent for a budget of successor computations (each one
    counted as an explored state and a tick of the limits), and keeps its current run between calls
    unless the incumbent changed elsewhere."""

    def __init__(self, sem: Semantics, is_goal: Callable[[tuple[int, ...]], bool]) -> None:
        self.sem = sem
        self.is_goal = is_goal
        self.links = Links(sem)
        self.current: Run | None = None
        self.best: Run | None = None
        self.tabu: deque[frozenset] = deque(maxlen=TENURE)  # the arcs of the last moves
        self.stall = 0
        self.random = random.Random(0)
        self.estimates: bool | None = None  # None: not yet compared with a replay (module docstring)
        self.cyclic = [_cyclic(sem, p) for p in range(len(sem.processes))]
        self.ended = 0  # the explored count when the last call of run ended
        self.carry = 0  # estimated transitions not yet charged (:meth:`_charge`)
        self.fast = False
        """Whether the walk from the current start runs compiled (:meth:`_compiled`): then orders are
        arrays of codes and runs :class:`swa._improve.CRun`."""
        try:  # imported here: swa._improve is built with swa._search, which imports this module
            from swa._improve import Walk
        except ImportError:  # not built: the same walk in Python
            self.walk = None
        else:
            self.walk = Walk(len(sem.processes), self.links.clock_base + len(sem.clocks), len(sem.clocks),
                             self.cyclic, self.links.actions)

    def run(self, incumbent: Incumbent, budget: int, limits: Limits, c: Counters) -> None:
        """Improve ``incumbent`` (:class:`swa.search.Incumbent`: time and actions, updated in place
        with every better run) with at most about ``budget`` successor computations, plus
        1/:data:`SHARE` of those counted in ``c`` since the last call ended."""
        if not incumbent.actions:
            return
        self.spent, self.budget, self.limits, self.c = 0, budget + (c.explored - self.ended) // SHARE, limits, c
        try:
            self._run(incumbent)
        finally:
            self.ended = c.explored

    def _run(self, incumbent: Incumbent) -> None:
        """:meth:`run` with its budget set."""
        if self.best is None or incumbent.time < self.best.time:
            start = self.replay([a for a in incumbent.actions if a is not None], incumbent.time + 1)
            if start is None:
                return
            self._offer(incumbent, start)
            codes = None if self.estimates is False else self._compiled(start.actions)
            self.fast = codes is not None
            guess = None if self.estimates is False else self.estimate(start.actions if codes is None else codes, None)
            if self.estimates is None:
                self.estimates = guess is not None and (guess.time, guess.actions) == (start.time, start.actions)
            self.fast = self.fast and self.estimates
            self.current = self.best = guess if self.estimates else start
            self.tabu.clear()
            self.stall = 0
        while self.spent < self.budget:
            self._step(incumbent)

    def _offer(self, incumbent: Incumbent, run: Run) -> None:
        """Passes ``run`` to the incumbent when it is better; an estimate only after its replay in the
        semantics gave its time (else estimates end here: module docstring)."""
        if run.time >= incumbent.time:
            return
        if run.path is None:
            real = self.replay(run.actions, None)
            if real is None or real.time != run.time:
                self.estimates, self.best, self.spent = False, None, self.budget  # from the incumbent, next time
                return
            run = real
        incumbent.time, incumbent.actions = run.time, run.path

    def _step(self, incumbent: Incumbent) -> None:
        """One move of the tabu search from the current run (neighbours timed by :meth:`makespan`
        while estimates hold, the chosen one estimated in full)."""
        current, best = self.current, self.best
        arcs = set().union(*self.tabu)
        if self.fast:  # the same choice in C (swa._improve.Walk.step), its makespans charged at once
            chosen, (chosen_key, chosen_order, count) = None, self.walk.step(current, arcs, best.time)
            self._charge(len(current.codes), count)
        else:
            chosen, chosen_key, chosen_order = self._choose(current, best, arcs)
        if chosen_order is not None and chosen is None:
            chosen = self.estimate(chosen_order, None)
        if chosen is None:
            if not self.moves_exist(best):
                self.spent = self.budget  # a run with no neighbour: nothing to search
            self._kick()
            return
        self._make(chosen_key)
        self.current = chosen
        if chosen.time < best.time:
            self.best, self.stall = chosen, 0
            self._offer(incumbent, chosen)
        else:
            self.stall += 1
            if self.stall >= STALL:
                self._kick()

    def _choose(self, current: Run, best: Run, arcs: set) -> tuple[Run | None, tuple | None, list[Action] | None]:
        """The move of :meth:`_step` from ``current``: the neighbour with the least time (the first of
        equal ones) among those whose move is not tabu (``arcs``), or is but gives a run better than
        ``best``; as its run (None when estimated: only its time is known), key and order."""
        chosen = chosen_key = chosen_order = chosen_time = None
        for key, order in self.moves(current):
            r, before, after = key
            aspiring = any((r, b, a) in arcs for a in before for b in after)
            cap = best.time if aspiring else chosen_time
            if self.estimates:
                run, time = None, self.makespan(order, cap)
            else:
                run = self.replay(order, cap, current)
                time = None if run is None else run.time
            if time is None or (aspiring and time >= best.time):
                continue
            if chosen_time is None or time < chosen_time:
                chosen, chosen_key, chosen_order, chosen_time = run, key, order, time
        return chosen, chosen_key, chosen_order

    def _make(self, key: tuple) -> None:
        """Makes the reverse of the move ``key`` tabu (module docstring) for :data:`TENURE` moves."""
        r, before, after = key
        self.tabu.append(frozenset((r, a, b) for a in before for b in after))

    def _kick(self) -> None:
        """Back to the best run, moved by :data:`KICK` random neighbours (the generator's own seed:
        the same moves on every engine), with a new tabu list."""
        run = self.best
        for _ in range(KICK):
            options = list(self.moves(run))
            if not options:
                break
            moved = self.retime(options[self.random.randrange(len(options))][1], None, run)
            if moved is not None:
                run = moved
        self.current, self.stall = run, 0
        self.tabu.clear()

    def moves_exist(self, run: Run) -> bool:
        """Whether ``run`` has a neighbour."""
        return next(iter(self.moves(run)), None) is not None

    def moves(self, run: Run) -> Iterator[tuple[tuple[int, tuple[Action, ...], tuple[Action, ...]], list[Action]]]:
        """The neighbours of ``run`` (module docstring) as ``(key, order)``: ``key`` names the move
        ``(process, first actions of A's segments, first actions of B's)``, ``order`` is the new
        order of ``run``'s transitions (compiled: actions as codes, :attr:`fast`)."""
        if self.fast:
            yield from self.walk.moves(run)
            return
        actions = run.actions
        for r, a, b, a_starts, b_starts in self.candidates(run):
            order = swap(run, a, b, r, self.links)
            if order is not None:
                yield (r, tuple(actions[i] for i in a_starts), tuple(actions[i] for i in b_starts)), order

    def candidates(self, run: Run) -> list[tuple[int, list[int], list[int], list[int], list[int]]]:
        """The moves from ``run`` as ``(process, A, B, starts of A's segments, starts of B's)``: put the
        segments ``B`` of the process before the segments ``A`` just before them (indices into
        ``run.actions``)."""
        actions = run.actions
        chains: dict[int, list[int]] = {}
        at: dict[tuple[int, int], int] = {}  # (process, transition) -> its index in the process's chain
        for i, action in enumerate(actions):
            for p, _ in action:
                chain = chains.setdefault(p, [])
                at[p, i] = len(chain)
                chain.append(i)
        tried = set()
        out = []
        for r, links in self.conflicts(run):
            if not self.cyclic[r]:
                continue  # no segment of its local run returns to a location
            chain = chains[r]
            cuts = [(at[r, j], at[r, i]) for j, i in links]
            first = self._closed(run, chain, cuts[0][0], r, back=True)
            last = self._closed(run, chain, cuts[-1][1], r, back=False)
            if first is None or last is None:
                continue
            bounds = [first] + [end for _, end in cuts] + [last + 1]
            segments = [chain[bounds[m]:bounds[m + 1]] for m in range(len(bounds) - 1)]
            k = len(segments)
            pairs = [(0, m, m, m + 1) for m in range(1, k)] + [(m, m + 1, m + 1, k) for m in range(k - 1)]
            for a0, a1, b0, b1 in pairs:
                a = [x for seg in segments[a0:a1] for x in seg]
                b = [x for seg in segments[b0:b1] for x in seg]
                if (a[0], b[0], len(b)) not in tried:
                    tried.add((a[0], b[0], len(b)))
                    out.append((r, a, b, [seg[0] for seg in segments[a0:a1]], [seg[0] for seg in segments[b0:b1]]))
        return out

    def _closed(self, run: Run, chain: list[int], k: int, r: int, back: bool) -> int | None:
        """From ``chain[k]`` (a transition of process ``r``), the index in ``chain`` where the segment
        through it that returns to the location at its boundary begins (``back``: ``k`` ends it) or
        ends (``k`` starts it); None when ``r`` does not return there."""
        sem = self.sem

        def edge(m: int):
            return next(ei for p, ei in run.actions[chain[m]] if p == r)

        if back:
            home = sem.edges[r][edge(k)].target
            while sem.edge_source[r][edge(k)] != home:
                k -= 1
                if k < 0:
                    return None
            return k
        home = sem.edge_source[r][edge(k)]
        while sem.edges[r][edge(k)].target != home:
            k += 1
            if k == len(chain):
                return None
        return k

    def critical(self, run: Run) -> list[tuple[int, int, tuple[int, ...]]]:
        """The critical chain of ``run`` (module docstring) from its end, as links ``(j, i, things)``:
        ``j`` bound ``i``'s firing time, through the things both touch."""
        times, preds = run.times, run.preds
        out = []
        i = len(run.actions) - 1
        while i >= 0 and preds[i]:
            same = [j for j, _ in preds[i] if times[j] == times[i]]
            j = max(same) if same else max(j for j, _ in preds[i])
            out.append((j, i, tuple(r for k, r in preds[i] if k == j)))
            i = j
        return out

    def conflicts(self, run: Run) -> list[tuple[int, list[tuple[int, int]]]]:
        """The *blocks* of the critical chain: per stretch of it through one process ``r``, the links
        ``(j, i)`` (in the order of the run) where ``j`` enabled ``i`` through ``r``: the boundaries
        between the segments of ``r``'s local run that the chain passes (a machine's operations)."""
        n, times = len(self.sem.processes), run.times
        chain = self.critical(run)[::-1]
        out = []
        for r in sorted({r for _, _, things in chain for r in things if r < n}):
            block: list[tuple[int, int]] = []
            for j, i, things in chain + [(0, 0, ())]:
                if r in things:
                    if times[j] == times[i]:
                        block.append((j, i))
                    continue
                if block:
                    out.append((r, block))
                block = []
        return out

    def retime(self, actions: list[Action], cap: int | None, base: Run | None = None) -> Run | None:
        """``actions`` estimated (:meth:`estimate`) while estimates hold, else replayed (:meth:`replay`)."""
        return self.estimate(actions, cap) if self.estimates else self.replay(actions, cap, base)

    def makespan(self, actions: list[Action], cap: int | None) -> int | None:
        """The time of :meth:`estimate`'s run of ``actions`` (None when it reaches ``cap``)."""
        self._charge(len(actions))
        if self.fast:
            return self.walk.makespan(actions, cap)
        run = self._estimated(actions, cap)
        return None if run is None else run.time

    def estimate(self, actions: list[Action], cap: int | None) -> Run | None:
        """The estimated run of ``actions`` (module docstring, "Estimates first"), or None when its
        time reaches ``cap``; a run with no states nor path."""
        self._charge(len(actions))
        return self.walk.estimate(actions, cap) if self.fast else self._estimated(actions, cap)

    def _compiled(self, actions: list[Action]) -> array | None:
        """The codes of ``actions`` where the walk from their run can run compiled (built, every
        constant in ``int64`` and no time of any order of them past it:
        :meth:`swa._improve.Walk.bounded`), else None."""
        links = self.links
        if self.walk is None:
            return None
        for action in actions:
            links.timing(action)
        if links.tables is None:
            return None
        self.walk.load(links.tables)
        codes = array("q", [links.codes[a] for a in actions])
        return codes if self.walk.bounded(codes) else None

    def _charge(self, count: int, times: int = 1) -> None:
        """``times`` estimates of ``count`` transitions against the limits (a tick per
        :attr:`~swa.search.Limits.CLOCK_EVERY` of them, at least one) and against the budget and
        the explored states: :data:`ESTIMATE_STEPS` transitions a unit (compiled: each estimate
        :data:`COMPILED_FIXED` more, :data:`COMPILED_STEPS` a unit), the rest carried to the next."""
        every = self.limits.CLOCK_EVERY
        for _ in range(max(1, (times + every - 1) // every)):
            self.limits.tick(self.c)
        if self.fast:
            units, self.carry = divmod(self.carry + times * (count + COMPILED_FIXED), COMPILED_STEPS)
        else:
            units, self.carry = divmod(self.carry + times * (count + 1), ESTIMATE_STEPS)
        self.c.explored += units
        self.spent += units

    def _estimated(self, actions: list[Action], cap: int | None) -> Run | None:
        """:meth:`estimate` without its charge."""
        cache, timing = self.links.timing_cache, self.links.timing
        count = len(actions)
        preds: list[list[tuple[int, int]]] = [[] for _ in range(count)]
        times = [0] * count
        origin = [0] * len(self.sem.clocks)  # a clock's value at time t is t - origin[x]
        last: dict[int, int] = {}
        end = 0
        for i, action in enumerate(actions):
            t = 0
            mine = preds[i]
            things, lows, resets = cache.get(action) or timing(action)
            for thing in things:
                j = last.get(thing)
                if j is not None:
                    mine.append((j, thing))
                    if times[j] > t:
                        t = times[j]
                last[thing] = i
            for x, low in lows:
                if origin[x] + low > t:
                    t = origin[x] + low
            if cap is not None and t >= cap:
                return None
            times[i] = t
            for x, value in resets:
                origin[x] = t - value
            if t > end:
                end = t
        fired = sorted(range(count), key=lambda i: (times[i], i))
        position = {i: k for k, i in enumerate(fired)}
        return Run([actions[i] for i in fired], [times[i] for i in fired],
                   [[(position[j], thing) for j, thing in preds[i]] for i in fired], None, None, None, end)

    def replay(self, actions: list[Action], cap: int | None, base: Run | None = None) -> Run | None:
        """``actions`` (discrete transitions, in an order their dependences follow) re-timed in the
        semantics (module docstring), or None when they are no run to a goal before ``cap`` (None: no cap). With
        ``base`` (a run whose transitions the order starts with), the replay starts from the state
        of ``base`` after the last transition of the common start that every transition past it
        waits for (:func:`_resume`): up to there both replays fire the same, so the run is the same."""
        sem, touches = self.sem, self.links.touches
        count = len(actions)
        preds: list[list[tuple[int, int]]] = [[] for _ in range(count)]
        after: list[list[int]] = [[] for _ in range(count)]
        waiting = [0] * count
        last: dict[int, int] = {}
        for i, action in enumerate(actions):
            for thing in touches(action):
                j = last.get(thing)
                if j is not None:
                    preds[i].append((j, thing))
                    after[j].append(i)
                    waiting[i] += 1
                last[thing] = i
        start = -1 if base is None else _resume(actions, base, preds)
        if start < 0:
            state, t, path, times, states, ends = sem.initial(), 0, [], [], [], []
        else:
            state, t, path = base.states[start], base.times[start], list(base.path[:base.ends[start]])
            times, states, ends = base.times[:start + 1], base.states[:start + 1], base.ends[:start + 1]
        for i in range(start + 1):
            for k in after[i]:
                waiting[k] -= 1
        fired = list(range(start + 1))
        ready = {actions[i]: i for i in range(start + 1, count) if not waiting[i]}
        limits, c, successors, is_goal = self.limits, self.c, sem.successors, self.is_goal
        while True:
            limits.tick(c)
            c.explored += 1
            self.spent += 1
            pick = None
            delayed = None
            for action, nxt, d in successors(state):
                if action is None:
                    delayed = nxt, d
                    continue
                i = ready.get(action)
                if i is not None and (pick is None or i < pick):
                    pick, picked = i, nxt
            if pick is not None:
                state = picked
                action = actions[pick]
                del ready[action]
                path.append(action)
                fired.append(pick)
                times.append(t)
                states.append(state)
                ends.append(len(path))
                for k in after[pick]:
                    waiting[k] -= 1
                    if not waiting[k]:
                        ready[actions[k]] = k
                if is_goal(state[0]):
                    break
                continue
            if not ready or delayed is None:
                return None
            state, d = delayed
            t += d
            if cap is not None and t >= cap:
                return None
            path.append(None)
        position = {i: k for k, i in enumerate(fired)}
        return Run([actions[i] for i in fired], times,
                   [[(position[j], thing) for j, thing in preds[i] if j in position] for i in fired],
                   states, ends, tuple(path), t)


def _cyclic(sem: Semantics, p: int) -> bool:
    """Whether process ``p``'s edges form a cycle (else none of its local runs returns to a location):
    whether removing locations with no incoming edge, one by one, leaves some (Kahn)."""
    into = [0] * len(sem.location_names[p])
    succ: list[list[int]] = [[] for _ in into]
    for ei, e in enumerate(sem.edges[p]):
        succ[sem.edge_source[p][ei]].append(e.target)
        into[e.target] += 1
    free = [v for v, k in enumerate(into) if not k]
    removed = 0
    while free:
        v = free.pop()
        removed += 1
        for w in succ[v]:
            into[w] -= 1
            if not into[w]:
                free.append(w)
    return removed < len(into)


def _resume(actions: list[Action], base: Run, preds: list[list[tuple[int, int]]]) -> int:
    """The last transition of ``base`` from whose state a replay of ``actions`` may start (-1: the
    initial state). ``base``'s replay fired its transitions in their order; ``actions`` starts with
    the same ``a`` of them, and each later one has the same predecessors as in ``base`` or, if it
    moved, ones among those first ``a`` or moved too (:func:`swap`). Until every predecessor of some
    later transition has fired, only the first ``a`` can fire, in the same states as in ``base``,
    and the replay picks the same one (the earliest enabled in the order): so both replays agree up
    to the least, over the later transitions waiting for none of them, of their last predecessor."""
    a = 0
    limit = min(len(actions), len(base.actions))
    while a < limit and actions[a] == base.actions[a]:
        a += 1
    out = a - 1
    for i in range(a, len(actions)):
        if all(j < a for j, _ in preds[i]):
            out = min(out, max((j for j, _ in preds[i]), default=-1))
    return out


def swap(run: Run, a: list[int], b: list[int], r: int, links: Links) -> list[Action] | None:
    """``run``'s transitions with the segment ``b`` of process ``r`` (indices into ``run.actions``)
    before the segment ``a`` (which precedes it), with every transition after ``a``'s start that
    ``b`` depends on (module docstring); None when that includes a transition of ``a``."""
    actions, touched = run.actions, links.touched
    start, end = a[0], max(b)
    in_a, in_b = set(a), set(b)
    needed: set[int] = set()
    moved: list[int] = []
    alone = {r}
    for k in range(end, start - 1, -1):
        things = touched(actions[k])
        if k in in_b:
            needed |= things
            moved.append(k)
        elif k in in_a:
            if not needed & things <= alone:  # it touches something needed besides r
                return None
        elif not needed.isdisjoint(things):
            needed |= things
            moved.append(k)
    moved.reverse()
    chosen = set(moved)
    return actions[:start] + [actions[k] for k in moved] + [actions[k] for k in range(start, len(actions))
                                                             if k not in chosen]
