# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True, initializedcheck=False
"""The local search's estimates and neighbours compiled (:mod:`swa.improve`, "Estimates first").

:class:`Walk` computes what :class:`swa.improve.Improver` computes on lists of actions, on arrays of
their *codes* (:class:`swa.improve.Links`: per code, the things it touches, the lower bounds of its
guards, its resets and the moves of its processes, in ``int64``): :meth:`Walk.estimate` is
:meth:`~swa.improve.Improver.estimate` (a :class:`CRun` instead of a :class:`~swa.improve.Run`),
:meth:`Walk.makespan` its time, :meth:`Walk.moves` :meth:`~swa.improve.Improver.moves` (the same
neighbours in the same order, their keys naming actions by their codes), so the tabu search takes
the same steps on both (tests/test_improve.py compares them on random job shops and networks).

**No overflow.** :meth:`Walk.bounded` tells whether the transitions of an order have lower bounds
and reset values whose absolute values sum below ``2**62``; the improver uses the walk only then.
Every firing time and clock origin of any order of them lies within that sum (by induction along
the order: a firing time is 0, a predecessor's firing time or an origin plus a lower bound; an
origin is a firing time minus a reset value), so no sum here leaves ``int64``.
"""

from cpython.array cimport array, clone
from libc.stdlib cimport free, malloc, qsort

cdef array WORDS = array("q")
cdef long long LIMIT = 1LL << 62


cdef struct Fired:
    long long time
    long long index


cdef int earlier(const void *a, const void *b) noexcept nogil:
    """The firing order of :meth:`swa.improve.Improver.estimate`: by time, then position."""
    cdef const Fired *x = <const Fired *>a
    cdef const Fired *y = <const Fired *>b
    if x.time != y.time:
        return -1 if x.time < y.time else 1
    return -1 if x.index < y.index else (1 if x.index > y.index else 0)


cdef inline bint add_sizes(long long *values, Py_ssize_t lo, Py_ssize_t hi, long long *total):
    """Adds the absolute values of ``values[lo:hi]`` to ``total``; False once it reaches ``2**62``."""
    cdef Py_ssize_t m
    cdef long long v
    for m in range(lo, hi):
        v = values[m]
        if v >= LIMIT or v <= -LIMIT:
            return False
        total[0] += v if v > 0 else -v
        if total[0] >= LIMIT:
            return False
    return True


cdef inline array words(Py_ssize_t n):
    """A new ``array('q')`` of ``n`` uninitialised words."""
    return clone(WORDS, n, False)


cdef class CRun:
    """An estimated run (:class:`swa.improve.Run` with no states, ends nor path): its transitions'
    codes in firing order, their firing times, each one's predecessors ``(index, thing)`` as
    ``preds[offsets[i]:offsets[i + 1]]`` and ``things[...]``, and its time."""

    cdef Walk walk
    cdef readonly array codes, firing, offsets, preds, things
    cdef readonly object time
    cdef readonly object path

    @property
    def actions(self) -> list:
        """The transitions, as actions."""
        cdef list of = self.walk.actions
        return [of[k] for k in self.codes]

    @property
    def times(self) -> list:
        """The firing times, as a list."""
        return list(self.firing)


cdef class Walk:
    """The estimates and neighbours of the tabu search (module docstring) for a network with
    ``processes`` processes, ``things`` things (processes, channels and clocks: the size of the
    improver's dependence relation) and ``clocks`` clocks; ``cyclic[p]``: whether process ``p``'s
    edges form a cycle; ``actions``: the action of each code (the improver's list, which grows)."""

    cdef list tables
    cdef long long *t_off
    cdef long long *t_of
    cdef long long *l_off
    cdef long long *l_x
    cdef long long *l_c
    cdef long long *r_off
    cdef long long *r_x
    cdef long long *r_v
    cdef long long *m_off
    cdef long long *m_p
    cdef long long *m_src
    cdef long long *m_tgt
    cdef Py_ssize_t loaded, processes, nthings, clocks
    cdef bytes cyclic
    cdef readonly list actions

    def __init__(self, Py_ssize_t processes, Py_ssize_t things, Py_ssize_t clocks, cyclic, list actions) -> None:
        self.processes, self.nthings, self.clocks = processes, things, clocks
        self.cyclic = bytes(bool(c) for c in cyclic)
        self.actions = actions
        self.loaded = -1

    def load(self, tables) -> None:
        """Copies the improver's tables (:attr:`swa.improve.Links.tables`) when codes were added."""
        cdef array t
        if len(tables[0]) - 1 == self.loaded:
            return
        self.tables = [array("q", table) for table in tables]
        t = self.tables[0]; self.t_off = t.data.as_longlongs
        t = self.tables[1]; self.t_of = t.data.as_longlongs
        t = self.tables[2]; self.l_off = t.data.as_longlongs
        t = self.tables[3]; self.l_x = t.data.as_longlongs
        t = self.tables[4]; self.l_c = t.data.as_longlongs
        t = self.tables[5]; self.r_off = t.data.as_longlongs
        t = self.tables[6]; self.r_x = t.data.as_longlongs
        t = self.tables[7]; self.r_v = t.data.as_longlongs
        t = self.tables[8]; self.m_off = t.data.as_longlongs
        t = self.tables[9]; self.m_p = t.data.as_longlongs
        t = self.tables[10]; self.m_src = t.data.as_longlongs
        t = self.tables[11]; self.m_tgt = t.data.as_longlongs
        self.loaded = len(tables[0]) - 1

    def bounded(self, array order) -> bool:
        """Whether the absolute values of the lower bounds and reset values of ``order``'s
        transitions sum below ``2**62`` (module docstring)."""
        cdef long long total = 0
        cdef Py_ssize_t i, k
        for i in range(len(order)):
            k = order.data.as_longlongs[i]
            if not (add_sizes(self.l_c, self.l_off[k], self.l_off[k + 1], &total)
                    and add_sizes(self.r_v, self.r_off[k], self.r_off[k + 1], &total)):
                return False
        return True

    cdef inline long long cap_word(self, object cap):
        """``cap`` as a word: no firing time reaches one past ``2**62`` (module docstring)."""
        if cap >= LIMIT:
            return LIMIT
        if cap <= -LIMIT:
            return -LIMIT
        return <long long>cap

    def makespan(self, array order, object cap):
        """:meth:`swa.improve.Improver.makespan` of ``order`` (codes): the time of :meth:`estimate`'s
        run, or None when a firing time reaches ``cap``."""
        cdef long long *fire = <long long *>malloc((self.nthings + self.clocks + 1) * sizeof(long long))
        if fire == NULL:
            raise MemoryError()
        try:
            end = self.span(order.data.as_longlongs, len(order), cap is not None,
                            self.cap_word(cap) if cap is not None else 0, fire)
            return None if end < 0 else end
        finally:
            free(fire)

    cdef long long span(self, long long *codes, Py_ssize_t n, bint capped, long long limit, long long *fire) noexcept:
        """:meth:`makespan` of ``codes[:n]``, -1 for None; ``fire``: room for the things and clocks."""
        cdef Py_ssize_t i, k, m
        cdef long long t, u, end = 0
        cdef long long *origin = fire + self.nthings
        for k in range(self.nthings + self.clocks):
            fire[k] = 0
        for i in range(n):
            k = codes[i]
            t = 0
            for m in range(self.t_off[k], self.t_off[k + 1]):
                u = fire[self.t_of[m]]
                if u > t:
                    t = u
            for m in range(self.l_off[k], self.l_off[k + 1]):
                u = origin[self.l_x[m]] + self.l_c[m]
                if u > t:
                    t = u
            if capped and t >= limit:
                return -1
            for m in range(self.t_off[k], self.t_off[k + 1]):
                fire[self.t_of[m]] = t
            for m in range(self.r_off[k], self.r_off[k + 1]):
                origin[self.r_x[m]] = t - self.r_v[m]
            if t > end:
                end = t
        return end

    def estimate(self, array order, object cap):
        """:meth:`swa.improve.Improver.estimate` of ``order`` (codes): a :class:`CRun`, or None when a
        firing time reaches ``cap``."""
        cdef Py_ssize_t n = len(order), i, k, m, q, j, count = 0
        cdef long long t, u, end = 0, limit = 0
        cdef long long *codes = order.data.as_longlongs
        cdef bint capped = cap is not None
        cdef CRun run
        if capped:
            limit = self.cap_word(cap)
        for i in range(n):
            count += self.t_off[codes[i] + 1] - self.t_off[codes[i]]
        cdef long long *last = <long long *>malloc((self.nthings + self.clocks + 4 * n + 2 * count + 2) * sizeof(long long))
        cdef Fired *fired = <Fired *>malloc((n + 1) * sizeof(Fired))
        if last == NULL or fired == NULL:
            free(last)
            free(fired)
            raise MemoryError()
        cdef long long *origin = last + self.nthings
        cdef long long *times = origin + self.clocks
        cdef long long *offsets = times + n
        cdef long long *pj = offsets + n + 1
        cdef long long *pt = pj + count
        cdef long long *position = pt + count
        try:
            for k in range(self.nthings):
                last[k] = -1
            for k in range(self.clocks):
                origin[k] = 0
            q = 0
            for i in range(n):
                k = codes[i]
                t = 0
                offsets[i] = q
                for m in range(self.t_off[k], self.t_off[k + 1]):
                    j = last[self.t_of[m]]
                    if j >= 0:
                        pj[q], pt[q] = j, self.t_of[m]
                        q += 1
                        if times[j] > t:
                            t = times[j]
                    last[self.t_of[m]] = i
                for m in range(self.l_off[k], self.l_off[k + 1]):
                    u = origin[self.l_x[m]] + self.l_c[m]
                    if u > t:
                        t = u
                if capped and t >= limit:
                    return None
                times[i] = t
                for m in range(self.r_off[k], self.r_off[k + 1]):
                    origin[self.r_x[m]] = t - self.r_v[m]
                if t > end:
                    end = t
            offsets[n] = q
            for i in range(n):
                fired[i].time, fired[i].index = times[i], i
            qsort(fired, n, sizeof(Fired), earlier)
            for k in range(n):
                position[fired[k].index] = k
            run = CRun.__new__(CRun)
            run.walk, run.time, run.path = self, end, None
            run.codes, run.firing, run.offsets, run.preds, run.things = words(n), words(n), words(n + 1), words(q), words(q)
            q = 0
            for k in range(n):
                i = fired[k].index
                run.codes.data.as_longlongs[k] = codes[i]
                run.firing.data.as_longlongs[k] = times[i]
                run.offsets.data.as_longlongs[k] = q
                for m in range(offsets[i], offsets[i + 1]):
                    run.preds.data.as_longlongs[q] = position[pj[m]]
                    run.things.data.as_longlongs[q] = pt[m]
                    q += 1
            run.offsets.data.as_longlongs[n] = q
            return run
        finally:
            free(last)
            free(fired)

    def moves(self, CRun run) -> list:
        """:meth:`swa.improve.Improver.moves` of ``run``: ``(key, order)`` per neighbour, ``key`` =
        ``(process, codes of A's segment starts, codes of B's)``, ``order`` an array of codes."""
        return self.neighbours(run, False, None, 0)

    def step(self, CRun run, set arcs, object best):
        """The choice of a move of :meth:`swa.improve.Improver._step` from ``run``, with the tabu
        ``arcs`` (of codes) and the best run's time ``best``: the best neighbour by makespan that is
        not tabu or is better than ``best`` (the first of equal ones), as ``(key, order, count)``,
        with ``count`` the makespans computed (``key`` and ``order`` None when there is none)."""
        return self.neighbours(run, True, arcs, self.cap_word(best))

    cdef object neighbours(self, CRun run, bint choose, set arcs, long long best):
        """:meth:`moves` (``choose`` False) or :meth:`step` (True)."""
        cdef Py_ssize_t n = len(run.codes), npreds = len(run.preds), nmoves = 0, i
        if n == 0:
            return (None, None, 0) if choose else []
        cdef long long *codes = run.codes.data.as_longlongs
        cdef long long *times = run.firing.data.as_longlongs
        cdef long long *off = run.offsets.data.as_longlongs
        cdef long long *pj = run.preds.data.as_longlongs
        cdef long long *pt = run.things.data.as_longlongs
        cdef Py_ssize_t P = self.processes, T = self.nthings
        for i in range(n):
            nmoves += self.m_off[codes[i] + 1] - self.m_off[codes[i]]
        cdef long long *buf = <long long *>malloc((8 * n + 2 + npreds + 2 * P + nmoves + 3 * (2 * npreds + 1) + T)
                                                  * sizeof(long long))
        if buf == NULL:
            raise MemoryError()
        cdef long long *link_j = buf                 # the chain's links, from its end
        cdef long long *link_i = link_j + n
        cdef long long *link_off = link_i + n        # their things: link_th[link_off[l]:link_off[l + 1]]
        cdef long long *link_th = link_off + n + 1
        cdef long long *chain_off = link_th + npreds  # per process its positions, chain[chain_off[p]:chain_off[p + 1]]
        cdef long long *chain = chain_off + P + 1
        cdef long long *fill = chain + nmoves        # per process, its positions filled so far
        cdef long long *block = fill + P             # a block's links, forward
        cdef long long *in_a = block + n             # per position: the stamp of the last swap it is in A of
        cdef long long *in_b = in_a + n
        cdef long long *moved = in_b + n             # per position: the stamp of the last swap it moved in
        cdef long long *picked = moved + n           # the positions a swap moves, from the last
        cdef long long *tried = picked + n           # (a[0], b[0], len(b)) of each candidate so far
        cdef long long *needed = tried + 3 * (2 * npreds + 1)  # per thing: the stamp of the last swap that needs it
        cdef long long *scratch = NULL  # choose: a neighbour's order, the chosen one's, the makespan's room
        cdef long long *kept
        cdef long long *fire
        cdef long long time, chosen = -1, cap
        cdef Py_ssize_t count = 0
        cdef bint aspiring
        cdef long long *target
        cdef array order
        chosen_key = None
        if choose:
            scratch = <long long *>malloc((2 * n + self.nthings + self.clocks + 1) * sizeof(long long))
            if scratch == NULL:
                free(buf)
                raise MemoryError()
            kept, fire = scratch + n, scratch + 2 * n
        cdef Py_ssize_t links = 0, j, m, l, r, k, q, nb, ntried = 0, stamp = 0, s, seg
        cdef Py_ssize_t first, last, a0, a1, b0, b1, a_first, b_first, b_len, size
        cdef long long *mine
        cdef bint found
        cdef list out = [], bounds, before, after
        try:
            # the critical chain, from the end (Improver.critical)
            i = n - 1
            link_off[0] = q = 0
            while i >= 0 and off[i + 1] > off[i]:
                j = -1
                for m in range(off[i], off[i + 1]):
                    if times[pj[m]] == times[i] and pj[m] > j:
                        j = pj[m]
                if j < 0:
                    for m in range(off[i], off[i + 1]):
                        if pj[m] > j:
                            j = pj[m]
                for m in range(off[i], off[i + 1]):
                    if pj[m] == j:
                        link_th[q] = pt[m]
                        q += 1
                link_j[links], link_i[links] = j, i
                links += 1
                link_off[links] = q
                i = j
            # each process's positions (Improver.candidates' chains)
            for r in range(P + 1):
                chain_off[r] = 0
            for i in range(n):
                for m in range(self.m_off[codes[i]], self.m_off[codes[i] + 1]):
                    chain_off[self.m_p[m] + 1] += 1
            for r in range(P):
                chain_off[r + 1] += chain_off[r]
                fill[r] = chain_off[r]
            for i in range(n):
                for m in range(self.m_off[codes[i]], self.m_off[codes[i] + 1]):
                    r = self.m_p[m]
                    chain[fill[r]] = i
                    fill[r] += 1
            for i in range(n):
                in_a[i] = in_b[i] = moved[i] = 0
            for k in range(T):
                needed[k] = 0
            # the blocks (Improver.conflicts) of each cyclic process, each one's candidates in turn
            for r in range(P):
                if not self.cyclic[r]:
                    continue
                mine = chain + chain_off[r]
                nb = 0
                for l in range(links, -1, -1):  # forward, then the end: links[l - 1], found from the end
                    found = False
                    if l > 0:
                        for m in range(link_off[l - 1], link_off[l]):
                            if link_th[m] == r:
                                found = True
                    if found:
                        if times[link_j[l - 1]] == times[link_i[l - 1]]:
                            block[nb] = l - 1
                            nb += 1
                        continue
                    if nb == 0:
                        continue
                    # the block's segments (Improver.candidates): r's positions cut at its links
                    size = chain_off[r + 1] - chain_off[r]
                    first = self.closed(codes, mine, size, self.at(mine, size, link_j[block[0]]), r, True)
                    last = self.closed(codes, mine, size, self.at(mine, size, link_i[block[nb - 1]]), r, False)
                    if first >= 0 and last >= 0:
                        bounds = [first]
                        for m in range(nb):
                            bounds.append(self.at(mine, size, link_i[block[m]]))
                        bounds.append(last + 1)
                        seg = len(bounds) - 1
                        pairs = [(0, s, s, s + 1) for s in range(1, seg)] + [(s, s + 1, s + 1, seg) for s in range(seg - 1)]
                        for a0, a1, b0, b1 in pairs:
                            a_first, b_first = mine[<Py_ssize_t>bounds[a0]], mine[<Py_ssize_t>bounds[b0]]
                            b_len = <Py_ssize_t>bounds[b1] - <Py_ssize_t>bounds[b0]
                            found = False
                            for k in range(ntried):
                                if tried[3 * k] == a_first and tried[3 * k + 1] == b_first and tried[3 * k + 2] == b_len:
                                    found = True
                                    break
                            if found:
                                continue
                            tried[3 * ntried], tried[3 * ntried + 1], tried[3 * ntried + 2] = a_first, b_first, b_len
                            ntried += 1
                            stamp += 1
                            if choose:
                                target = scratch
                            else:
                                order = words(n)
                                target = order.data.as_longlongs
                            if not self.swap(codes, n, mine, bounds[a0], bounds[a1], bounds[b0], bounds[b1], r, stamp,
                                             in_a, in_b, moved, picked, needed, target):
                                continue
                            before, after = [], []
                            for s in range(a0, a1):
                                before.append(codes[mine[<Py_ssize_t>bounds[s]]])
                            for s in range(b0, b1):
                                after.append(codes[mine[<Py_ssize_t>bounds[s]]])
                            if not choose:
                                out.append(((r, tuple(before), tuple(after)), order))
                                continue
                            # Improver._step's choice: tabu moves only below the best run's time
                            aspiring = False
                            if arcs:
                                for x in before:
                                    for y in after:
                                        if (r, y, x) in arcs:
                                            aspiring = True
                            cap = best if aspiring else chosen
                            count += 1
                            time = self.span(scratch, n, aspiring or chosen >= 0, cap, fire)
                            if time < 0 or (aspiring and time >= best):
                                continue
                            if chosen < 0 or time < chosen:
                                chosen, chosen_key = time, (r, tuple(before), tuple(after))
                                for k in range(n):
                                    kept[k] = scratch[k]
                    nb = 0
            if not choose:
                return out
            if chosen_key is None:
                return None, None, count
            order = words(n)
            for k in range(n):
                order.data.as_longlongs[k] = kept[k]
            return chosen_key, order, count
        finally:
            free(buf)
            free(scratch)

    cdef Py_ssize_t at(self, long long *chain, Py_ssize_t size, long long position) noexcept:
        """The index of ``position`` in a process's positions ``chain[:size]`` (ascending; it is there)."""
        cdef Py_ssize_t a = 0, b = size - 1, c
        while a < b:
            c = (a + b) // 2
            if chain[c] < position:
                a = c + 1
            else:
                b = c
        return a

    cdef inline Py_ssize_t move_of(self, long long code, Py_ssize_t r) noexcept:
        """The row of ``code``'s move of process ``r`` in the moves table."""
        cdef Py_ssize_t m
        for m in range(self.m_off[code], self.m_off[code + 1]):
            if self.m_p[m] == r:
                return m
        return -1

    cdef Py_ssize_t closed(self, long long *codes, long long *chain, Py_ssize_t size, Py_ssize_t k, Py_ssize_t r, bint back) noexcept:
        """:meth:`swa.improve.Improver._closed` (-1 for None)."""
        cdef long long home
        if back:
            home = self.m_tgt[self.move_of(codes[chain[k]], r)]
            while self.m_src[self.move_of(codes[chain[k]], r)] != home:
                k -= 1
                if k < 0:
                    return -1
            return k
        home = self.m_src[self.move_of(codes[chain[k]], r)]
        while self.m_tgt[self.move_of(codes[chain[k]], r)] != home:
            k += 1
            if k == size:
                return -1
        return k

    cdef bint swap(self, long long *codes, Py_ssize_t n, long long *chain, Py_ssize_t a0, Py_ssize_t a1,
                   Py_ssize_t b0, Py_ssize_t b1, Py_ssize_t r, long long stamp, long long *in_a,
                   long long *in_b, long long *moved, long long *picked, long long *needed, long long *o) noexcept:
        """:func:`swa.improve.swap` of the segments ``chain[a0:a1]`` and ``chain[b0:b1]`` of process ``r``
        (positions) into ``o``; False for None."""
        cdef Py_ssize_t start = chain[a0], end = chain[b0], k, m, count = 0, w
        cdef long long code
        cdef bint hit
        for k in range(a0, a1):
            in_a[chain[k]] = stamp
        for k in range(b0, b1):
            in_b[chain[k]] = stamp
            if chain[k] > end:
                end = chain[k]
        for k in range(end, start - 1, -1):
            code = codes[k]
            if in_b[k] == stamp:
                for m in range(self.t_off[code], self.t_off[code + 1]):
                    needed[self.t_of[m]] = stamp
                moved[k] = stamp
                picked[count] = k
                count += 1
            elif in_a[k] == stamp:
                for m in range(self.t_off[code], self.t_off[code + 1]):
                    if needed[self.t_of[m]] == stamp and self.t_of[m] != r:
                        return False
            else:
                hit = False
                for m in range(self.t_off[code], self.t_off[code + 1]):
                    if needed[self.t_of[m]] == stamp:
                        hit = True
                        break
                if hit:
                    for m in range(self.t_off[code], self.t_off[code + 1]):
                        needed[self.t_of[m]] = stamp
                    moved[k] = stamp
                    picked[count] = k
                    count += 1
        for k in range(start):
            o[k] = codes[k]
        w = start
        for m in range(count - 1, -1, -1):
            o[w] = codes[picked[m]]
            w += 1
        for k in range(start, n):
            if moved[k] != stamp:
                o[w] = codes[k]
                w += 1
        return True
