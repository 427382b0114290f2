# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True, initializedcheck=False
"""The many-car bound of :mod:`traffic.shared_bound`, compiled: :meth:`traffic.shared_bound.SharedBound.value`
on C arrays, the same values (``tests/test_shared_bound.py`` compares them on every state of searches).

:class:`Values` keeps, per (locations, channels), the structure of the state as one flat array of 64-bit
integers (:func:`traffic.shared_bound.encode`: the cars' closed passages, the one-machine resources and
the chains of stretches with their jobs) and computes the bound from it and the state's clocks in the
same steps as the Python reference: each car's lateness, each job's head, processing and tail, the
one-machine values (:func:`traffic.shared_bound.one_machine`) and the two-way values
(:func:`traffic.shared_bound.two_ways`). The encoder refuses (OverflowError) integers whose sums could
leave 64 bits; the Python reference runs then.
"""

from libc.stdlib cimport free, malloc

DEF MAX_JOBS = 64
DEF CLAMP = 2**60
DEF MAX_FRONTIER = 16
DEF RECORD = 10
DEF GROWN = (MAX_FRONTIER + 1) * (MAX_JOBS + 1)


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


cdef class Values:
    """The bound of a :class:`traffic.shared_bound.SharedBound`, with its cache of encoded structures."""

    cdef object structure
    cdef dict cache
    cdef Py_ssize_t cache_size
    cdef long long inf

    def __cinit__(self, structure, Py_ssize_t cache_size, long long inf):
        self.structure = structure
        self.cache = {}
        self.cache_size = cache_size
        self.inf = inf

    def __call__(self, tuple state):
        """The bound of ``state`` (``(locations, clocks, channels)``)."""
        cdef tuple locs = <tuple>state[0], vals = <tuple>state[1], chans = <tuple>state[2]
        key = (locs, chans)
        found = self.cache.get(key)
        if found is None:
            found = self.structure(locs, chans)
            if len(self.cache) >= self.cache_size:
                self.cache.clear()
            self.cache[key] = found
        return self.value(<bytes>found, vals)

    cdef long long value(self, bytes encoded, tuple vals) except -1:
        cdef const long long *d = <const long long *><const char *>encoded
        cdef Py_ssize_t n_slots = d[0], n_all = d[1], at = 4, slot = 0, n, i, c, t, s, w, n0, n1, base = 0
        cdef long long gap = d[2]
        cdef Py_ssize_t n_rec = 0, lo, hi
        cdef long long *late = <long long *>malloc((2 * n_slots + (6 + RECORD) * n_all + 2 * GROWN + 1)
                                                   * sizeof(long long))
        cdef long long *late_at = late + n_slots
        cdef long long *r = late_at + n_slots
        cdef long long *p = r + n_all
        cdef long long *q = p + n_all
        cdef long long *rec = q + n_all
        cdef long long *pin = rec + RECORD * n_all
        cdef long long *pout = pin + n_all
        cdef long long *held = pout + n_all
        cdef long long *grown = held + n_all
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
            sort_records(rec, n_rec)
            lo = 0
            while lo < n_rec:  # per car, its chain
                hi = lo
                while hi < n_rec and rec[RECORD * hi] == rec[RECORD * lo]:
                    hi += 1
                value = chain(rec, lo, hi, clock(vals, rec[RECORD * lo]), r, p, q, pin, pout, held, gap, grown)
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


cdef void sort_records(long long *rec, Py_ssize_t n) noexcept:
    """Stable sort of the records by clock, then by position (a)."""
    cdef long long tmp[RECORD]
    cdef Py_ssize_t i, j, k
    for i in range(1, n):
        for k in range(RECORD):
            tmp[k] = rec[RECORD * i + k]
        j = i
        while j > 0 and (rec[RECORD * (j - 1)] > tmp[0]
                         or (rec[RECORD * (j - 1)] == tmp[0] and rec[RECORD * (j - 1) + 1] > tmp[1])):
            for k in range(RECORD):
                rec[RECORD * j + k] = rec[RECORD * (j - 1) + k]
            j -= 1
        for k in range(RECORD):
            rec[RECORD * j + k] = tmp[k]


cdef long long chain(long long *rec, Py_ssize_t lo, Py_ssize_t hi, long long v, long long *r, long long *p,
                     long long *q, long long *pin, long long *pout, long long *held, long long gap,
                     long long *grown) noexcept:
    """:func:`traffic.shared_bound.chain` of the records ``lo..hi-1`` of one car (clock value ``v``)."""
    cdef long long frontier[2 * (MAX_FRONTIER + 1)]
    cdef Py_ssize_t nf = 1, ng, f, i, j, k, m
    cdef long long a, head, pc, start, t, after, total = rec[RECORD * lo + 4], value, best, gl, gc
    cdef const long long *x
    frontier[0] = 0
    frontier[1] = 0
    for i in range(lo, hi):
        x = rec + RECORD * i
        a = x[1]
        head = x[2]
        pc = x[3]
        ng = 0
        for f in range(nf):
            start = a - v + frontier[2 * f]
            if head > start:
                start = head
            for j in range(x[5], x[5] + x[6]):  # one that holds it now goes first
                if j != x[7] and held[j]:
                    t = r[j] + p[j] + (gap if x[8] >= 0 and pout[j] == x[8] else 0)
                    if t > start:
                        start = t
            for k in range(-1, x[6]):
                if k >= 0:
                    j = x[5] + k
                    t = r[j] + p[j] + (gap if x[8] >= 0 and pout[j] == x[8] else 0)
                    if j == x[7] or t <= start:
                        continue
                else:
                    t = start
                after = 0
                for m in range(x[5], x[5] + x[6]):
                    if m == x[7] or r[m] + p[m] + (gap if x[8] >= 0 and pout[m] == x[8] else 0) <= t:
                        continue
                    value = t + pc + (gap if x[9] >= 0 and pin[m] == x[9] else 0) + p[m] + q[m]
                    if value > after:
                        after = value
                grown[2 * ng] = t - (a - v)
                grown[2 * ng + 1] = after if after > frontier[2 * f + 1] else frontier[2 * f + 1]
                ng += 1
        for j in range(1, ng):  # by (late, cost)
            gl, gc = grown[2 * j], grown[2 * j + 1]
            k = j
            while k > 0 and (grown[2 * k - 2] > gl or (grown[2 * k - 2] == gl and grown[2 * k - 1] > gc)):
                grown[2 * k] = grown[2 * k - 2]
                grown[2 * k + 1] = grown[2 * k - 1]
                k -= 1
            grown[2 * k] = gl
            grown[2 * k + 1] = gc
        nf = 0
        for j in range(ng):
            if nf == 0 or grown[2 * j + 1] < frontier[2 * nf - 1]:
                if nf > MAX_FRONTIER:  # one point below them all
                    frontier[2 * nf - 1] = grown[2 * j + 1]
                    continue
                frontier[2 * nf] = grown[2 * j]
                frontier[2 * nf + 1] = grown[2 * j + 1]
                nf += 1
        if nf > MAX_FRONTIER:
            frontier[1] = frontier[2 * nf - 1]
            nf = 1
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
