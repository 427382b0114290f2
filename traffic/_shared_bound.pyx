# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True, initializedcheck=False
"""The many-car bound of :mod:`traffic.shared_bound`, compiled: :meth:`traffic.shared_bound.SharedBound.value`
on C arrays, the same values (``tests/test_shared_bound.py`` compares them on every state of searches).

:class:`Values` keeps, per (locations, channels), the structure of the state as one flat array of 64-bit
integers (:func:`encode`: the cars' closed passages, the one-machine resources and the chains of
stretches with their jobs; :class:`Encoder` builds the same bytes from the locations and channels) and computes the bound from it and the state's clocks in the
same steps as the Python reference: each car's lateness, each job's head, processing and tail, the
one-machine values (:func:`traffic.shared_bound.one_machine`) and the two-way values
(:func:`traffic.shared_bound.two_ways`). The encoder refuses (OverflowError) integers whose sums could
leave 64 bits; the Python reference runs then.
"""

from cpython.bytes cimport PyBytes_FromStringAndSize
from libc.stdlib cimport calloc, free, malloc

DEF MAX_JOBS = 64
DEF CLAMP = 2**60
DEF MAX_FRONTIER = 8
DEF RECORD = 10
DEF GROWN = (MAX_FRONTIER + 1) * (MAX_JOBS + 1)


cdef struct Key:
    long long clock
    long long a
    Py_ssize_t index


DEF SMALL_CLOCKS = 1024


cdef int sort_keys(Key *keys, Key *spare, Py_ssize_t n) except -1:
    """``keys`` by clock, then position, then index (the order they were made), in place: a counting sort
    by clock, which keeps the records of one clock in index order, then a stable insertion sort by
    position within each clock (a car has few records). ``spare``: room for ``n``."""
    cdef Py_ssize_t small[SMALL_CLOCKS + 1]
    cdef Py_ssize_t *starts = small
    cdef Py_ssize_t i, j, c, top = -1
    cdef Key key
    for i in range(n):
        if keys[i].clock > top:
            top = keys[i].clock
    if top >= SMALL_CLOCKS:
        starts = <Py_ssize_t *>malloc((top + 2) * sizeof(Py_ssize_t))
        if starts == NULL:
            raise MemoryError()
    for c in range(top + 2):
        starts[c] = 0
    for i in range(n):
        starts[keys[i].clock + 1] += 1
    for c in range(top + 1):
        starts[c + 1] += starts[c]
    for i in range(n):
        spare[starts[keys[i].clock]] = keys[i]
        starts[keys[i].clock] += 1
    if starts != small:
        free(starts)
    for i in range(n):
        key = spare[i]
        j = i
        while j > 0 and keys[j - 1].clock == key.clock and keys[j - 1].a > key.a:
            keys[j] = keys[j - 1]
            j -= 1
        keys[j] = key
    return 0


cdef inline long long clock(tuple vals, long long i):
    """A clock's value; one capped above every constant stays above them (clamped below 2**60)."""
    v = vals[i]
    return CLAMP if v > CLAMP else <long long>v


cdef long long one_machine(long long *r, long long *p, long long *q, Py_ssize_t n, long long machines) noexcept:
    """:func:`traffic.shared_bound.one_machine` of the jobs ``(r[i], p[i], q[i])``, ``n >= 1``."""
    cdef Py_ssize_t order[MAX_JOBS]
    cdef Py_ssize_t by_tail[MAX_JOBS]
    cdef Py_ssize_t i, j, k, m = 0
    cdef long long best = -CLAMP, total, h, value
    for i in range(n):  # by head, largest first
        j = i
        while j > 0 and r[order[j - 1]] < r[i]:
            order[j] = order[j - 1]
            j -= 1
        order[j] = i
    for k in range(n):
        i = order[k]
        j = m  # the set {r >= h} so far, by tail, largest first
        while j > 0 and q[by_tail[j - 1]] < q[i]:
            by_tail[j] = by_tail[j - 1]
            j -= 1
        by_tail[j] = i
        m += 1
        h = r[i]
        if k + 1 < n and r[order[k + 1]] == h:
            continue
        total = 0
        for j in range(m):
            total += p[by_tail[j]]
            value = h + total // machines + q[by_tail[j]]
            if value > best:
                best = value
    return best


cdef long long two_ways(long long *r, long long *p, long long *q, long long *inside, Py_ssize_t n0, Py_ssize_t n1,
                        long long inf) noexcept:
    """:func:`traffic.shared_bound.two_ways`: jobs ``0..n0-1`` one way, ``n0..n0+n1-1`` the other."""
    cdef Py_ssize_t starts[3]
    cdef bint in_way[2]
    cdef Py_ssize_t first, i, lo, hi, olo, ohi
    cdef long long best = -1, end, value, gone, same, other, v, rr
    starts[0] = 0
    starts[1] = n0
    starts[2] = n0 + n1
    for first in range(2):
        in_way[first] = False
        for i in range(starts[first], starts[first + 1]):
            if inside[i]:
                in_way[first] = True
    for first in range(2):
        if in_way[1 - first]:
            continue
        lo, hi = starts[first], starts[first + 1]
        olo, ohi = starts[1 - first], starts[2 - first]
        end = CLAMP
        for i in range(lo, hi):
            if (inside[i] or not in_way[first]) and r[i] + p[i] < end:
                end = r[i] + p[i]
        value = -CLAMP
        gone = -CLAMP
        for i in range(olo, ohi):
            rr = r[i] if r[i] > end else end
            if rr + p[i] + q[i] > value:
                value = rr + p[i] + q[i]
            if rr + p[i] > gone:
                gone = rr + p[i]
        if hi - lo >= 2:
            same = CLAMP
            for i in range(lo, hi):
                v = (r[i] if r[i] > gone else gone) + p[i] + q[i]
                if v < same:
                    same = v
            if value > same:
                same = value
        else:
            same = inf
        gone = -CLAMP
        for i in range(lo, hi):
            if r[i] + p[i] > gone:
                gone = r[i] + p[i]
        other = CLAMP
        for i in range(olo, ohi):
            rr = r[i] if r[i] > end else end
            v = (rr if rr > gone else gone) + p[i] + q[i]
            if v < other:
                other = v
        if value > other:
            other = value
        v = same if same < other else other
        if best < 0 or v < best:
            best = v
    return 0 if best < 0 else best


cdef void write_job(long long *out, tuple job, long long *first) except *:
    """``(clock, a, b, tail, its car's first and last lateness slot, whether its car holds it now)`` of
    a job ``(clock, a, b, tail, inside, ...)``."""
    cdef Py_ssize_t x = job[0]
    out[0] = x
    out[1] = job[1]
    out[2] = job[2]
    out[3] = job[3]
    out[4] = first[2 * x]
    out[5] = first[2 * x + 1]
    out[6] = 1 if job[4] else 0


def encode(tuple structure, Py_ssize_t n_clocks):
    """The structure of a state (:meth:`traffic.shared_bound.SharedBound.structure`) as the flat array of
    64-bit integers that :class:`Values` reads: the number of lateness slots and of jobs, e, then per car
    (clock, conditions, per condition (a, terms, (clock, constant) per term)), per one-machine resource
    (machines, floor, clock, jobs, per job (clock, a, b, tail, its car's first and last slot, whether its
    car holds the resource now)), per chain of stretches and per direction (jobs, per job the same and
    the point controllers it passes entering and leaving it, or -1)."""
    cdef tuple late_of = structure[1], resources = structure[2], corridors = structure[3]
    cdef Py_ssize_t size = 6, n_slots = 0, n_jobs = 0, at = 0, x
    cdef long long *out
    cdef long long *first = <long long *>malloc(2 * (n_clocks + 1) * sizeof(long long))
    if first == NULL:
        raise MemoryError()
    for x in range(2 * (n_clocks + 1)):
        first[x] = 0
    for x, conditions in late_of:
        size += 2
        for a, terms in conditions:
            size += 2 + 2 * len(terms)
    for resource in resources:
        size += 4 + 7 * len(resource[3])
        n_jobs += len(resource[3])
    for ways in corridors:
        for jobs in ways:
            size += 1 + 9 * len(jobs)
            n_jobs += len(jobs)
    out = <long long *>malloc(size * sizeof(long long))
    if out == NULL:
        free(first)
        raise MemoryError()
    try:
        out[1] = n_jobs
        out[2] = structure[0]
        out[3] = len(late_of)
        at = 4
        for x, conditions in late_of:
            first[2 * x] = n_slots
            first[2 * x + 1] = n_slots + len(conditions)
            n_slots += len(conditions)
            out[at] = x
            out[at + 1] = len(conditions)
            at += 2
            for a, terms in conditions:
                out[at] = a
                out[at + 1] = len(terms)
                at += 2
                for clock, c in terms:
                    out[at] = clock
                    out[at + 1] = c
                    at += 2
        out[0] = n_slots
        out[at] = len(resources)
        at += 1
        for machines, floor, clock, jobs in resources:
            out[at] = machines
            out[at + 1] = floor
            out[at + 2] = clock
            out[at + 3] = len(jobs)
            at += 4
            for job in jobs:
                write_job(out + at, <tuple>job, first)
                at += 7
        out[at] = len(corridors)
        at += 1
        for ways in corridors:
            for jobs in ways:
                out[at] = len(jobs)
                at += 1
                for job in jobs:
                    write_job(out + at, <tuple>job, first)
                    out[at + 7] = job[5]
                    out[at + 8] = job[6]
                    at += 9
        return PyBytes_FromStringAndSize(<char *>out, at * sizeof(long long))
    finally:
        free(out)
        free(first)


cdef class Values:
    """The bound of a :class:`traffic.shared_bound.SharedBound`, with its cache of encoded structures."""

    cdef object structure
    cdef dict cache
    cdef Py_ssize_t cache_size, cache_bytes, held_bytes
    cdef long long inf

    def __cinit__(self, structure, Py_ssize_t cache_size, Py_ssize_t cache_bytes, long long inf):
        self.structure = structure
        self.cache = {}
        self.cache_size = cache_size
        self.cache_bytes = cache_bytes
        self.held_bytes = 0
        self.inf = inf

    def __call__(self, tuple state):
        """The bound of ``state`` (``(locations, clocks, channels)``)."""
        cdef tuple locs = <tuple>state[0], vals = <tuple>state[1], chans = <tuple>state[2]
        key = (locs, chans)
        found = self.cache.get(key)
        if found is None:
            found = self.structure(locs, chans)
            if len(self.cache) >= self.cache_size or self.held_bytes >= self.cache_bytes:
                self.cache.clear()
                self.held_bytes = 0
            self.cache[key] = found
            self.held_bytes += len(<bytes>found)
        return self.value(<bytes>found, vals)

    cdef long long value(self, bytes encoded, tuple vals) except -1:
        cdef const long long *d = <const long long *><const char *>encoded
        cdef Py_ssize_t n_slots = d[0], n_all = d[1], at = 4, slot = 0, n, i, c, t, s, w, n0, n1, base = 0
        cdef long long gap = d[2]
        cdef Py_ssize_t n_rec = 0, lo, hi
        cdef long long *late = <long long *>malloc((2 * n_slots + (6 + RECORD) * n_all + 2 * GROWN + 1)
                                                   * sizeof(long long) + 2 * n_all * sizeof(Key))
        cdef long long *late_at = late + n_slots
        cdef long long *r = late_at + n_slots
        cdef long long *p = r + n_all
        cdef long long *q = p + n_all
        cdef long long *rec = q + n_all
        cdef long long *pin = rec + RECORD * n_all
        cdef long long *pout = pin + n_all
        cdef long long *held = pout + n_all
        cdef long long *grown = held + n_all
        cdef Key *keys = <Key *>(grown + 2 * GROWN + 1)
        cdef long long v, worst, a, best = 0, value, machines, floor, fclock
        cdef Py_ssize_t jobs
        if late == NULL:
            raise MemoryError()
        try:
            n = d[3]
            for i in range(n):  # per car: its lateness from each closed passage on
                v = clock(vals, d[at])
                c = d[at + 1]
                at += 2
                worst = 0
                for t in range(c):
                    a = d[at]
                    w = d[at + 1]
                    at += 2
                    for s in range(w):
                        value = d[at + 2 * s + 1] - clock(vals, d[at + 2 * s]) - (a - v)
                        if value > worst:
                            worst = value
                    at += 2 * w
                    late[slot] = worst
                    late_at[slot] = a
                    slot += 1
            n = d[at]
            at += 1
            for i in range(n):  # the one-machine resources
                machines = d[at]
                floor = d[at + 1]
                fclock = d[at + 2]
                jobs = d[at + 3]
                at += 4
                for t in range(base, base + jobs):
                    read_job(d + at, vals, late, late_at, r, p, q, t)
                    pin[t] = -1
                    pout[t] = -1
                    held[t] = d[at + 6]
                    if floor and floor - clock(vals, fclock) > r[t]:
                        r[t] = floor - clock(vals, fclock)
                    if machines == 1 and jobs >= 2:
                        n_rec = meet(rec, n_rec, d + at, vals, r, p, q, t, base, jobs, t, -1, -1)
                    at += 7
                value = one_machine(r + base, p + base, q + base, jobs, machines)
                if value > best:
                    best = value
                base += jobs
            n = d[at]
            at += 1
            for i in range(n):  # the chains of two-way stretches
                n0 = d[at]
                at += 1
                for t in range(base, base + n0):
                    read_corridor_job(d + at, vals, late, late_at, r, p, q, pin, pout, held, t)
                    at += 9
                n1 = d[at]
                at += 1
                for t in range(base + n0, base + n0 + n1):
                    read_corridor_job(d + at, vals, late, late_at, r, p, q, pin, pout, held, t)
                    at += 9
                value = two_ways(r + base, p + base, q + base, held + base, n0, n1, self.inf)
                if value > best:
                    best = value
                at -= 9 * n1 + 1 + 9 * n0  # back to the jobs: each meets the other way's
                for t in range(base, base + n0):
                    n_rec = meet(rec, n_rec, d + at, vals, r, p, q, t, base + n0, n1, -1, pin[t], pout[t])
                    at += 9
                at += 1
                for t in range(base + n0, base + n0 + n1):
                    n_rec = meet(rec, n_rec, d + at, vals, r, p, q, t, base, n0, -1, pin[t], pout[t])
                    at += 9
                base += n0 + n1
            for i in range(n_rec):
                keys[i].clock = rec[RECORD * i]
                keys[i].a = rec[RECORD * i + 1]
                keys[i].index = i
            sort_keys(keys, keys + n_all, n_rec)
            lo = 0
            while lo < n_rec:  # per car, its chain
                hi = lo
                while hi < n_rec and keys[hi].clock == keys[lo].clock:
                    hi += 1
                value = chain(rec, keys, lo, hi, clock(vals, keys[lo].clock), r, p, q, pin, pout, held, gap, grown)
                if value > best:
                    best = value
                lo = hi
            return best
        finally:
            free(late)


cdef Py_ssize_t meet(long long *rec, Py_ssize_t n_rec, const long long *job, tuple vals, long long *r, long long *p,
                     long long *q, Py_ssize_t t, Py_ssize_t others, Py_ssize_t n_others, Py_ssize_t skip,
                     long long enters, long long leaves):
    """A record of job ``t`` (``job``: its encoded row) for its car's chain, if it has not started and meets
    someone: (clock, a, head, processing, the car's total, the others' first job, how many, the one left
    out or -1, the point controllers it passes entering and leaving or -1); the number of records."""
    cdef long long *out = rec + RECORD * n_rec
    if job[1] < clock(vals, job[0]) or n_others - (skip >= 0) < 1:
        return n_rec
    out[0] = job[0]
    out[1] = job[1]
    out[2] = r[t]
    out[3] = p[t]
    out[4] = job[2] + job[3]
    out[5] = others
    out[6] = n_others
    out[7] = skip
    out[8] = enters
    out[9] = leaves
    return n_rec + 1


cdef Py_ssize_t keep(long long *pareto, Py_ssize_t n, long long late, long long cost) noexcept:
    """``(late, cost)`` into ``pareto`` (by lateness, the costs strictly falling: the pairs no other pair
    is below in both), ``n`` pairs; their number after."""
    cdef Py_ssize_t i = 0, j, k
    while i < n and pareto[2 * i] <= late:
        if pareto[2 * i + 1] <= cost:
            return n  # one as early and as cheap already
        i += 1
    j = i
    while j < n and pareto[2 * j + 1] >= cost:
        j += 1  # later and no cheaper: gone
    if j == i:
        for k in range(n, i, -1):
            pareto[2 * k] = pareto[2 * k - 2]
            pareto[2 * k + 1] = pareto[2 * k - 1]
        n += 1
    else:
        for k in range(j, n):
            pareto[2 * (k - j + i + 1)] = pareto[2 * k]
            pareto[2 * (k - j + i + 1) + 1] = pareto[2 * k + 1]
        n -= j - i - 1
    pareto[2 * i] = late
    pareto[2 * i + 1] = cost
    return n


cdef long long chain(long long *rec, Key *keys, Py_ssize_t lo, Py_ssize_t hi, long long v, long long *r,
                     long long *p, long long *q, long long *pin, long long *pout, long long *held, long long gap,
                     long long *grown) noexcept:
    """:func:`traffic.shared_bound.chain` of the records ``keys[lo..hi-1]`` of one car (clock value ``v``): the others
    at each by their end (``r + p``, and e where they leave where the car enters), latest first, with the
    most that one of them ending after a time adds after the car's job (``later + p + q``)."""
    cdef long long frontier[2 * (MAX_FRONTIER + 1)]
    cdef long long ends[MAX_JOBS]
    cdef Py_ssize_t ties[MAX_JOBS]
    cdef long long most[MAX_JOBS + 1]
    cdef Py_ssize_t nf = 1, ng, f, i, j, k, n, cnt
    cdef long long a, head, pc, start, t, first, total = rec[RECORD * keys[lo].index + 4], value, best, e, w
    cdef const long long *x
    frontier[0] = 0
    frontier[1] = 0
    for i in range(lo, hi):
        x = rec + RECORD * keys[i].index
        a = x[1]
        head = x[2]
        pc = x[3]
        n = 0
        first = head  # one that holds it now goes first
        most[0] = 0
        for j in range(x[5], x[5] + x[6]):
            if j == x[7]:
                continue
            e = r[j] + p[j] + (gap if x[8] >= 0 and pout[j] == x[8] else 0)
            w = (gap if x[9] >= 0 and pin[j] == x[9] else 0) + p[j] + q[j]
            if held[j] and e > first:
                first = e
            k = n
            while k > 0 and ends[k - 1] < e:
                ends[k] = ends[k - 1]
                most[k] = most[k - 1]
                k -= 1
            ends[k] = e
            most[k] = w
            n += 1
        for k in range(n):  # most[k]: the largest w among the k + 1 latest ends; ties[k]: how many end later
            if k > 0 and most[k - 1] > most[k]:
                most[k] = most[k - 1]
            ties[k] = ties[k - 1] if k > 0 and ends[k - 1] == ends[k] else k
        ng = 0
        for f in range(nf):
            start = a - v + frontier[2 * f]
            if first > start:
                start = first
            cnt = 0
            while cnt < n and ends[cnt] > start:
                cnt += 1
            for k in range(-1, cnt):  # the start itself, then each later end
                t = start if k < 0 else ends[k]
                j = cnt if k < 0 else ties[k]  # how many end after t
                value = t + pc + most[j - 1] if j > 0 else 0
                ng = keep(grown, ng, t - (a - v), value if value > frontier[2 * f + 1] else frontier[2 * f + 1])
        nf = ng if ng <= MAX_FRONTIER else 1
        if ng > MAX_FRONTIER:  # one pair below them all
            frontier[0] = grown[0]
            frontier[1] = grown[2 * ng - 1]
        else:
            for j in range(2 * ng):
                frontier[j] = grown[j]
    best = CLAMP
    for f in range(nf):
        value = total - v + frontier[2 * f]
        if frontier[2 * f + 1] > value:
            value = frontier[2 * f + 1]
        if value < best:
            best = value
    return best


cdef inline void read_corridor_job(const long long *job, tuple vals, long long *late, long long *late_at,
                                   long long *r, long long *p, long long *q, long long *pin, long long *pout,
                                   long long *held, Py_ssize_t t):
    """Job ``t`` of a chain of stretches (:func:`read_job`), whether its car is in it, its points."""
    read_job(job, vals, late, late_at, r, p, q, t)
    held[t] = job[6]
    pin[t] = job[7]
    pout[t] = job[8]


cdef inline void read_job(const long long *job, tuple vals, long long *late, long long *late_at,
                          long long *r, long long *p, long long *q, Py_ssize_t t):
    """Job ``t`` from ``(clock, a, b, tail, first slot, last slot)``: head (delayed by its car's lateness
    at ``a``), processing and tail."""
    cdef long long v = clock(vals, job[0]), a = job[1], delay = 0
    cdef Py_ssize_t s
    for s in range(job[4], job[5]):
        if late_at[s] > a:
            break
        delay = late[s]
    r[t] = (a - v if a > v else 0) + delay
    p[t] = job[2] - (a if a > v else v)
    q[t] = job[3]


cdef long long *table(list rows, Py_ssize_t width) except NULL:
    """``rows`` (tuples of ``width`` ints) as one C array, row after row (at least one element)."""
    cdef long long *out = <long long *>malloc((len(rows) * width + 1) * sizeof(long long))
    cdef Py_ssize_t i, j
    if out == NULL:
        raise MemoryError()
    for i in range(len(rows)):
        for j in range(width):
            out[i * width + j] = rows[i][j]
    return out


cdef class Encoder:
    """:meth:`traffic.shared_bound.SharedBound.structure` followed by :func:`encode`, compiled: the same
    bytes from a state's locations and channels (``tests/test_shared_bound.py`` compares them on every
    state of searches), read off C copies of the tables of :meth:`SharedBound._tables`."""

    cdef Py_ssize_t n_cars, n_lanes, n_users, n_points, n_passes, n_corridors, n_waits, n_clocks, size
    cdef long long gap
    cdef long long *cars        # per car: process, offset of its progress per location
    cdef long long *progress    # per car and location: 2 * (the first passage not made) + half made
    cdef long long *made        # per process: its car's progress in the state being encoded
    cdef long long *lanes       # per lane: channel, capacity, first user, users
    cdef long long *users       # per user: process, symbol, limit, clock, a, b, tail
    cdef long long *points      # per point: process, blocked location, clock, first pass, passes
    cdef long long *passes      # per pass: process, limit, clock, a, b, tail
    cdef long long *ways        # per corridor and direction: first job, jobs
    cdef long long *jobs        # per corridor job: process, inside from, limit, clock, a, b, tail, in, out
    cdef long long *waits       # per wait (by clock, position, terms): process, limit, clock, a, controller,
                                # first closed location, closed locations, first term, terms
    cdef long long *closed      # the closed locations of the waits
    cdef long long *terms       # the terms of the waits: clock, constant
    cdef long long *first       # per clock: its first and last lateness slot (reset after each state)
    cdef long long *out

    def __cinit__(self, tuple tables, list progress, long long gap, Py_ssize_t n_clocks, Py_ssize_t n_procs):
        lanes, points, ways_of, waits = tables
        cdef list rows = [], offsets = [], user_rows = [], lane_rows = [], pass_rows = [], point_rows = []
        cdef list way_rows = [], job_rows = [], wait_rows = [], closed_rows = [], term_rows = []
        self.gap, self.n_clocks = gap, n_clocks
        for p, where in progress:
            offsets.append((p, len(rows)))
            rows.extend((v,) for v in where)
        self.n_cars = len(offsets)
        for channel, capacity, mine in lanes:
            lane_rows.append((channel, capacity, len(user_rows), len(mine)))
            user_rows.extend((p, symbol, limit, *inside[:4]) for p, symbol, limit, inside, _ in mine)
        for proc, blocked, y, mine in points:
            point_rows.append((proc, blocked, y, len(pass_rows), len(mine)))
            pass_rows.extend((p, limit, *job[:4]) for p, limit, job in mine)
        for both in ways_of:
            for way in both:
                way_rows.append((len(job_rows), len(way)))
                job_rows.extend((p, inside, limit, *job) for p, inside, limit, job in way)
        for p, limit, x, a, proc, shut, mine in sorted(waits, key=lambda w: (w[2], w[3], w[6])):
            wait_rows.append((p, limit, x, a, proc, len(closed_rows), len(shut), len(term_rows), len(mine)))
            closed_rows.extend((k,) for k in sorted(shut))
            term_rows.extend(mine)
        self.n_lanes, self.n_users, self.n_points, self.n_passes = len(lane_rows), len(user_rows), len(point_rows), \
            len(pass_rows)
        self.n_corridors, self.n_waits = len(ways_of), len(wait_rows)
        self.cars = table(offsets, 2)
        self.progress = table(rows, 1)
        self.lanes, self.users = table(lane_rows, 4), table(user_rows, 7)
        self.points, self.passes = table(point_rows, 5), table(pass_rows, 6)
        self.ways, self.jobs = table(way_rows, 2), table(job_rows, 9)
        self.waits, self.closed, self.terms = table(wait_rows, 9), table(closed_rows, 1), table(term_rows, 2)
        self.made = <long long *>calloc(n_procs + 1, sizeof(long long))
        self.first = <long long *>calloc(2 * (n_clocks + 1), sizeof(long long))
        self.size = 6 + 2 * self.n_waits + 2 * len(wait_rows) + 2 * len(term_rows) + 4 * self.n_lanes \
            + 7 * self.n_users + 4 * self.n_points + 7 * self.n_passes + 2 * self.n_corridors + 9 * len(job_rows)
        self.out = <long long *>malloc(self.size * sizeof(long long))
        if self.made == NULL or self.first == NULL or self.out == NULL:
            raise MemoryError()

    def __dealloc__(self):
        free(self.cars)
        free(self.progress)
        free(self.made)
        free(self.lanes)
        free(self.users)
        free(self.points)
        free(self.passes)
        free(self.ways)
        free(self.jobs)
        free(self.waits)
        free(self.closed)
        free(self.terms)
        free(self.first)
        free(self.out)

    def __call__(self, tuple locs, tuple chans):
        """The encoded structure of a state with these locations and channels."""
        cdef long long *out = self.out
        cdef long long *w
        cdef long long *row
        cdef Py_ssize_t i, j, k, at = 4, mark, count, n_slots = 0, n_jobs = 0, groups = 0, resources, corridors
        cdef Py_ssize_t head = 0, x = -1, shut
        cdef long long loc
        cdef bint inside
        cdef tuple held
        for i in range(self.n_cars):
            row = self.cars + 2 * i
            self.made[row[0]] = self.progress[row[1] + <long long>locs[row[0]]]
        for i in range(self.n_waits):  # by clock, then position and terms: the order structure() sorts them in
            w = self.waits + 9 * i
            if self.made[w[0]] > w[1]:
                continue
            loc = locs[w[4]]
            shut = 0
            for j in range(w[5], w[5] + w[6]):
                if self.closed[j] == loc:
                    shut = 1
                    break
            if not shut:
                continue
            if w[2] != x:  # a new car clock: its header
                if x >= 0:
                    self.first[2 * x + 1] = n_slots
                x = w[2]
                self.first[2 * x] = n_slots
                out[at] = x
                out[at + 1] = 0
                head = at
                at += 2
                groups += 1
            out[head + 1] += 1
            n_slots += 1
            out[at] = w[3]
            out[at + 1] = w[8]
            at += 2
            for j in range(w[7], w[7] + w[8]):
                out[at] = self.terms[2 * j]
                out[at + 1] = self.terms[2 * j + 1]
                at += 2
        if x >= 0:
            self.first[2 * x + 1] = n_slots
        out[3] = groups
        resources = at
        at += 1
        out[resources] = 0
        for i in range(self.n_lanes):
            row = self.lanes + 4 * i
            held = <tuple>chans[row[0]]
            mark = at
            at += 4
            count = 0
            for j in range(row[2], row[2] + row[3]):
                w = self.users + 7 * j
                inside = False
                for k in range(len(held)):
                    if <long long>held[k] == w[1]:
                        inside = True
                        break
                if inside or self.made[w[0]] <= w[2]:
                    self.job(out + at, w + 3, inside)
                    at += 7
                    count += 1
            if count >= 2:
                out[mark] = row[1]
                out[mark + 1] = 0
                out[mark + 2] = 0
                out[mark + 3] = count
                out[resources] += 1
                n_jobs += count
            else:
                at = mark
        for i in range(self.n_points):
            row = self.points + 5 * i
            mark = at
            at += 4
            count = 0
            for j in range(row[3], row[3] + row[4]):
                w = self.passes + 6 * j
                if self.made[w[0]] <= w[1]:
                    self.job(out + at, w + 2, False)
                    at += 7
                    count += 1
            if count >= 2:
                out[mark] = 1
                out[mark + 1] = self.gap if <long long>locs[row[0]] == row[1] else 0
                out[mark + 2] = row[2]
                out[mark + 3] = count
                out[resources] += 1
                n_jobs += count
            else:
                at = mark
        corridors = at
        at += 1
        out[corridors] = 0
        for i in range(self.n_corridors):
            mark = at
            for k in range(2):
                row = self.ways + 2 * (2 * i + k)
                head = at
                at += 1
                count = 0
                for j in range(row[0], row[0] + row[1]):
                    w = self.jobs + 9 * j
                    if self.made[w[0]] <= w[2]:
                        self.job(out + at, w + 3, self.made[w[0]] >= w[1])
                        out[at + 7] = w[7]
                        out[at + 8] = w[8]
                        at += 9
                        count += 1
                out[head] = count
                if count == 0:
                    break
            if count == 0:
                at = mark
            else:
                out[corridors] += 1
                n_jobs += out[mark] + count
        out[0] = n_slots
        out[1] = n_jobs
        out[2] = self.gap
        for i in range(self.n_waits):  # the slots of the next state start from nothing
            x = self.waits[9 * i + 2]
            self.first[2 * x] = 0
            self.first[2 * x + 1] = 0
        return PyBytes_FromStringAndSize(<char *>out, at * sizeof(long long))

    cdef inline void job(self, long long *out, const long long *row, bint inside) noexcept:
        """A job ``(clock, a, b, tail)`` at ``row`` as :func:`write_job` writes it."""
        out[0] = row[0]
        out[1] = row[1]
        out[2] = row[2]
        out[3] = row[3]
        out[4] = self.first[2 * row[0]]
        out[5] = self.first[2 * row[0] + 1]
        out[6] = inside
