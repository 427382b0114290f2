# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True, initializedcheck=False
"""The search loops of :mod:`swa.search`, compiled (docs/benchmarks.md, "Compiled search loops").

:func:`dfs` and :func:`astar` (with the anytime dive) and the forced-step reduction's successors
(:class:`Reduction`, :mod:`swa.reduction`) run here over the states the compiled core
(:mod:`swa._core`) builds, with times, bounds and estimates in ``int64``. They make the same
decisions in the same order as the pure-Python loops, so they answer the same, with the same
trace and the same explored and stored counts; :class:`Ticker` reads the limits exactly as
:meth:`swa.search.Limits.tick` does. Only a compiled store (packed keys, times in ``int64``) runs
here (:func:`runs`); a time, bound or estimate past ``int64`` raises
:class:`swa._core.WordOverflow`, and :func:`swa.check.check` runs the pure-Python engine instead.
A bound given as a Python callable is called with the state tuple, as in the pure loops.

The stores and the compiled combined bound are called in C (``swa/_core.pxd``). **The bound up to
the incumbent** (:meth:`Search.estimate`): with an incumbent ``U``, a successor reached at ``t``
whose bound is found to be at least ``U - t`` before all of its parts are evaluated gets that
partial value, a lower bound of the whole that is still ``>= U - t``. Every loop treats the two
alike: A* pushes no successor with ``t + h >= U``, the dive keeps none, and the DFS sorts such a
child after every child with ``t + h < U`` (whose values are whole) and pops its frame when it
reaches it, as it would with the whole value (the incumbent only falls, so the cut still holds; a
child whose whole bound is infinite is dropped instead of kept last, which also ends the frame one
step after its last child below ``U``). So the same states are explored and stored, in the same
order, with the same ticks; only bound evaluations are saved.
"""

import gc

from cpython.tuple cimport PyTuple_GET_ITEM, PyTuple_GET_SIZE
from libc.stdlib cimport free, malloc, qsort, realloc

from swa._core cimport NO_BOUND, Bound, ClockStore, Packer, TimeStore, as_word  # NO_BOUND: no incumbent yet, an infinite bound
from swa._core import WordOverflow, packer_for
from swa.reduction import Reduced
from swa.search import Found, Incumbent, LimitReached, dive_diverse, dive_improves, dive_widths, improver_for



cdef extern from *:
    bint add_overflow "__builtin_add_overflow"(long long a, long long b, long long *out) nogil


def runs(store) -> bool:
    """Whether these loops run a search with ``store`` (a compiled store of :mod:`swa._core`)."""
    return type(store) is TimeStore or type(store) is ClockStore


cdef inline long long word(object v) except? -1:
    """``v`` (a Python int) as an int64, or WordOverflow (then the pure-Python engine runs)."""
    cdef long long w
    if not as_word(v, &w):
        raise WordOverflow(v)
    return w


cdef inline long long plus(long long a, long long b) except? -1:
    """``a + b``, or WordOverflow past int64 (NO_BOUND is no value: it overflows too)."""
    cdef long long out
    if add_overflow(a, b, &out) or out == NO_BOUND:
        raise WordOverflow(a)
    return out


cdef inline long long estimate(object h) except? -1:
    """A bound's value as an int64, NO_BOUND for ``INF``; WordOverflow for anything else."""
    if type(h) is float and h == float("inf"):
        return NO_BOUND
    return word(h)


cdef class Ticker:
    """:meth:`swa.search.Limits.tick` on C counters: the same limits, the same clock readings
    (every ``CLOCK_EVERY`` calls), the same progress calls. The explored and stored counts live
    here during a search; :meth:`sync` writes them, and the call count, back."""

    cdef object limits, counters, clock, progress
    cdef public long long explored, stored
    cdef long long calls, max_states, every
    cdef bint has_max, has_deadline
    cdef double deadline, next_progress, start

    def __cinit__(self, limits, counters):
        self.limits, self.counters = limits, counters
        self.clock, self.progress = limits.clock, limits.progress
        self.explored, self.stored = counters.explored, counters.stored
        self.calls, self.every = limits.calls, limits.CLOCK_EVERY
        self.has_max = limits.max_states is not None
        self.max_states = limits.max_states if self.has_max else 0
        self.has_deadline = limits.deadline is not None
        self.deadline = limits.deadline if self.has_deadline else 0.0
        self.next_progress, self.start = limits.next_progress, limits.start

    cdef int tick(self) except -1:
        cdef double now
        if self.has_max and self.stored >= self.max_states:
            raise LimitReached("max-states")
        self.calls += 1
        if self.calls % self.every:
            return 0
        now = self.clock()
        if self.progress is not None and now >= self.next_progress:
            self.sync()
            self.progress(self.counters, now - self.start)
            self.next_progress = now + 0.5
        if self.has_deadline and now >= self.deadline:
            raise LimitReached("timeout")
        return 0

    cdef void sync(self):
        self.counters.explored, self.counters.stored = self.explored, self.stored
        self.limits.calls, self.limits.next_progress = self.calls, self.next_progress

    cdef void resume(self):
        """Reads back what :meth:`sync` wrote, after Python code ticked the limits itself."""
        self.explored, self.stored = self.counters.explored, self.counters.stored
        self.calls, self.next_progress = self.limits.calls, self.limits.next_progress


cdef class Goal:
    """The compiled goal ``((process, location), ...)`` as a test on location vectors."""

    cdef Py_ssize_t n
    cdef Py_ssize_t *proc
    cdef Py_ssize_t *loc

    def __cinit__(self, tuple goal):
        cdef Py_ssize_t i
        self.n = len(goal)
        self.proc = <Py_ssize_t *>malloc(max(self.n, 1) * sizeof(Py_ssize_t))
        self.loc = <Py_ssize_t *>malloc(max(self.n, 1) * sizeof(Py_ssize_t))
        if self.proc == NULL or self.loc == NULL:
            raise MemoryError()
        for i, (p, l) in enumerate(goal):
            self.proc[i], self.loc[i] = p, l

    def __dealloc__(self):
        free(self.proc)
        free(self.loc)

    cdef inline bint reached(self, tuple locs):
        cdef Py_ssize_t i
        for i in range(self.n):
            if <Py_ssize_t>(<object>PyTuple_GET_ITEM(locs, self.proc[i])) != self.loc[i]:
                return False
        return True


cdef class _Candidate:
    """What :meth:`swa.reduction.Reduced._candidate` found for one process at one location, in C:
    the blocking invariant atoms, urgency, the partners that must be frozen, and the source
    locations of the handshake steps that are not independent (each makes the plan fail while its
    partner is there)."""

    cdef bint urgent
    cdef Py_ssize_t n_blocking, n_partners, n_dependent
    cdef long long *block
    cdef long long *bx
    cdef long long *bc
    cdef long long *partner
    cdef long long *dep_q
    cdef long long *dep_loc

    def __cinit__(self, tuple candidate, list edges):
        blocking, urgent, partners, local_ok, handshakes = candidate
        dependent = [(q, edges[q][j][0]) for q, j, ok in handshakes if not ok]
        cdef Py_ssize_t i
        self.urgent = urgent
        self.n_blocking, self.n_partners, self.n_dependent = len(blocking), len(partners), len(dependent)
        self.block = <long long *>malloc((2 * self.n_blocking + self.n_partners + 2 * self.n_dependent + 1)
                                         * sizeof(long long))
        if self.block == NULL:
            raise MemoryError()
        self.bx = self.block
        self.bc = self.bx + self.n_blocking
        self.partner = self.bc + self.n_blocking
        self.dep_q = self.partner + self.n_partners
        self.dep_loc = self.dep_q + self.n_dependent
        for i, (x, c) in enumerate(blocking):
            self.bx[i], self.bc[i] = word(x), word(c)
        for i, q in enumerate(partners):
            self.partner[i] = q
        for i, (q, l) in enumerate(dependent):
            self.dep_q[i], self.dep_loc[i] = q, l

    def __dealloc__(self):
        free(self.block)


DEF NEVER = 0
DEF ALWAYS = 1
DEF IF_HELD = 2


cdef class Reduction:
    """:meth:`swa.reduction.Reduced.successors`, compiled: per state, the first process (by index)
    that is in a plan of :meth:`~swa.reduction.Reduced._plan` and forces (:func:`swa.reduction.forced`)
    decides, as there; the plan of a process is computed from per-location tables when it forces,
    instead of per location vector in advance (the same plan, so the same successors)."""

    cdef object successors
    cdef bint active
    cdef Py_ssize_t n
    cdef list candidates  # per process, per location: a _Candidate or None
    cdef list frozen      # per process, per location: NEVER, ALWAYS or IF_HELD
    cdef list holders     # per process: its resource's holders {p: locations} (or None)

    def __cinit__(self, reduced):
        sem = reduced.sem
        self.successors = sem.successors
        self.active = reduced.active
        self.n = len(sem.processes)
        self.candidates = []
        self.frozen = []
        self.holders = []
        for p in range(self.n):
            self.candidates.append([None if c is None or not c[3] else _Candidate(c, reduced.edges)
                                    for c in reduced.candidates[p]])
            res = reduced.resources.get(p)
            kinds = []
            for loc, here in enumerate(reduced.leaving[p]):
                if not here:
                    kinds.append(ALWAYS)
                elif res is None or loc not in res.held:
                    kinds.append(NEVER)
                else:
                    kinds.append(IF_HELD if all(e.target not in res.held for e in here) else NEVER)
            self.frozen.append(kinds)
            self.holders.append(reduced.holders.get(p))

    cdef bint plans(self, Py_ssize_t p, tuple locs, _Candidate c) except -1:
        """Whether ``p`` is in the plan of ``locs`` (:meth:`swa.reduction.Reduced._plan`)."""
        cdef Py_ssize_t i, q, kind
        for i in range(c.n_partners):
            q = c.partner[i]
            kind = (<list>self.frozen[q])[<Py_ssize_t>(<object>PyTuple_GET_ITEM(locs, q))]
            if kind == NEVER:
                return False
            if kind == IF_HELD:
                holding = (<dict>self.holders[q]).get(p)
                if holding is None or <object>PyTuple_GET_ITEM(locs, p) not in holding:
                    return False
        for i in range(c.n_dependent):
            if <Py_ssize_t>(<object>PyTuple_GET_ITEM(locs, c.dep_q[i])) == c.dep_loc[i]:
                return False
        return True

    cdef bint forces(self, tuple vals, _Candidate c) except -1:
        cdef Py_ssize_t i
        if c.urgent:
            return True
        for i in range(c.n_blocking):
            if <object>PyTuple_GET_ITEM(vals, c.bx[i]) >= c.bc[i]:
                return True
        return False

    cpdef list expand(self, tuple state):
        """The successors of ``state`` in the reduced system, as a list ``(action, state, delay)``."""
        cdef tuple locs = <tuple>state[0], vals = <tuple>state[1]
        cdef Py_ssize_t p, q
        cdef _Candidate c
        everything = None
        if self.active:
            for p in range(self.n):
                cand = (<list>self.candidates[p])[<Py_ssize_t>(<object>PyTuple_GET_ITEM(locs, p))]
                if cand is None:
                    continue
                c = <_Candidate>cand
                if not self.forces(vals, c) or not self.plans(p, locs, c):
                    continue
                if everything is None:
                    everything = self.all(state)
                steps = []
                for s in <list>everything:
                    action = (<tuple>s)[0]
                    if action is not None:
                        for move in <tuple>action:
                            if <Py_ssize_t>((<tuple>move)[0]) == p:
                                steps.append(s)
                                break
                if steps:
                    return steps
        if everything is None:
            everything = self.all(state)
        return everything

    cdef list all(self, tuple state):
        """Every successor of ``state`` (the compiled successors' list itself)."""
        out = self.successors(state)
        return out if type(out) is list else list(out)

    def __call__(self, tuple state) -> list:
        return self.expand(state)


cdef class Children:
    """The successors kept by :meth:`Search.promising`: actions and states (Python), times and
    bounds (int64), and, after :meth:`order`, their indices best first."""

    cdef list actions, states
    cdef Py_ssize_t n, size
    cdef long long *nt
    cdef long long *h
    cdef Py_ssize_t *rank

    def __cinit__(self):
        self.actions, self.states = [], []
        self.n, self.size = 0, 0
        self.nt = self.h = NULL
        self.rank = NULL

    def __dealloc__(self):
        free(self.nt)
        free(self.h)
        free(self.rank)

    cdef int push(self, object action, object state, long long nt, long long h) except -1:
        cdef Py_ssize_t size
        if self.n == self.size:
            size = 2 * self.size + 4
            self.nt = <long long *>realloc(self.nt, size * sizeof(long long))
            self.h = <long long *>realloc(self.h, size * sizeof(long long))
            self.rank = <Py_ssize_t *>realloc(self.rank, size * sizeof(Py_ssize_t))
            if self.nt == NULL or self.h == NULL or self.rank == NULL:
                raise MemoryError()
            self.size = size
        self.actions.append(action)
        self.states.append(state)
        self.nt[self.n], self.h[self.n] = nt, h
        self.n += 1
        return 0

    cdef void clear(self) noexcept:
        del self.actions[:]
        del self.states[:]
        self.n = 0

    cdef void order(self) noexcept:
        """Ranks by time + bound, ties in generation order (a stable insertion sort: few children)."""
        cdef Py_ssize_t i, j, k
        cdef long long f
        for i in range(self.n):
            k, f = i, self.nt[i] + self.h[i]
            j = i
            while j > 0 and self.nt[self.rank[j - 1]] + self.h[self.rank[j - 1]] > f:
                self.rank[j] = self.rank[j - 1]
                j -= 1
            self.rank[j] = k


cdef class _Frame:
    """One DFS stack frame: a state's children, the next to try, the action that led to it."""

    cdef Children children
    cdef Py_ssize_t next
    cdef object action


cdef class Search:
    """What the loops share: the reduced successors, the goal, the bound, the store, the limits,
    and the incumbent (time ``best``, NO_BOUND while none or the search's ``upper``, and its actions:
    empty while no goal was reached)."""

    cdef object sem, successors, bound, store, improver, goal_spec
    cdef ClockStore clocks   # the store, when a ClockStore (else None: a TimeStore)
    cdef TimeStore times     # the store, when a TimeStore
    cdef Bound words         # the bound, when the compiled combined bound (else None)
    cdef Goal goal
    cdef Ticker ticker
    cdef long long best, nt
    cdef long long lower     # at a limit: the loop's least pending estimate (swa.search, "Lower bounds")
    cdef tuple best_actions

    def __cinit__(self, sem, tuple goal, bound, limits, counters, store, long long upper):
        self.sem = sem
        self.successors = Reduction(sem).expand if isinstance(sem, Reduced) else sem.successors
        self.goal, self.goal_spec, self.improver = Goal(goal), goal, None
        self.bound, self.store = bound, store
        self.clocks = store if type(store) is ClockStore else None
        self.times = store if type(store) is TimeStore else None
        self.words = bound if type(bound) is Bound else None
        self.ticker = Ticker(limits, counters)
        self.best, self.best_actions, self.lower = upper, (), NO_BOUND

    cdef long long judge(self, tuple item, long long t) except? -1:
        """One successor ``(action, state, delay)`` of a state at ``t``, as :func:`swa.search._promising`
        judges it (after a tick): its bound (0 for a goal), or NO_BOUND when the store covers it or
        its bound is infinite; its time is left in ``nt``."""
        self.ticker.tick()
        action, nxt, d = item
        self.nt = plus(t, word(d))
        if self.covers(<tuple>nxt, self.nt, action is not None):
            return NO_BOUND
        h = 0 if self.goal.reached(<tuple>(<tuple>nxt)[0]) else self.estimate(<tuple>nxt, self.nt)
        if h != NO_BOUND:
            plus(self.nt, h)
        return h

    cdef inline bint covers(self, tuple s, long long t, bint discrete) except -1:
        if self.clocks is not None:
            return self.clocks.covers_at(s, t, discrete)
        return self.times.covers_at(s, t)

    cdef inline int add(self, tuple s, long long t, bint discrete) except -1:
        """Stores ``s`` at ``t`` and counts the stored states."""
        if self.clocks is not None:
            self.clocks.add_at(s, t, discrete)
            self.ticker.stored = self.clocks.count
        else:
            self.times.add_at(s, t)
            self.ticker.stored = len(self.times.times)
        return 0

    cdef inline bint current(self, tuple s, long long t) except -1:
        if self.clocks is not None:
            return self.clocks.current_at(s, t)
        return self.times.current_at(s, t)

    cdef inline long long estimate(self, tuple s, long long t) except? -2:
        """The bound of ``s``, reached at ``t``, as an int64 (NO_BOUND: infinite), as :func:`estimate`
        reads it; from the compiled bound, once it reaches what makes ``t`` + bound meet the incumbent,
        a lower bound of it that does (:meth:`swa._core.Bound.word_value`): every loop drops such a
        state (the DFS keeps it last among its siblings, where it is cut: the same steps), so the
        search does the same."""
        cdef long long h
        if self.words is not None:
            self.words.word_value(s, NO_BOUND if self.best == NO_BOUND else self.best - t, &h)
            return h
        return estimate(self.bound(s))

    cdef int promising(self, tuple s, long long t, Children out) except -1:
        """:func:`swa.search._promising` into ``out``: successors not covered in the store, with a
        finite bound (0 for a goal)."""
        cdef long long h
        for item in self.successors(s):
            h = self.judge(<tuple>item, t)
            if h != NO_BOUND:
                out.push((<tuple>item)[0], (<tuple>item)[1], self.nt, h)
        return 0

    cdef object found(self, bint complete, limit):
        low = None if limit is None or self.lower == NO_BOUND else min(self.lower, self.best)
        return Found(self.best if self.best_actions else None, self.best_actions, complete, limit, low)

    cdef int improve(self, long long budget) except -1:
        """:func:`swa.search._dive`'s local search (:mod:`swa.improve`, the same Python object and
        calls), on the incumbent, counted and limited by the ticker's counters and limits."""
        if self.improver is None:
            self.improver = improver_for(self.sem, self.sem.goal_test(self.goal_spec))
        incumbent = Incumbent(self.best, self.best_actions)
        self.ticker.sync()
        try:
            self.improver.run(incumbent, budget, self.ticker.limits, self.ticker.counters)
        finally:
            self.best, self.best_actions = incumbent.time, incumbent.actions
            self.ticker.resume()
        return 0

    cdef long long dive(self, long long h0, int stage) except? -2:
        """:func:`swa.search._dive` number ``stage``: beam searches from the initial state, improving
        the incumbent; the explored count for the next dive, or -1 for none. A level's candidates are
        ranked in C (time + bound, time, then the order they were first met, as the stable sort of
        the Python dive ranks them), and each kept state is a node of a tree of parent indices
        (:class:`Nodes`) instead of a tuple of the actions to it; with :func:`swa.search.dive_diverse`,
        the first of each location vector in that order."""
        cdef long long t, nt, f, h
        cdef bint truncated, diverse = dive_diverse(stage)
        cdef Py_ssize_t width, i, n, slot, kept, taken
        cdef Beam beam = Beam()
        cdef Nodes nodes
        cdef list level_states, level_nodes, states
        cdef long long *level_t = NULL
        cdef Packer packer = self.clocks.packer if self.clocks is not None else self.times.packer
        cdef long long start = self.ticker.explored
        s0 = self.sem.initial()
        try:
            for width in dive_widths(stage):
                if self.best <= h0:
                    return -1
                truncated = False
                seen = {packer.key_of(<tuple>s0): 0}  # per state met (its key), its least time
                nodes = Nodes()
                level_states, level_nodes = [s0], [nodes.push(-1, None)]
                level_t = <long long *>realloc(level_t, sizeof(long long))
                if level_t == NULL:
                    raise MemoryError()
                level_t[0] = 0
                while level_states:
                    below = {}  # per state met at this depth (its key), its slot in beam
                    beam.clear()
                    states = []
                    for i in range(len(level_states)):
                        s, t = level_states[i], level_t[i]
                        self.ticker.tick()
                        self.ticker.explored += 1
                        for item in self.successors(s):
                            self.ticker.tick()
                            action, nxt, d = <tuple>item
                            nt = plus(t, word(d))
                            if self.goal.reached(<tuple>(<tuple>nxt)[0]):
                                if nt < self.best:
                                    self.best = nt
                                    self.best_actions = nodes.path(<Py_ssize_t>level_nodes[i]) + (action,)
                                continue
                            key = packer.key_of(<tuple>nxt)  # one hash per successor: a key's is kept
                            old = seen.get(key)
                            if old is not None and <long long>old <= nt:
                                continue
                            seen[key] = nt
                            h = self.estimate(<tuple>nxt, nt)
                            if h == NO_BOUND:
                                continue
                            f = plus(nt, h)
                            if f < self.best:
                                known = below.get(key)
                                if known is None:
                                    slot = beam.add()
                                    below[key] = slot
                                    states.append(nxt)
                                else:
                                    slot = <Py_ssize_t>known
                                beam.set(slot, f, nt, level_nodes[i], action)
                    n = beam.rank()
                    level_states, level_nodes = [], []
                    level_t = <long long *>realloc(level_t, (min(n, width) + 1) * sizeof(long long))
                    if level_t == NULL:
                        raise MemoryError()
                    kept = taken = 0
                    met = set()  # with diverse: the location vectors of the candidates taken
                    for i in range(n):
                        slot = beam.order[i].slot
                        if diverse:
                            locations = (<tuple>states[slot])[0]
                            if locations in met:
                                continue
                            met.add(locations)
                        if taken == width:
                            truncated = True  # one candidate more than the width
                            break
                        taken += 1
                        if beam.order[i].f < self.best:
                            level_states.append(states[slot])
                            level_nodes.append(nodes.push(beam.parent[slot], beam.actions[slot]))
                            level_t[kept] = beam.order[i].nt
                            kept += 1
                if not truncated:
                    return -1
            if self.best > h0 and dive_improves(stage):
                self.improve(self.ticker.explored - start)
            return -1 if self.best <= h0 else 2 * self.ticker.explored
        finally:
            free(level_t)


cdef struct Ranked:
    long long f
    long long nt
    Py_ssize_t slot


cdef int ranked_cmp(const void *a, const void *b) noexcept nogil:
    """The order of a dive's candidates: time + bound, time, then the slot (the order first met)."""
    cdef const Ranked *x = <const Ranked *>a
    cdef const Ranked *y = <const Ranked *>b
    if x.f != y.f:
        return -1 if x.f < y.f else 1
    if x.nt != y.nt:
        return -1 if x.nt < y.nt else 1
    return -1 if x.slot < y.slot else (1 if x.slot > y.slot else 0)


cdef class Beam:
    """One level of a dive's candidates: per slot (a state, in the order first met) its time + bound,
    time, parent node and action; :meth:`rank` sorts them into ``order``."""

    cdef Ranked *order
    cdef long long *parent
    cdef list actions
    cdef Py_ssize_t n, size

    def __cinit__(self):
        self.order, self.parent, self.actions, self.n, self.size = NULL, NULL, [], 0, 0

    def __dealloc__(self):
        free(self.order)
        free(self.parent)

    cdef void clear(self) noexcept:
        self.n = 0
        del self.actions[:]

    cdef Py_ssize_t add(self) except -1:
        """A new slot (its values set by :meth:`set`)."""
        if self.n == self.size:
            self.size = 2 * self.size + 64
            self.order = <Ranked *>realloc(self.order, self.size * sizeof(Ranked))
            self.parent = <long long *>realloc(self.parent, self.size * sizeof(long long))
            if self.order == NULL or self.parent == NULL:
                raise MemoryError()
        self.actions.append(None)
        self.n += 1
        return self.n - 1

    cdef void set(self, Py_ssize_t slot, long long f, long long nt, long long parent, object action) noexcept:
        self.order[slot].f, self.order[slot].nt, self.order[slot].slot = f, nt, slot
        self.parent[slot] = parent
        self.actions[slot] = action

    cdef Py_ssize_t rank(self) noexcept:
        """Sorts the slots into ``order``; returns their number."""
        qsort(self.order, self.n, sizeof(Ranked), ranked_cmp)
        return self.n


ctypedef object (*Loop)(Search, tuple, long long, bint, long long)


cdef object run(Loop loop, sem, tuple goal, bound, limits, counters, bint first, store, dive_after, upper):
    """The search ``loop`` from the initial state (what :func:`dfs` and :func:`astar` share): a goal
    or an infinite bound there ends it at once; else ``s0`` is stored at time 0 and ``loop(search,
    s0, its bound, first, the explored count to dive at or -1)`` runs, with the cyclic garbage
    collector paused (states are tuples of ints: no cycles to collect, and its passes over the store
    cost about 6 %), until it answers or a limit stops it (the incumbent, not complete). ``upper``
    (an int, or None): the incumbent's time before any goal is reached, as :func:`swa.search.dfs`'s."""
    cdef Search S = Search(sem, goal, bound, limits, counters, store,
                           NO_BOUND if upper is None or upper >= NO_BOUND else word(upper))
    cdef long long h0
    s0 = sem.initial()
    if S.goal.reached(<tuple>s0[0]):
        return Found(0, (), True, None)
    h0 = estimate(bound(s0))
    if h0 == NO_BOUND or h0 >= S.best:
        return Found(None, (), True, None)
    store.add(s0, 0)
    S.ticker.stored = 1
    collecting = gc.isenabled()
    gc.disable()
    try:
        try:
            return loop(S, s0, h0, first, -1 if first or dive_after is None else dive_after)
        except LimitReached as hit:
            return S.found(False, hit.args[0])
    finally:
        S.ticker.sync()
        if collecting:
            gc.enable()


def dfs(sem, tuple goal, bound, limits, counters, bint first=False, store=None, dive_after=None,
        upper=None) -> Found:
    """:func:`swa.search.dfs` (the paper's branch-and-bound), compiled: the same search."""
    return run(dfs_loop, sem, goal, bound, limits, counters, first, store, dive_after, upper)


cdef _Frame new_frame(list spare, object action):
    """A frame for the state reached by ``action``: a spare one (its children cleared when it was
    popped), or a new one."""
    cdef _Frame fr
    if spare:
        fr = <_Frame>spare.pop()
    else:
        fr = _Frame()
        fr.children = Children()
    fr.next, fr.action = 0, action
    return fr


cdef inline void drop_frame(list stack, list spare) noexcept:
    """Pops the top frame, its children released, onto the spare frames."""
    cdef _Frame fr = <_Frame>stack.pop()
    fr.children.clear()
    fr.action = None
    spare.append(fr)


cdef object dfs_loop(Search S, tuple s0, long long h0, bint first, long long dive_at):
    cdef long long nt, f = h0  # f: the estimate of the child being explored
    cdef int stage = 0
    cdef _Frame frame, fr
    cdef Children children
    cdef Py_ssize_t k, i
    cdef list stack = [], spare = []  # spare: popped frames, reused (no allocation per explored state)
    try:
        frame = new_frame(spare, None)
        S.promising(s0, 0, frame.children)
        frame.children.order()
        stack.append(frame)
        while stack:
            S.ticker.tick()
            if dive_at >= 0 and S.ticker.explored >= dive_at:
                dive_at = S.dive(h0, stage)
                stage += 1
            frame = <_Frame>stack[len(stack) - 1]
            children = frame.children
            if frame.next >= children.n:
                drop_frame(stack, spare)
                continue
            k = children.rank[frame.next]
            frame.next += 1
            nt = children.nt[k]
            f = nt + children.h[k]
            if f >= S.best:
                drop_frame(stack, spare)  # children are sorted by f: none of the rest can do better
                continue
            action, nxt = children.actions[k], children.states[k]
            if S.goal.reached(<tuple>(<tuple>nxt)[0]):
                S.best = nt
                S.best_actions = tuple([(<_Frame>stack[i]).action for i in range(1, len(stack))]) + (action,)
                if first:
                    break
                continue
            if S.covers(<tuple>nxt, nt, action is not None):
                continue
            S.add(<tuple>nxt, nt, action is not None)
            S.ticker.explored += 1
            fr = new_frame(spare, action)
            S.promising(nxt, nt, fr.children)
            fr.children.order()
            stack.append(fr)
    except LimitReached:  # the child being explored and each frame's next child (swa.search, "Lower bounds")
        for frame in stack:
            children = frame.children
            if frame.next < children.n:
                k = children.rank[frame.next]
                f = min(f, children.nt[k] + children.h[k])
        S.lower = f
        raise
    return S.found(True, None)


cdef class Nodes:
    """A*'s search tree: per node (a pushed state), its parent node and the action from it; node 0
    is the initial state. Replaces a dict of parents keyed on full states."""

    cdef long long *parent
    cdef list actions
    cdef Py_ssize_t n, size

    def __cinit__(self):
        self.parent, self.actions, self.n, self.size = NULL, [], 0, 0

    def __dealloc__(self):
        free(self.parent)

    cdef Py_ssize_t push(self, long long parent, object action) except -1:
        if self.n == self.size:
            self.size = 2 * self.size + 1024
            self.parent = <long long *>realloc(self.parent, self.size * sizeof(long long))
            if self.parent == NULL:
                raise MemoryError()
        self.parent[self.n] = parent
        self.actions.append(action)
        self.n += 1
        return self.n - 1

    cdef tuple path(self, Py_ssize_t node):
        out = []
        while self.parent[node] >= 0:
            out.append(self.actions[node])
            node = self.parent[node]
        out.reverse()
        return tuple(out)


cdef struct Entry:
    long long f
    long long steps
    long long t
    long long node


cdef inline bint before(Entry *a, Entry *b) noexcept:
    """The order of the heap entries ``(f, -steps, time, node)`` (:func:`swa.search.astar`'s; node ids
    are unique: a total order)."""
    if a.f != b.f:
        return a.f < b.f
    if a.steps != b.steps:
        return a.steps > b.steps
    if a.t != b.t:
        return a.t < b.t
    return a.node < b.node


cdef class Heap:
    """A binary heap of :class:`Entry`, with the state of each entry's node held (``states``, by
    node) until it is popped, packed (``packer``: a frontier of packed keys takes a fraction of
    the memory of one of state tuples)."""

    cdef Entry *entries
    cdef Py_ssize_t n, size
    cdef list states
    cdef Packer packer

    def __cinit__(self, Packer packer not None):
        self.entries, self.n, self.size, self.states = NULL, 0, 0, []
        self.packer = packer

    def __dealloc__(self):
        free(self.entries)

    cdef int push(self, long long f, long long steps, long long t, long long node, object state) except -1:
        cdef Py_ssize_t i, up
        cdef Entry e
        if self.n == self.size:
            self.size = 2 * self.size + 1024
            self.entries = <Entry *>realloc(self.entries, self.size * sizeof(Entry))
            if self.entries == NULL:
                raise MemoryError()
        e.f, e.steps, e.t, e.node = f, steps, t, node
        i = self.n
        self.n += 1
        while i > 0:
            up = (i - 1) >> 1
            if not before(&e, &self.entries[up]):
                break
            self.entries[i] = self.entries[up]
            i = up
        self.entries[i] = e
        self.states.append(self.packer.key_of(state))  # nodes are pushed in order: node == len(states)
        return 0

    cdef Entry pop(self):
        cdef Entry top = self.entries[0], last
        cdef Py_ssize_t i = 0, child
        self.n -= 1
        if self.n > 0:
            last = self.entries[self.n]
            while True:
                child = 2 * i + 1
                if child >= self.n:
                    break
                if child + 1 < self.n and before(&self.entries[child + 1], &self.entries[child]):
                    child += 1
                if not before(&self.entries[child], &last):
                    break
                self.entries[i] = self.entries[child]
                i = child
            self.entries[i] = last
        return top


def astar(sem, tuple goal, bound, limits, counters, bint first=False, store=None, dive_after=None,
          upper=None) -> Found:
    """:func:`swa.search.astar` (best first on time + bound), compiled: the same search."""
    return run(astar_loop, sem, goal, bound, limits, counters, first, store, dive_after, upper)


cdef object astar_loop(Search S, tuple s0, long long h0, bint first, long long dive_at):
    cdef long long t, nt, h
    cdef int stage = 0
    cdef Py_ssize_t node
    cdef Entry top
    cdef Nodes nodes = Nodes()
    cdef Heap heap = Heap(packer_for(S.sem))
    heap.push(h0, 0, 0, nodes.push(-1, None), s0)
    top.f = h0
    try:
        while heap.n:
            S.ticker.tick()
            if dive_at >= 0 and S.ticker.explored >= dive_at:
                dive_at = S.dive(h0, stage)
                stage += 1
            top = heap.pop()
            s = heap.packer.state_of(<bytes>heap.states[top.node])
            heap.states[top.node] = None
            if top.f >= S.best:
                break  # every estimate left is no better than the incumbent
            t = top.t
            if not S.current(<tuple>s, t):
                continue
            if S.goal.reached(<tuple>(<tuple>s)[0]):
                return Found(t, nodes.path(top.node), True, None)
            S.ticker.explored += 1
            for item in S.successors(s):  # _promising, each successor pushed before the next is made
                h = S.judge(<tuple>item, t)
                nt = S.nt
                if h == NO_BOUND or nt + h >= S.best:
                    continue
                action, nxt = (<tuple>item)[0], (<tuple>item)[1]
                S.add(<tuple>nxt, nt, action is not None)
                node = nodes.push(top.node, action)
                if first and h == 0 and S.goal.reached(<tuple>(<tuple>nxt)[0]):
                    return Found(nt, nodes.path(node), True, None)
                heap.push(nt + h, top.steps + (action is not None), nt, node, nxt)
    except LimitReached:  # the last estimate popped and the frontier's least (swa.search, "Lower bounds")
        S.lower = min(top.f, heap.entries[0].f) if heap.n else top.f
        raise
    return S.found(True, None)
