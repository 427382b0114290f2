# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True, initializedcheck=False
"""The gridlock test of :mod:`traffic.deadlock`, compiled: :meth:`traffic.deadlock.Gridlock._verdict`
on C arrays, the same verdicts (docs/traffic.md, "Gridlock"; ``tests/test_deadlock.py`` compares them).

:class:`Verdicts` reads the tables of a :class:`~traffic.deadlock.Gridlock` once, as integer arrays
(cars, controllers and lanes by index, a set of cars as the bits of a 64-bit word), and follows the
Python test step by step and in the same order: the cars bound for a passage, the closed controllers
and who frees them, each car's options, the cyclic pre-test, the greatest fixpoint of the stuck cars,
then the races of the cars that cannot stop. It only compares the tables' integers and hands them
back in the races, never computes with them. A queue whose head names no car is left to the Python
test (which would fail on it).
"""

from cpython.tuple cimport PyTuple_GET_ITEM, PyTuple_GET_SIZE
from libc.stdlib cimport free, malloc

from swa.bounds import INF

ctypedef unsigned long long Cars
"""A set of cars: bit ``c`` for the car of index ``c``."""

DEF MAX_CARS = 64
DEF LIMIT = 2**62
DEF NO_CAR = -1
DEF NOT_A_CAR = -2


cdef long long word(object v) except? -1:
    """A table's integer; OverflowError when it is not below 2**62 in magnitude (the Python test runs)."""
    if not -LIMIT < v < LIMIT:
        raise OverflowError("a gridlock table's integer is not below 2**62")
    return v


cdef long long *take(list values, long long **pos) except NULL:
    """``values`` copied to ``pos[0]`` (each a table's integer, :func:`word`), which moves past them."""
    cdef long long *out = pos[0]
    cdef Py_ssize_t j
    for j in range(len(values)):
        out[j] = word(values[j])
    pos[0] = out + len(values)
    return out


cdef long long *room(Py_ssize_t n, long long **pos) noexcept:
    """``n`` words of scratch at ``pos[0]``, which moves past them."""
    cdef long long *out = pos[0]
    pos[0] = out + n
    return out


cdef inline Py_ssize_t index(tuple t, Py_ssize_t i):
    return <Py_ssize_t><object>PyTuple_GET_ITEM(t, i)


cdef inline tuple item(tuple t, Py_ssize_t i):
    return <tuple>PyTuple_GET_ITEM(t, i)


cdef class Verdicts:
    """:meth:`traffic.deadlock.Gridlock._verdict` of ``g`` on arrays (:meth:`verdict`), and
    :meth:`traffic.deadlock.Gridlock.__call__` with it on ``g``'s cache of at most ``cache_size`` verdicts
    (calling the object); OverflowError (the Python test runs) for more than 64 cars or a table's integer
    not below 2**62."""

    cdef object g
    cdef dict cache
    cdef Py_ssize_t cache_size
    cdef Py_ssize_t n_cars, n_ctrl, n_counts
    cdef long long *block
    cdef Cars *cars_block
    # per car c
    cdef long long *car_proc
    cdef long long *car_clock
    cdef long long *where_base     # index of its location 0 in ``where``
    cdef long long *where          # per (car, location): the passage it is bound for there, or -1
    cdef long long *entry_base     # index of its passage 0 among the (car, passage) entries
    # per (car, passage) entry; a ``*_start`` array has one more entry, the end
    cdef long long *at             # where the passage is on the car's clock
    cdef long long *no_stop        # 1 when the car makes the passage the instant it reaches it
    cdef long long *lane_start
    cdef long long *lane_ch        # per lane there: channel, own symbol (-1: it pushes), capacity (-1: it pops)
    cdef long long *lane_sym
    cdef long long *lane_cap
    cdef long long *ahead_start
    cdef long long *ahead_k        # the controllers that may keep it closed (-1: none of the test's)
    cdef long long *passed_start
    cdef long long *passed_proc    # the points it passes: process, its ``blocked`` location, its clock
    cdef long long *passed_loc
    cdef long long *passed_y
    # per channel
    cdef long long *sym_start
    cdef long long *sym_car        # per (channel, symbol): the car it names, or -2
    cdef long long *exit_at        # per (channel, car): where the passage that pops the car is on its clock
    # per controller k: the counted stretches (``g.counts``), then the points (``g.points``)
    cdef long long *k_inside       # a stretch: its ``in_`` and ``out_`` channels (-1: none), its starters
    cdef long long *k_gone
    cdef long long *k_starters
    cdef long long *k_proc         # a point: its process (-1 for a stretch)
    cdef long long *held_start
    cdef long long *held           # per (point, location): 1 when held there
    cdef long long *member_start
    cdef long long *member_car     # who frees it: car, after which passage it counts (< 0: always), passage
    cdef long long *member_after
    cdef long long *member_free
    cdef long long *user_start
    cdef long long *user_car       # whom it may keep waiting: car, passage
    cdef long long *user_passage
    # the scratch of one verdict
    cdef long long *pending        # per car: the passage it is bound for, or -1
    cdef long long *stuck          # per car: the passage it waits at forever, or -1
    cdef long long *option_first   # per car: its first option (-1: none), then ``option_next``
    cdef long long *option_last
    cdef long long *order          # the cars with options, in the order of their first
    cdef long long *closed         # per controller: 1 when closed; its blockers ``pair_*[start:end]``
    cdef long long *blocking_start
    cdef long long *blocking_end
    cdef long long *pair_car
    cdef long long *pair_free
    cdef long long *option_next
    cdef long long *option_passage
    cdef long long *option_ref     # >= 0: controller k; < 0: the queue's head, car -ref - 1
    cdef long long *sorted_options
    cdef Cars *blocking_cars       # per controller: its blockers
    cdef Cars *car_blockers        # per car: the blockers of its options

    def __cinit__(self, g, Py_ssize_t cache_size):
        self.g, self.cache, self.cache_size = g, g.verdicts, cache_size
        cars = [p for p, _ in g.bound_for]
        if len(cars) > MAX_CARS:
            raise OverflowError("more than 64 cars")
        car = {p: c for c, p in enumerate(cars)}
        keys = [c[0] for c in g.counts] + [(proc, "held") for proc, _, _ in g.points]
        ctrl = {key: k for k, key in enumerate(keys)}
        self.n_cars, self.n_ctrl, self.n_counts = len(cars), len(keys), len(g.counts)
        car_clock, where_base, where, entry_base = [], [], [], []
        at, no_stop, lane_start, lane_ch, lane_sym, lane_cap = [], [], [], [], [], []
        ahead_start, ahead_k, passed_start, passed_proc, passed_loc, passed_y = [], [], [], [], [], []
        for p, bound in g.bound_for:
            car_clock.append(g.clock[p])
            where_base.append(len(where))
            where += [-1 if i is None else i for i in bound]
            entry_base.append(len(at))
            for i, value in enumerate(g.at[p]):
                at.append(value)
                no_stop.append(i in g.no_stop[p])
                lane_start.append(len(lane_ch))
                for channel, symbol, capacity in g.queues[p, i]:
                    lane_ch.append(channel)
                    lane_sym.append(-1 if symbol is None else symbol)
                    lane_cap.append(-1 if capacity is None else capacity)
                ahead_start.append(len(ahead_k))
                ahead_k += [ctrl.get(key, -1) for key in g.ahead[p, i]]
                passed_start.append(len(passed_proc))
                for proc, location, y in g.blocked[p, i]:
                    passed_proc.append(proc)
                    passed_loc.append(location)
                    passed_y.append(y)
        sym_start, sym_car, exit_at = [], [], []
        for channel, named in enumerate(g.car_of):
            sym_start.append(len(sym_car))
            sym_car += [car.get(named[s], NOT_A_CAR) if s in named else NOT_A_CAR
                        for s in range(max(named, default=-1) + 1)]
            exit_at += [g.at[p][g.exit_of[channel, p]] if (channel, p) in g.exit_of else 0 for p in cars]
        k_inside, k_gone, k_starters, k_proc, held_start, held = [], [], [], [], [], []
        member_start, member_car, member_after, member_free = [], [], [], []
        user_start, user_car, user_passage = [], [], []
        for k, key in enumerate(keys):
            held_start.append(len(held))
            if k < self.n_counts:
                _, inside, gone, starters, members = g.counts[k]
                k_inside.append(-1 if inside is None else inside)
                k_gone.append(-1 if gone is None else gone)
                k_starters.append(starters)
                k_proc.append(-1)
            else:
                proc, locations, holders = g.points[k - self.n_counts]
                members = [(h, -2, passage) for h, passage in holders]  # frees it from any passage up to its own
                k_inside.append(-1)
                k_gone.append(-1)
                k_starters.append(0)
                k_proc.append(proc)
                held += [location in locations for location in range(max(locations, default=-1) + 1)]
            member_start.append(len(member_car))
            for h, after, passage in members:
                member_car.append(car[h])
                member_after.append(after)
                member_free.append(passage)
            user_start.append(len(user_car))
            for p, i in g.users[key]:
                user_car.append(car[p])
                user_passage.append(i)
        for starts, items in ((lane_start, lane_ch), (ahead_start, ahead_k), (passed_start, passed_proc),
                              (sym_start, sym_car), (held_start, held), (member_start, member_car),
                              (user_start, user_car)):
            starts.append(len(items))
        n_options = len(lane_ch) + len(user_car) + 1
        n_pairs = len(member_car) + 1
        tables = [car_clock, where_base, where, entry_base, at, no_stop, lane_start, lane_ch, lane_sym, lane_cap,
                  ahead_start, ahead_k, passed_start, passed_proc, passed_loc, passed_y, sym_start, sym_car, exit_at,
                  k_inside, k_gone, k_starters, k_proc, held_start, held, member_start, member_car, member_after,
                  member_free, user_start, user_car, user_passage, cars]
        n_scratch = 5 * self.n_cars + 3 * self.n_ctrl + 2 * n_pairs + 4 * n_options
        self.block = <long long *>malloc((sum(map(len, tables)) + n_scratch + 1) * sizeof(long long))
        self.cars_block = <Cars *>malloc((self.n_ctrl + self.n_cars + 1) * sizeof(Cars))
        if self.block == NULL or self.cars_block == NULL:
            raise MemoryError()
        cdef long long *pos = self.block
        self.car_clock, self.where_base = take(car_clock, &pos), take(where_base, &pos)
        self.where, self.entry_base, self.at = take(where, &pos), take(entry_base, &pos), take(at, &pos)
        self.no_stop, self.lane_start, self.lane_ch = take(no_stop, &pos), take(lane_start, &pos), take(lane_ch, &pos)
        self.lane_sym, self.lane_cap = take(lane_sym, &pos), take(lane_cap, &pos)
        self.ahead_start, self.ahead_k = take(ahead_start, &pos), take(ahead_k, &pos)
        self.passed_start, self.passed_proc = take(passed_start, &pos), take(passed_proc, &pos)
        self.passed_loc, self.passed_y = take(passed_loc, &pos), take(passed_y, &pos)
        self.sym_start, self.sym_car, self.exit_at = take(sym_start, &pos), take(sym_car, &pos), take(exit_at, &pos)
        self.k_inside, self.k_gone = take(k_inside, &pos), take(k_gone, &pos)
        self.k_starters, self.k_proc = take(k_starters, &pos), take(k_proc, &pos)
        self.held_start, self.held = take(held_start, &pos), take(held, &pos)
        self.member_start, self.member_car = take(member_start, &pos), take(member_car, &pos)
        self.member_after, self.member_free = take(member_after, &pos), take(member_free, &pos)
        self.user_start, self.user_car = take(user_start, &pos), take(user_car, &pos)
        self.user_passage, self.car_proc = take(user_passage, &pos), take(cars, &pos)
        self.pending, self.stuck = room(self.n_cars, &pos), room(self.n_cars, &pos)
        self.option_first, self.option_last = room(self.n_cars, &pos), room(self.n_cars, &pos)
        self.order, self.closed = room(self.n_cars, &pos), room(self.n_ctrl, &pos)
        self.blocking_start, self.blocking_end = room(self.n_ctrl, &pos), room(self.n_ctrl, &pos)
        self.pair_car, self.pair_free = room(n_pairs, &pos), room(n_pairs, &pos)
        self.option_next, self.option_passage = room(n_options, &pos), room(n_options, &pos)
        self.option_ref, self.sorted_options = room(n_options, &pos), room(n_options, &pos)
        self.blocking_cars, self.car_blockers = self.cars_block, self.cars_block + self.n_ctrl

    def __dealloc__(self):
        free(self.block)
        free(self.cars_block)

    def __call__(self, tuple state):
        """``INF`` for a state with a gridlock or a lost race, else 0 (:meth:`traffic.deadlock.Gridlock.__call__`:
        the same cache, the races compared on Python integers)."""
        cdef tuple locs = item(state, 0), chans = item(state, 2), vals = item(state, 1)
        key = (locs, chans)
        found = self.cache.get(key)
        if found is None:
            found = self.verdict(locs, chans)
            if len(self.cache) >= self.cache_size:
                self.cache.clear()
            self.cache[key] = found
        if found is INF:
            return INF
        for x, arrive, y, free in <tuple>found:
            if free - vals[y] > arrive - vals[x]:
                return INF
        return 0

    def verdict(self, tuple locs, tuple chans):
        """:meth:`traffic.deadlock.Gridlock._verdict` of ``(locs, chans)``: ``INF`` (a gridlock) or the races."""
        cdef Py_ssize_t c, k, e, m, u, n_pairs = 0, n_order = 0, n_options = 0
        cdef long long i, h
        cdef Cars left, unblocked
        cdef bint any_pending = False
        for c in range(self.n_cars):
            i = self.where[self.where_base[c] + index(locs, self.car_proc[c])]
            self.pending[c] = i
            self.option_first[c] = -1
            self.car_blockers[c] = 0
            any_pending = any_pending or i >= 0
        if not any_pending:
            return ()
        for k in range(self.n_ctrl):  # the closed controllers, and the cars bound for a passage that free them
            self.closed[k] = self.is_closed(k, locs, chans)
            self.blocking_start[k] = n_pairs
            self.blocking_cars[k] = 0
            if self.closed[k]:
                for m in range(self.member_start[k], self.member_start[k + 1]):
                    h = self.member_car[m]
                    i = self.pending[h]
                    if i >= 0 and self.member_after[m] < i <= self.member_free[m]:
                        self.pair_car[n_pairs], self.pair_free[n_pairs] = h, self.member_free[m]
                        self.blocking_cars[k] |= (<Cars>1) << h
                        n_pairs += 1
            self.blocking_end[k] = n_pairs
        for c in range(self.n_cars):  # the options: the lanes at the passage a car is bound for ...
            i = self.pending[c]
            if i < 0:
                continue
            e = self.entry_base[c] + i
            for m in range(self.lane_start[e], self.lane_start[e + 1]):
                h = self.head_in_the_way(chans, m)
                if h == NOT_A_CAR:
                    return self.g._verdict(locs, chans)
                if h >= 0 and self.pending[h] >= 0:
                    n_options = self.add_option(c, i, -h - 1, n_options, &n_order)
                    self.car_blockers[c] |= (<Cars>1) << h
        for k in range(self.n_ctrl):  # ... then the closed controllers at it or at a later one
            if self.blocking_end[k] > self.blocking_start[k]:
                for u in range(self.user_start[k], self.user_start[k + 1]):
                    c = self.user_car[u]
                    if self.pending[c] >= 0 and self.user_passage[u] >= self.pending[c]:
                        n_options = self.add_option(c, self.user_passage[u], k, n_options, &n_order)
                        self.car_blockers[c] |= self.blocking_cars[k]
        left = 0  # the cyclic pre-test (traffic.deadlock._cyclic): drop the unblocked cars, round by round
        for m in range(n_order):
            left |= (<Cars>1) << self.order[m]
        while left:
            unblocked = 0
            for m in range(n_order):
                c = self.order[m]
                if (left >> c) & 1 and not (self.car_blockers[c] & left):
                    unblocked |= (<Cars>1) << c
            if not unblocked:
                break
            left &= ~unblocked
        if left and self.stuck_cars(n_order):
            return INF
        return self.races(locs, chans)

    cdef bint is_closed(self, Py_ssize_t k, tuple locs, tuple chans):
        """A stretch with a direction counted in it (cars inside, or starters not yet gone), a held point."""
        cdef Py_ssize_t location
        if k < self.n_counts:
            return ((self.k_inside[k] >= 0 and PyTuple_GET_SIZE(item(chans, self.k_inside[k])) > 0)
                    or (self.k_gone[k] >= 0 and PyTuple_GET_SIZE(item(chans, self.k_gone[k])) < self.k_starters[k]))
        location = index(locs, self.k_proc[k])
        return 0 <= location < self.held_start[k + 1] - self.held_start[k] and self.held[self.held_start[k] + location]

    cdef long long head_in_the_way(self, tuple chans, Py_ssize_t m):
        """The car at the head of lane ``m``'s queue when it keeps the passage waiting (another car to pop
        first, or a full queue to push onto), -1 when it does not, -2 when the head names no car."""
        cdef tuple q = item(chans, self.lane_ch[m])
        cdef Py_ssize_t size = PyTuple_GET_SIZE(q), symbol
        if size == 0:
            return NO_CAR
        symbol = index(q, 0)
        if (symbol == self.lane_sym[m]) if self.lane_cap[m] < 0 else (size < self.lane_cap[m]):
            return NO_CAR
        if not 0 <= symbol < self.sym_start[self.lane_ch[m] + 1] - self.sym_start[self.lane_ch[m]]:
            return NOT_A_CAR
        return self.sym_car[self.sym_start[self.lane_ch[m]] + symbol]

    cdef Py_ssize_t add_option(self, Py_ssize_t c, long long passage, long long ref, Py_ssize_t n,
                               Py_ssize_t *n_order):
        """Append option ``n`` (``passage``, ``ref``) to car ``c``'s; the number of options after it."""
        self.option_passage[n], self.option_ref[n], self.option_next[n] = passage, ref, -1
        if self.option_first[c] < 0:
            self.option_first[c] = n
            self.order[n_order[0]] = c
            n_order[0] += 1
        else:
            self.option_next[self.option_last[c]] = n
        self.option_last[c] = n
        return n + 1

    cdef bint stuck_cars(self, Py_ssize_t n_order):
        """:func:`traffic.deadlock._stuck`: whether the greatest fixpoint of the stuck cars is not empty,
        each car at the earliest of its options (by passage, stably) that a car still stuck blocks from
        a passage not before the one where that car waits."""
        cdef Py_ssize_t m, c, o, n, a, b, first, end, left = n_order
        cdef long long at, ref, p
        cdef bint changed = True, blocks
        n = 0
        for c in range(self.n_cars):
            self.stuck[c] = -1
        for m in range(n_order):  # each car's options sorted by passage (a stable insertion sort)
            c = self.order[m]
            self.stuck[c] = self.pending[c]
            first = n
            o = self.option_first[c]
            while o >= 0:
                a = n
                while a > first and self.option_passage[self.sorted_options[a - 1]] > self.option_passage[o]:
                    self.sorted_options[a] = self.sorted_options[a - 1]
                    a -= 1
                self.sorted_options[a] = o
                n += 1
                o = self.option_next[o]
            self.option_first[c] = first  # from here on: where its sorted options start
            self.option_last[c] = n
        while changed and left:
            changed = False
            for m in range(n_order):
                c = self.order[m]
                if self.stuck[c] < 0:
                    continue
                at = -1
                for a in range(self.option_first[c], self.option_last[c]):
                    o = self.sorted_options[a]
                    ref = self.option_ref[o]
                    if ref < 0:  # the queue's head h, freeing it at the passage it is bound for
                        p = -ref - 1
                        blocks = self.stuck[p] >= 0 and self.pending[p] >= self.stuck[p]
                    else:
                        blocks = False
                        for b in range(self.blocking_start[ref], self.blocking_end[ref]):
                            p = self.pair_car[b]
                            if self.stuck[p] >= 0 and self.pair_free[b] >= self.stuck[p]:
                                blocks = True
                                break
                    if blocks:
                        at = self.option_passage[o]
                        break
                if at < 0:
                    self.stuck[c] = -1
                    left -= 1
                    changed = True
                elif at != self.stuck[c]:
                    self.stuck[c] = at
                    changed = True
        return left > 0

    cdef tuple races(self, tuple locs, tuple chans):
        """:meth:`traffic.deadlock.Gridlock._races`: the races of every car that cannot stop before its
        passage, in the same order."""
        cdef Py_ssize_t c, e, m, k, b
        cdef long long i, h, x, arrive
        out = []
        for c in range(self.n_cars):
            i = self.pending[c]
            if i < 0:
                continue
            e = self.entry_base[c] + i
            if not self.no_stop[e]:
                continue
            x, arrive = self.car_clock[c], self.at[e]
            for m in range(self.lane_start[e], self.lane_start[e + 1]):
                h = self.head_in_the_way(chans, m)
                if h >= 0 and self.pending[h] >= 0:
                    out.append((x, arrive, self.car_clock[h], self.exit_at[self.lane_ch[m] * self.n_cars + h]))
            for m in range(self.ahead_start[e], self.ahead_start[e + 1]):
                k = self.ahead_k[m]
                if k >= 0 and self.closed[k]:
                    for b in range(self.blocking_start[k], self.blocking_end[k]):
                        h = self.pair_car[b]
                        out.append((x, arrive, self.car_clock[h], self.at[self.entry_base[h] + self.pair_free[b]]))
            for m in range(self.passed_start[e], self.passed_start[e + 1]):
                if index(locs, self.passed_proc[m]) == self.passed_loc[m]:
                    out.append((x, arrive, self.passed_y[m], self.g.gap))
        return tuple(out)
