# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True, initializedcheck=False
"""The compiled hot path of the search (docs/benchmarks.md, "Compiled core"): machine words, exact.

Every quantity is a scaled integer (:mod:`swa.semantics`) held in an ``int64``; every sum is
checked (``__builtin_*_overflow``), and a value that does not fit, or a sum that would overflow,
makes the function answer ``None`` ("not computed here"): the caller then takes the pure-Python
path, which computes in Python's exact integers. So the compiled core answers exactly what the
pure-Python reference answers, or nothing.
"""

from cpython.bytes cimport PyBytes_FromStringAndSize
from cpython.long cimport PyLong_FromLongLong
from cpython.ref cimport Py_INCREF
from cpython.tuple cimport PyTuple_GET_ITEM, PyTuple_GET_SIZE, PyTuple_New, PyTuple_SET_ITEM
from libc.stdlib cimport free, malloc, realloc
from libc.string cimport memcmp
from math import inf as INFINITE


# NO_BOUND (swa/_core.pxd): the largest int64, no upper bound or an infinite bound; a C constant (a
# DEF this large is a Python int, and every comparison with it a Python comparison)

CACHE_LIMIT = 512
"""The most location vectors whose resource plans (:class:`ResourceBound`'s Python path) are kept:
a full cache is emptied and refills (they are functions of the location vector; one per vector
kept for good took about 1 KB per explored state on la01)."""


cdef inline void make_room(dict cache) noexcept:
    """Empty ``cache`` when it holds :data:`CACHE_LIMIT` entries."""
    if len(cache) >= CACHE_LIMIT:
        cache.clear()


cdef extern from *:
    bint add_overflow "__builtin_add_overflow"(long long a, long long b, long long *out) nogil
    bint sub_overflow "__builtin_sub_overflow"(long long a, long long b, long long *out) nogil


# as_word (swa/_core.pxd): a Python int as an int64, False when it is no int or does not fit


cdef object decoded_locs = None, decoded_vals = None  # the last tuples decoded, held (``is``: identity)
cdef long long *locs_buf = NULL
cdef long long *vals_buf = NULL
cdef Py_ssize_t locs_room = 0, vals_room = 0
cdef bint vals_words = False


cdef long long *grow(long long *buf, Py_ssize_t *room, Py_ssize_t n) except NULL:
    if n > room[0]:
        buf = <long long *>realloc(buf, (n + 1) * sizeof(long long))
        if buf == NULL:
            raise MemoryError()
        room[0] = n
    return buf


cdef const long long *locations(tuple locs) except NULL:
    """``locs`` (a location vector) as C integers. The last vector's are kept: the store, the goal and
    the bound read the same state in turn, so each successor's tuple is read once."""
    global decoded_locs, locs_buf
    cdef Py_ssize_t i, n
    if locs is not decoded_locs:
        n = PyTuple_GET_SIZE(locs)
        locs_buf = grow(locs_buf, &locs_room, n)
        for i in range(n):
            locs_buf[i] = <Py_ssize_t>(<object>PyTuple_GET_ITEM(locs, i))
        decoded_locs = locs
    return locs_buf


cdef const long long *valuation(tuple vals) except? NULL:
    """``vals`` (clock values) as int64, or NULL when one is no int64 (as :func:`locations`)."""
    global decoded_vals, vals_buf, vals_words
    cdef Py_ssize_t i, n
    if vals is not decoded_vals:
        n = PyTuple_GET_SIZE(vals)
        vals_buf = grow(vals_buf, &vals_room, n)
        vals_words = True
        for i in range(n):
            if not as_word(<object>PyTuple_GET_ITEM(vals, i), &vals_buf[i]):
                vals_words = False
                break
        decoded_vals = vals
    return vals_buf if vals_words else NULL


DEF ROW = 6  # words per resource entry's row: held, s, head, tail, waits, whole (its slot kept beside it)
DEF CELL = 8  # words per holder cell of ResourceBound: held, s, head, tail, waits, whole, spec start, end


cdef extern from *:
    """
    #define SWA_SMALL (1LL << 57)
    """
    const long long SMALL "SWA_SMALL"  # jobs' values below this, at most 16 of them: no sum of one_machine
                                       # leaves int64


cdef inline bint one_machine(const long long *jobs, Py_ssize_t n, long long *best) noexcept:
    """``best := max(best, h + sum s + q)`` over the sets ``{head >= h, tail >= q}`` of the ``n`` jobs
    ``(head, s, tail)`` sorted by tail, descending (:func:`swa.bounds._resource_value`: Jackson's
    preemptive schedule); False when a sum leaves int64. Where every value lies in ``0..SMALL`` and
    ``n <= 16``, no sum can (at most 18 values below 2**57), and none is checked."""
    cdef Py_ssize_t a, b
    cdef long long h, total, f, top = best[0]
    cdef bint small = n <= 16
    for a in range(3 * n):
        if not 0 <= jobs[a] < SMALL:
            small = False
    if small:
        for a in range(n):
            h = jobs[3 * a]
            for b in range(a):
                if jobs[3 * b] == h:
                    break
            else:
                b = a
            if b < a:
                continue  # this head's set was valued already
            total = 0
            for b in range(n):
                if jobs[3 * b] >= h:
                    total += jobs[3 * b + 1]
                    f = h + total + jobs[3 * b + 2]
                    if f > top:
                        top = f
        best[0] = top
        return True
    for a in range(n):
        h = jobs[3 * a]
        total = 0
        for b in range(n):
            if jobs[3 * b] >= h:
                if add_overflow(total, jobs[3 * b + 1], &total):
                    return False
                if add_overflow(h, total, &f) or add_overflow(f, jobs[3 * b + 2], &f):
                    return False
                if f > best[0]:
                    best[0] = f
    return True


cdef bint entries_value(const long long **row, const long long *slot, const long long *res_end,
                        Py_ssize_t n_res, const long long *rests, Py_ssize_t n_slots, long long *busy,
                        long long *waited, long long *jobs, long long cut, long long *out) noexcept:
    """The resource bound of the entries ``row[e]`` (:data:`ROW` words each) of slots ``slot[e]``
    (resource ``r``'s end before ``res_end[r]``, by tail, descending) with each slot's rest in ``rests``, as
    :func:`swa.bounds._resource_value` computes it, into ``out``; ``busy``, ``waited`` and ``jobs`` are
    scratch. False when a sum leaves int64. Once the maximum so far reaches ``cut`` it is answered (a
    lower bound of the value, at least ``cut``: enough for a search that cuts there)."""
    cdef Py_ssize_t r, e, k, n_jobs
    cdef const long long *ent
    cdef long long s, h, f, best = 0
    e = 0
    for r in range(n_res):
        busy[r] = 0
        while e < res_end[r]:
            if row[e][0] and rests[slot[e]] > busy[r]:
                busy[r] = rests[slot[e]]
            e += 1
    for k in range(n_slots):
        waited[k] = rests[k]
    e = 0
    for r in range(n_res):
        while e < res_end[r]:
            if row[e][4] and busy[r] > waited[slot[e]]:
                waited[slot[e]] = busy[r]
            e += 1
    e = 0
    for r in range(n_res):
        n_jobs = 0
        while e < res_end[r]:
            ent = row[e]
            k = slot[e]
            if add_overflow(waited[k], ent[5], &f):
                return False
            if f > best:
                best = f
            s = ent[1]
            if ent[0]:  # held: the rest of the current activity first
                if add_overflow(s, waited[k], &s):
                    return False
                if s > 0:
                    jobs[3 * n_jobs], jobs[3 * n_jobs + 1], jobs[3 * n_jobs + 2] = 0, s, ent[3]
                    n_jobs += 1
            elif s > 0:
                if add_overflow(waited[k], ent[2], &h):
                    return False
                if h < busy[r]:
                    h = busy[r]
                jobs[3 * n_jobs], jobs[3 * n_jobs + 1], jobs[3 * n_jobs + 2] = h, s, ent[3]
                n_jobs += 1
            e += 1
        if not one_machine(jobs, n_jobs, &best):
            return False
        if best >= cut:
            break
    out[0] = best
    return True


cdef class ResourcePlan:
    """One location vector's plan of :func:`swa.bounds.resource_bound`, in int64 arrays.

    ``specs``: per process slot, its dwell spec ``((clock, c_min), ...)``; ``per_resource``: per
    resource, its entries ``(slot, held, s, head, tail, waits, whole)`` sorted by tail, descending.
    Raises OverflowError when a constant is no int64 (then the plan stays in Python)."""

    cdef Py_ssize_t n_slots, n_spec, n_res, n_entries
    cdef long long *block
    cdef long long *spec_x
    cdef long long *spec_c
    cdef long long *spec_end
    cdef long long *res_end
    cdef long long *slot
    cdef long long *entry
    cdef const long long **row
    cdef long long *rests
    cdef long long *scratch

    def __init__(self, tuple specs, tuple per_resource):
        cdef long long w
        cdef Py_ssize_t i = 0, k, f
        self.n_slots, self.n_spec = len(specs), sum(len(s) for s in specs)
        self.n_res, self.n_entries = len(per_resource), sum(len(es) for es in per_resource)
        self.block = <long long *>malloc((2 * self.n_spec + 3 * self.n_slots + 2 * self.n_res
                                          + (ROW + 4) * self.n_entries + 1) * sizeof(long long))
        self.row = <const long long **>malloc((self.n_entries + 1) * sizeof(long long *))
        if self.block == NULL or self.row == NULL:
            raise MemoryError()
        self.spec_x = self.block
        self.spec_c = self.spec_x + self.n_spec
        self.spec_end = self.spec_c + self.n_spec
        self.res_end = self.spec_end + self.n_slots
        self.slot = self.res_end + self.n_res
        self.entry = self.slot + self.n_entries
        self.rests = self.entry + ROW * self.n_entries
        self.scratch = self.rests + self.n_slots  # busy, waited, jobs
        for k, spec in enumerate(specs):
            for x, c in spec:
                if not (as_word(x, &self.spec_x[i]) and as_word(c, &self.spec_c[i])):
                    raise OverflowError("a dwell constant is no int64")
                i += 1
            self.spec_end[k] = i
        i = 0
        for k, entries in enumerate(per_resource):
            for e in entries:  # (slot, held, s, head, tail, waits, whole)
                for f in range(ROW + 1):
                    v = int(bool(e[f])) if f == 1 or f == 5 else e[f]
                    if not as_word(v, &w):
                        raise OverflowError("a resource constant is no int64")
                    if f == 0:
                        self.slot[i] = w
                    else:
                        self.entry[ROW * i + f - 1] = w
                self.row[i] = &self.entry[ROW * i]
                i += 1
            self.res_end[k] = i

    def __dealloc__(self):
        free(self.block)
        free(self.row)

    def value(self, tuple vals):
        """The bound of the state with clock values ``vals`` (as the Python loop computes it), or
        None when a value or a sum leaves int64."""
        cdef Py_ssize_t k, i = 0
        cdef long long v, rest, d
        for k in range(self.n_slots):
            rest = 0
            while i < self.spec_end[k]:
                if not as_word(<object>PyTuple_GET_ITEM(vals, self.spec_x[i]), &v):
                    return None
                if sub_overflow(self.spec_c[i], v, &d):
                    return None
                if d > rest:
                    rest = d
                i += 1
            self.rests[k] = rest
        if not entries_value(self.row, self.slot, self.res_end, self.n_res, self.rests, self.n_slots, self.scratch,
                             self.scratch + self.n_res, self.scratch + self.n_res + self.n_slots, NO_BOUND, &v):
            return None
        return v


cdef class ResourceBound:
    """:func:`swa.bounds.resource_bound`'s bound, computed in C per state from the per-location
    ``cells`` of the resources' holders (:meth:`direct`, as ``plan`` would plan it in Python); where a
    table's constant is no int64, each location vector's Python plan is kept as a
    :class:`ResourcePlan`; ``plan`` and ``value`` (:func:`swa.bounds._resource_value`) answer where a
    constant or a sum leaves int64. The same values."""

    cdef dict plans
    cdef object plan, value
    cdef bint in_c
    cdef Py_ssize_t n_res, n_procs
    cdef long long *block
    cdef long long *hold_start   # per resource: its first holder (n_res + 1)
    cdef long long *hold_j       # per holder: its process
    cdef long long *hold_base    # per holder: the index of its location 0's cell
    cdef long long *kind         # per cell: 0 nothing, 1 goal out of reach, 2 an entry
    cdef long long *cell         # per cell (CELL words): held, s, head, tail, waits, whole, spec start, end
    cdef long long *spec         # (clock, c_min) pairs
    cdef long long *scratch      # per process: rest, has one, waited; per holder: a slot, a job;
                                 # per resource: 2
    cdef const long long **rows  # scratch, per holder: its cell's row

    def __cinit__(self, plan, value, list cells, int n_procs):
        self.plans, self.plan, self.value, self.n_procs = {}, plan, value, n_procs
        try:
            self.in_c = self.fill(cells)
        except OverflowError:
            self.in_c = False

    cdef bint fill(self, list cells) except -1:
        cdef Py_ssize_t n_holders = sum(len(rows) for rows in cells)
        cdef Py_ssize_t n_cells = sum(len(row) for rows in cells for _, row in rows)
        cdef Py_ssize_t n_spec = sum(len(c[0]) for rows in cells for _, row in rows for c in row if c)
        cdef Py_ssize_t h = 0, k = 0, m = 0, r, f
        self.n_res = len(cells)
        self.block = <long long *>malloc((self.n_res + 1 + 2 * n_holders + (CELL + 1) * n_cells + 2 * n_spec
                                          + 3 * self.n_procs + 4 * n_holders + 2 * self.n_res + 1)
                                         * sizeof(long long))
        self.rows = <const long long **>malloc((n_holders + 1) * sizeof(long long *))
        if self.block == NULL or self.rows == NULL:
            raise MemoryError()
        self.hold_start = self.block
        self.hold_j = self.hold_start + self.n_res + 1
        self.hold_base = self.hold_j + n_holders
        self.kind = self.hold_base + n_holders
        self.cell = self.kind + n_cells
        self.spec = self.cell + CELL * n_cells
        self.scratch = self.spec + 2 * n_spec
        for r, rows in enumerate(cells):
            self.hold_start[r] = h
            for j, row in rows:
                self.hold_j[h], self.hold_base[h] = j, k
                h += 1
                for c in row:
                    if c is None:
                        self.kind[k] = 0
                    elif c is False:
                        self.kind[k] = 1
                    else:  # (dwell spec, held, s, head, tail, waits, whole)
                        self.kind[k] = 2
                        self.cell[CELL * k] = bool(c[1])
                        self.cell[CELL * k + 4] = bool(c[5])
                        for f in (2, 3, 4, 6):
                            self.cell[CELL * k + (f - 1 if f < 5 else 5)] = table_word(c[f])
                            if self.cell[CELL * k + (f - 1 if f < 5 else 5)] == NO_BOUND:
                                raise OverflowError("an infinite entry")
                        self.cell[CELL * k + 6] = m
                        for x, cm in c[0]:
                            self.spec[2 * m], self.spec[2 * m + 1] = table_word(x), table_word(cm)
                            m += 1
                        self.cell[CELL * k + 7] = m
                    k += 1
        self.hold_start[self.n_res] = h
        return True

    def __dealloc__(self):
        free(self.block)
        free(self.rows)


    cdef int direct(self, tuple state, long long cut, long long *out) except -1:
        """The bound of ``state`` from the cells of its locations: the entries the plan of its location
        vector (:func:`swa.bounds.resource_bound`'s ``plan``) has, in the same order (each resource's
        entries by tail, descending, stable; a process's rest from its first cell), valued by
        :func:`entries_value` as a :class:`ResourcePlan` values them (up to ``cut``), into ``out``: 1,
        or 2 when a holder's goal is out of reach (infinite), 0 when a value or a sum leaves int64.
        (Plans kept per location vector were built for almost every state of a job shop.)"""
        cdef tuple locs = <tuple>state[0], vals = <tuple>state[1]
        cdef Py_ssize_t n_holders = self.hold_start[self.n_res]
        cdef long long *rest = self.scratch  # per process: its rest, once ``has``
        cdef long long *has = rest + self.n_procs
        cdef long long *waited = has + self.n_procs
        cdef long long *slot = waited + self.n_procs
        cdef long long *jobs = slot + n_holders
        cdef long long *res_end = jobs + 3 * n_holders
        cdef long long *busy = res_end + self.n_res
        cdef const long long *loc = locations(locs)
        cdef const long long *x = valuation(vals)
        cdef const long long **row = self.rows
        cdef long long *c
        cdef Py_ssize_t r, h, k, j, a, m, n = 0, start
        cdef long long v, d, r_j
        if x == NULL:
            return 0  # a clock value past int64: the exact Python path
        for j in range(self.n_procs):
            has[j] = 0
        for h in range(n_holders):
            if self.kind[self.hold_base[h] + loc[self.hold_j[h]]] == 1:
                return 2
        for r in range(self.n_res):
            start = n
            for h in range(self.hold_start[r], self.hold_start[r + 1]):
                k = self.hold_base[h] + loc[self.hold_j[h]]
                if self.kind[k] != 2:
                    continue
                c = &self.cell[CELL * k]
                j = self.hold_j[h]
                if not has[j]:
                    r_j = 0
                    for m in range(c[6], c[7]):
                        if sub_overflow(self.spec[2 * m + 1], x[self.spec[2 * m]], &d):
                            return 0
                        if d > r_j:
                            r_j = d
                    rest[j], has[j] = r_j, 1
                a = n
                while a > start and row[a - 1][3] < c[3]:  # by tail, descending (stable)
                    row[a], slot[a] = row[a - 1], slot[a - 1]
                    a -= 1
                row[a], slot[a] = c, j
                n += 1
            res_end[r] = n
        return entries_value(row, slot, res_end, self.n_res, rest, self.n_procs, busy, waited, jobs, cut, out)

    cdef object evaluate(self, tuple state, long long cut=NO_BOUND):
        """The bound of ``state`` (INFINITE where infinite), or, with the cells in C, a lower bound of it
        of at least ``cut`` once one is found (:meth:`direct`)."""
        cdef long long w
        cdef int k
        locs = <tuple>state[0]
        if self.in_c:
            k = self.direct(state, cut, &w)
            if k == 1:
                return w
            if k == 2:
                return INFINITE
            p = self.plan(locs)  # a sum past int64: the exact Python path
            return INFINITE if p is None else self.value(p, state[1])
        p = self.plans.get(locs, False)
        if p is False:
            p = self.plan(locs)
            if p is not None:
                try:
                    p = ResourcePlan(*p)
                except OverflowError:
                    pass
            make_room(self.plans)
            self.plans[locs] = p
        if p is None:
            return INFINITE
        if type(p) is ResourcePlan:
            v = (<ResourcePlan>p).value(<tuple>state[1])
            if v is not None:
                return v
            p = self.plan(locs)  # a sum past int64: the exact Python path
        return self.value(p, state[1])

    def __call__(self, tuple state):
        return self.evaluate(state)


class WordOverflow(ArithmeticError):
    """A time or a clock value left the machine words of a compiled store: the search is run again
    on the pure-Python engine (:func:`swa.check.check`)."""


cdef inline int width_of(long long top):
    """Bytes for the unsigned values 0..top."""
    if top < 0x100:
        return 1
    if top < 0x10000:
        return 2
    if top < (<long long>1) << 32:
        return 4
    return 8


cdef inline void put(unsigned char *buf, Py_ssize_t *pos, unsigned long long v, int w) noexcept:
    cdef int i
    for i in range(w):
        buf[pos[0] + i] = (v >> (8 * i)) & 0xFF
    pos[0] += w


cdef inline long long word(object v) except? -1:
    """``v`` as an int64, or WordOverflow."""
    cdef long long w
    if not as_word(v, &w):
        raise WordOverflow(v)
    return w


cdef class Packer:
    """States ``(locations, valuation, channels)`` packed into one ``bytes`` key: each location,
    clock value, channel length and symbol in the fewest bytes that hold the model's largest one
    (compact states, docs/benchmarks.md). Clock values lie in ``0..max constant + 1`` (the
    extrapolation of :mod:`swa.semantics`); one outside raises WordOverflow."""

    def __cinit__(self, long long top_location, long long top_value, long long top_symbol, int n_locs,
                  int n_clocks, tuple capacity):
        self.top_l, self.top_v, self.top_c = top_location, top_value, top_symbol
        self.wl, self.wv, self.wc = width_of(top_location), width_of(top_value), width_of(top_symbol)
        self.n_locs, self.n_clocks, self.n_chans = n_locs, n_clocks, len(capacity)
        self.size = n_locs * self.wl + n_clocks * self.wv + sum(1 + c for c in capacity) * self.wc
        self.scratch = <unsigned char *>malloc(self.size + 1)
        if self.scratch == NULL:
            raise MemoryError()

    cdef Py_ssize_t pack_into(self, unsigned char *buf, tuple locs, tuple vals, tuple chans,
                              long long *skip) except -1:
        """Write the key (clock ``i`` left out where ``skip[i]``, if given); returns its length."""
        cdef Py_ssize_t pos = 0, i
        cdef long long v
        cdef const long long *l = locations(locs)
        cdef const long long *x = valuation(vals)
        for i in range(PyTuple_GET_SIZE(locs)):
            put(buf, &pos, l[i], self.wl)
        for i in range(PyTuple_GET_SIZE(vals)):
            if skip != NULL and skip[i]:
                continue
            v = word(<object>PyTuple_GET_ITEM(vals, i)) if x == NULL else x[i]
            if v < 0 or v > self.top_v:
                raise WordOverflow(v)
            put(buf, &pos, v, self.wv)
        for q in chans:
            put(buf, &pos, len(q), self.wc)
            for sym in q:
                put(buf, &pos, word(sym), self.wc)
        return pos

    def __dealloc__(self):
        free(self.scratch)

    def pack(self, tuple state) -> bytes:
        """The key of ``state``."""
        return self.key_of(state)

    def unpack(self, bytes key) -> tuple:
        """The state whose key (:meth:`pack`) is ``key``: an equal tuple."""
        return self.state_of(key)

    cdef bytes key_of(self, tuple state):
        cdef Py_ssize_t n = self.pack_into(self.scratch, <tuple>state[0], <tuple>state[1], <tuple>state[2], NULL)
        return PyBytes_FromStringAndSize(<char *>self.scratch, n)

    cdef tuple state_of(self, bytes key):
        cdef const unsigned char *buf = key
        cdef Py_ssize_t pos = 0, k
        locs = taken(buf, &pos, self.wl, self.n_locs)
        vals = taken(buf, &pos, self.wv, self.n_clocks)
        chans = PyTuple_New(self.n_chans)
        for k in range(self.n_chans):
            q = taken(buf, &pos, self.wc, take(buf, &pos, self.wc))
            Py_INCREF(q)
            PyTuple_SET_ITEM(chans, k, q)
        return (locs, vals, chans)


cdef tuple taken(const unsigned char *buf, Py_ssize_t *pos, int w, Py_ssize_t n):
    """The ``n`` values :func:`put` wrote from ``pos`` in ``w`` bytes each, as a tuple of ints."""
    cdef tuple out = PyTuple_New(n)
    cdef Py_ssize_t i
    for i in range(n):
        v = PyLong_FromLongLong(take(buf, pos, w))
        Py_INCREF(v)
        PyTuple_SET_ITEM(out, i, v)
    return out


cdef inline long long take(const unsigned char *buf, Py_ssize_t *pos, int w) noexcept:
    """The value :func:`put` wrote at ``pos`` in ``w`` bytes; moves ``pos`` past it."""
    cdef unsigned long long v = 0
    cdef int i
    for i in range(w):
        v |= (<unsigned long long>buf[pos[0] + i]) << (8 * i)
    pos[0] += w
    return <long long>v


def packer_for(sem) -> Packer | None:
    """The packer of ``sem``'s states, or None when its clocks are not extrapolated below int64."""
    tops = [m for m in sem.max_const]
    if any(type(m) is not int or m >= 2**62 for m in tops):
        return None
    return Packer(max([len(names) for names in sem.location_names] + [1]), max(tops + [0]) + 1,
                  max([len(s) for s in sem.symbols] + list(sem.capacity) + [1]),
                  len(sem.location_names), len(sem.clocks), tuple(sem.capacity))


cdef class TimeStore:
    """:class:`swa.dominance.TimeStore` keyed on packed states (the same decisions)."""

    def __cinit__(self, Packer packer):
        self.packer = packer
        self.times = {}
        self.relation = "time"

    cdef bytes key(self, tuple state):
        if state is not self.last_state:
            self.last_key = self.packer.pack(state)
            self.last_state = state
        return self.last_key

    def covers(self, tuple state, t, bint discrete=True) -> bool:
        old = self.times.get(self.key(state))
        return old is not None and old <= t

    def add(self, tuple state, t, bint discrete=True) -> None:
        self.times[self.key(state)] = t

    def current(self, tuple state, t) -> bool:
        return self.times.get(self.key(state)) == t

    cdef bint covers_at(self, tuple state, long long t) except -1:
        """:meth:`covers` for a time in int64 (the compiled loops)."""
        old = self.times.get(self.key(state))
        return old is not None and old <= t

    cdef int add_at(self, tuple state, long long t) except -1:
        self.times[self.key(state)] = t
        return 0

    cdef bint current_at(self, tuple state, long long t) except -1:
        return self.times.get(self.key(state)) == t

    def containers(self) -> object:
        """What the store holds (for :func:`swa.memory.deep_size`)."""
        return self.times

    def __len__(self) -> int:
        return len(self.times)


cdef class _Split:
    """Per location vector: which clocks go into the bucket key (stopped, used) and which into the
    records (running and used first, then the unused ones)."""

    def __cinit__(self, int n_clocks, list stopped_used, list running_used, list unused):
        cdef int i
        self.skip = <long long *>malloc(max(n_clocks, 1) * sizeof(long long))
        self.record = <Py_ssize_t *>malloc(max(len(running_used) + len(unused), 1) * sizeof(Py_ssize_t))
        if self.skip == NULL or self.record == NULL:
            raise MemoryError()
        for i in range(n_clocks):
            self.skip[i] = i not in stopped_used
        for i, x in enumerate(running_used + unused):
            self.record[i] = x
        self.n_running = len(running_used)
        self.n_record = len(running_used) + len(unused)

    def __dealloc__(self):
        free(self.skip)
        free(self.record)


DEF MAX_RECORD = 256
DEF SPLIT_SLOTS = 256  # the clock store's cache of splits by pattern (a power of two)


cdef class ClockStore:
    """:class:`swa.dominance.ClockStore` on packed keys: per bucket (locations, channels, stopped
    used clocks, packed) one ``bytes`` of int64 records ``(t, discrete, running used clock values,
    unused clock values)``; a record's start times are ``t - value``. The same Pareto fronts, so the
    same decisions and counts; a time outside int64 raises WordOverflow."""

    def __cinit__(self, sem, frozenset used, Packer packer):
        self.stops = Stops(sem)
        self.used = used
        self.packer = packer
        self.buckets = {}
        self.by_running = {}
        self.recent = [None] * SPLIT_SLOTS
        self.count = 0
        self.relation = "clock"
        self.buf = <unsigned char *>malloc(packer.size + 1)
        self.records, self.room_size = NULL, 0
        if self.buf == NULL:
            raise MemoryError()

    def __dealloc__(self):
        free(self.buf)
        free(self.records)

    cdef _Split split_of(self, tuple locs):
        """The split of the pattern of running clocks of ``locs`` (one per pattern, read from the
        per-location cells: nothing kept per location vector)."""
        cdef Stops stops = self.stops
        cdef long long stamp = stops.stop(locs)
        cdef Py_ssize_t i, n = stops.n_clocks, slot
        cdef unsigned long long h = 14695981039346656037ULL  # FNV-1a of the pattern: its cache slot
        for i in range(n):
            stops.pattern[i] = stops.mark[i] != stamp
            h = (h ^ stops.pattern[i]) * 1099511628211ULL
        slot = h & (SPLIT_SLOTS - 1)
        cached = self.recent[slot]
        if cached is not None and self.recent_hash[slot] == h and memcmp(
                <const char *>(<bytes>(<tuple>cached)[0]), stops.pattern, n) == 0:
            return <_Split>(<tuple>cached)[1]
        running = stops.pattern[:n]
        split = self.by_running.get(running)
        if split is None:
            split = self.by_running[running] = _Split(
                n, [i for i in range(n) if not running[i] and i in self.used],
                [i for i in range(n) if running[i] and i in self.used], [i for i in range(n) if i not in self.used])
        self.recent[slot], self.recent_hash[slot] = (running, split), h
        return <_Split>split

    cdef bytes key(self, tuple state):
        """The bucket key of ``state`` (its split in ``last_split``): a search asks about the same
        state twice in a row (covered? then add), so the last one's are kept."""
        if state is not self.last_state:
            self.last_split = self.split_of(<tuple>state[0])
            n = self.packer.pack_into(self.buf, <tuple>state[0], <tuple>state[1], <tuple>state[2],
                                      self.last_split.skip)
            self.last_key = self.buf[:n]
            self.last_state = state
        return self.last_key

    cdef int values(self, tuple vals, _Split split, long long *out) except -1:
        cdef int i
        if split.n_record > MAX_RECORD:
            raise WordOverflow("too many clocks for a record")
        for i in range(split.n_record):
            out[i] = word(<object>PyTuple_GET_ITEM(vals, split.record[i]))
        return 0

    def covers(self, tuple state, t, bint discrete=True) -> bool:
        """As :meth:`swa.dominance.ClockStore.covers`."""
        return self.covers_at(state, word(t), discrete)

    def add(self, tuple state, t, bint discrete=True) -> None:
        """As :meth:`swa.dominance.ClockStore.add`."""
        self.add_at(state, word(t), discrete)

    def current(self, tuple state, t) -> bool:
        """Whether ``state`` is stored at ``t`` (its record, same values, has time ``t``)."""
        return self.current_at(state, word(t))

    cdef bint covers_at(self, tuple state, long long tt, bint discrete) except -1:
        records = self.buckets.get(self.key(state))
        cdef _Split split = self.last_split
        if records is None:
            return False
        cdef long long v[MAX_RECORD]
        cdef long long a, b
        cdef const long long *r = <const long long *><const char *>records
        cdef Py_ssize_t width = 2 + split.n_record, n = len(records) // (8 * width), k
        cdef int i
        cdef bint same, below
        self.values(<tuple>state[1], split, v)
        for k in range(n):
            if r[0] <= tt:
                same = True
                below = discrete
                for i in range(split.n_record):
                    if r[2 + i] != v[i]:
                        same = False
                    if below and i < split.n_running:
                        if sub_overflow(r[0], r[2 + i], &a) or sub_overflow(tt, v[i], &b):
                            raise WordOverflow(tt)
                        if a > b:
                            below = False
                if same or below:
                    return True
            r += width
        return False

    cdef int add_at(self, tuple state, long long tt, bint discrete) except -1:
        key = self.key(state)
        cdef _Split split = self.last_split
        records = self.buckets.get(key, b"")
        cdef long long v[MAX_RECORD]
        cdef long long a, b
        cdef const long long *r = <const long long *><const char *>records
        cdef Py_ssize_t width = 2 + split.n_record, n = len(records) // (8 * width), k, kept = 0
        cdef int i
        cdef bint same, above
        self.values(<tuple>state[1], split, v)
        cdef long long *o = self.room(width * (n + 1))
        for k in range(n):
            drop = False
            if tt <= r[0]:
                same = True
                above = r[1] != 0
                for i in range(split.n_record):
                    if r[2 + i] != v[i]:
                        same = False
                    if above and i < split.n_running:
                        if sub_overflow(tt, v[i], &a) or sub_overflow(r[0], r[2 + i], &b):
                            raise WordOverflow(tt)
                        if a > b:
                            above = False
                drop = same or above
            if not drop:
                for i in range(width):
                    o[kept * width + i] = r[i]
                kept += 1
            r += width
        o[kept * width] = tt
        o[kept * width + 1] = discrete
        for i in range(split.n_record):
            o[kept * width + 2 + i] = v[i]
        self.count += 1 - (n - kept)
        self.buckets[key] = PyBytes_FromStringAndSize(<char *>o, 8 * width * (kept + 1))
        return 0

    cdef long long *room(self, Py_ssize_t words) except NULL:
        """The scratch records of :meth:`add`, with room for ``words`` int64."""
        cdef long long *grown
        if words > self.room_size:
            grown = <long long *>realloc(self.records, 2 * words * sizeof(long long))
            if grown == NULL:
                raise MemoryError()
            self.records, self.room_size = grown, 2 * words
        return self.records

    cdef bint current_at(self, tuple state, long long tt) except -1:
        records = self.buckets.get(self.key(state))
        cdef _Split split = self.last_split
        if records is None:
            return False
        cdef long long v[MAX_RECORD]
        cdef const long long *r = <const long long *><const char *>records
        cdef Py_ssize_t width = 2 + split.n_record, n = len(records) // (8 * width), k
        cdef int i
        self.values(<tuple>state[1], split, v)
        for k in range(n):
            if r[0] == tt:
                for i in range(split.n_record):
                    if r[2 + i] != v[i]:
                        break
                else:
                    return True
            r += width
        return False

    def containers(self) -> object:
        """What the store holds (for :func:`swa.memory.deep_size`)."""
        return self.buckets

    def __len__(self) -> int:
        return self.count



cdef class Stops:
    """Per process and location (a *cell*), the clocks it stops; :meth:`stop` marks those of a
    location vector (the pattern of running clocks of :meth:`swa.semantics.Semantics.running`,
    computed per state from the cells instead of kept per location vector)."""

    def __cinit__(self, sem):
        cdef Py_ssize_t p, s = 0, cell = 0, n = len(sem.processes)
        cdef Py_ssize_t n_cells = sum(len(locs) for locs in sem.location_names)
        cdef Py_ssize_t n_stop = sum(len(xs) for per_loc in sem.stopped for xs in per_loc)
        self.n_clocks, self.n_procs, self.stamp = len(sem.clocks), n, 0
        self.block = <long long *>malloc((2 * self.n_clocks + n + n_cells + n_stop + 2) * sizeof(long long))
        if self.block == NULL:
            raise MemoryError()
        self.mark = self.block
        self.pattern = <unsigned char *>(self.mark + self.n_clocks)
        self.cell_base = self.mark + 2 * self.n_clocks
        self.stop_start = self.cell_base + n
        self.stop_x = self.stop_start + n_cells + 1
        for p in range(self.n_clocks):
            self.mark[p] = 0
        for p in range(n):
            self.cell_base[p] = cell
            for xs in sem.stopped[p]:
                self.stop_start[cell] = s
                for x in xs:
                    self.stop_x[s] = x
                    s += 1
                cell += 1
        self.stop_start[cell] = s

    def __dealloc__(self):
        free(self.block)

    cdef long long stop(self, tuple locs) except -1:
        """Marks the clocks that ``locs`` stops with a new stamp, and returns it."""
        return self.stop_at(locations(locs))

    cdef long long stop_at(self, const long long *loc) noexcept:
        """:meth:`stop` for the locations ``loc[0:n_procs]``."""
        cdef Py_ssize_t p, c, k
        self.stamp += 1
        for p in range(self.n_procs):
            c = self.cell_base[p] + loc[p]
            for k in range(self.stop_start[c], self.stop_start[c + 1]):
                self.mark[self.stop_x[k]] = self.stamp
        return self.stamp


cdef object channels_after(tuple chans, tuple ops, tuple partner_ops, tuple capacity):
    """:func:`swa.semantics.channel_ops` for the operations ``ops`` of a move, then ``partner_ops`` of
    its partner (None: no partner): the channels after them, or None when one cannot happen (a push
    onto a full channel, a pop of another symbol than the head)."""
    cdef list out = list(chans)
    cdef tuple q
    cdef Py_ssize_t ch
    for edge_ops in ((ops,) if partner_ops is None else (ops, partner_ops)):
        for op in <tuple>edge_ops:
            ch = (<tuple>op)[0]
            q = <tuple>out[ch]
            if (<tuple>op)[1]:
                if PyTuple_GET_SIZE(q) >= capacity[ch]:  # a Python int: any capacity, compared exactly
                    return None
                out[ch] = q + ((<tuple>op)[2],)
            else:
                if PyTuple_GET_SIZE(q) == 0 or q[0] != (<tuple>op)[2]:
                    return None
                out[ch] = q[1:]
    return tuple(out)


cdef class Move:
    """One compiled edge of :class:`swa.semantics.CEdge`: guard ``(clock, low, high)`` and resets
    in int64 arrays (``high`` of no upper bound: the largest int64, above every value)."""

    cdef int p, target, n_guard, n_resets
    cdef long long uid
    cdef dict pairs  # per partner move's uid: the action of the handshake with it
    cdef long long *gx
    cdef long long *glo
    cdef long long *ghi
    cdef long long *rx
    cdef long long *rv
    cdef bint shared
    cdef tuple ops
    cdef object index

    def __cinit__(self, int p, edge):
        cdef int i
        self.p, self.target, self.index, self.pairs = p, edge.target, edge.index, {}
        self.n_guard, self.n_resets = len(edge.guard), len(edge.resets)
        self.gx = <long long *>malloc(max(self.n_guard, 1) * sizeof(long long))
        self.glo = <long long *>malloc(max(self.n_guard, 1) * sizeof(long long))
        self.ghi = <long long *>malloc(max(self.n_guard, 1) * sizeof(long long))
        self.rx = <long long *>malloc(max(self.n_resets, 1) * sizeof(long long))
        self.rv = <long long *>malloc(max(self.n_resets, 1) * sizeof(long long))
        if not (self.gx and self.glo and self.ghi and self.rx and self.rv):
            raise MemoryError()
        for i, (x, lo, hi) in enumerate(edge.guard):
            self.gx[i], self.glo[i] = word(x), word(lo)
            self.ghi[i] = NO_BOUND if type(hi) is float else word(hi)
        for i, (x, r) in enumerate(edge.resets):
            self.rx[i], self.rv[i] = word(x), word(r)
        self.shared = edge.resets_shared
        self.ops = edge.ops

    def __dealloc__(self):
        free(self.gx)
        free(self.glo)
        free(self.ghi)
        free(self.rx)
        free(self.rv)

    cdef inline bint enabled(self, const long long *v) noexcept:
        cdef int i
        cdef long long value
        for i in range(self.n_guard):
            value = v[self.gx[i]]
            if value < self.glo[i] or value > self.ghi[i]:
                return False
        return True


cdef tuple words(const long long *values, Py_ssize_t n):
    """``values[0:n]`` as a tuple of ints."""
    cdef tuple out = PyTuple_New(n)
    cdef Py_ssize_t i
    for i in range(n):
        v = PyLong_FromLongLong(values[i])
        Py_INCREF(v)
        PyTuple_SET_ITEM(out, i, v)
    return out


cdef tuple moved(tuple locs, Move a, Move b):
    """``locs`` with ``a``'s process (and ``b``'s, unless None) at its edge's target."""
    cdef Py_ssize_t i, n = PyTuple_GET_SIZE(locs)
    cdef tuple out = PyTuple_New(n)
    for i in range(n):
        if i == a.p:
            item = a.target
        elif b is not None and i == b.p:
            item = b.target
        else:
            item = <object>PyTuple_GET_ITEM(locs, i)
        Py_INCREF(item)
        PyTuple_SET_ITEM(out, i, item)
    return out


cdef class Successors:
    """:meth:`swa.semantics.Semantics.successors` on int64 clock values: the same successors in
    the same order (discrete ones, then the delay), as a list. Built only for a model whose
    scaled constants are int64 and whose clocks are extrapolated (:func:`successors_for`).

    What :meth:`swa.semantics.Semantics._build_config` gathers per location vector is read here
    from per-location tables (a *cell* per process and location) for each state instead: the
    location vectors of a job shop rarely come back, so tables kept per vector were built for
    almost every state (a fifth of the search's time on la01)."""

    cdef object sem
    cdef Stops stops
    cdef int n_clocks, n_procs
    cdef long long *block
    cdef long long *max_const
    cdef long long *v
    cdef long long *w
    cdef long long *loc         # per process: its location in the state being expanded
    cdef long long *cell_base   # per process: the cell of its location 0
    cdef long long *urgent      # per cell
    cdef long long *inv_start   # per cell (and one past the last): its invariant atoms inv_x, inv_c
    cdef long long *inv_x
    cdef long long *inv_c
    cdef long long *atom_start  # per cell: its event points atom_x, atom_c
    cdef long long *atom_x
    cdef long long *atom_c
    cdef tuple capacity
    cdef list local_moves       # per process, per location: [(Move, action), ...]
    cdef list send_moves        # per process, per location: [(Move, label), ...]
    cdef dict receivers         # per label: [(process, per location: [Move, ...]), ...] by process
    cdef dict running_cache

    def __cinit__(self, sem):
        cdef Py_ssize_t i, p, k, a, s, cell, n = len(sem.processes)
        cdef Py_ssize_t n_cells = sum(len(locs) for locs in sem.location_names)
        cdef Py_ssize_t n_inv = sum(len(inv) for per_loc in sem.invariant for inv in per_loc)
        cdef Py_ssize_t n_atoms = sum(len(atoms) for per_loc in sem.atoms for atoms in per_loc)
        self.sem = sem
        self.stops = Stops(sem)
        self.n_clocks = len(sem.clocks)
        self.n_procs = n
        moves = {(p, e.index): Move(p, e) for p in range(n) for e in sem.edges[p]}
        for i, m in enumerate(moves.values()):
            (<Move>m).uid = i
        self.local_moves = [[[(moves[p, e.index], ((p, e.index),)) for e in es] for es in sem.local_edges[p]]
                            for p in range(n)]
        self.send_moves = [[[(moves[p, e.index], e.label) for e in es if e.send] for es in sem.sync_edges[p]]
                           for p in range(n)]
        self.receivers = {}
        for p in range(n):
            labels = {e.label for es in sem.sync_edges[p] for e in es if not e.send}
            for label in sorted(labels):
                per_loc = [[moves[p, e.index] for e in es if not e.send and e.label == label]
                           for es in sem.sync_edges[p]]
                self.receivers.setdefault(label, []).append((p, per_loc))
        self.running_cache = {}
        self.capacity = tuple(sem.capacity)
        self.block = <long long *>malloc((3 * self.n_clocks + 2 * n + 3 * (n_cells + 1) + 2 * n_inv + 2 * n_atoms
                                          + 1) * sizeof(long long))
        if self.block == NULL:
            raise MemoryError()
        self.max_const, self.v, self.w = self.block, self.block + self.n_clocks, self.block + 2 * self.n_clocks
        self.loc = self.block + 3 * self.n_clocks
        self.cell_base = self.loc + n
        self.urgent = self.cell_base + n
        self.inv_start = self.urgent + n_cells
        self.atom_start = self.inv_start + n_cells + 1
        self.inv_x = self.atom_start + n_cells + 1
        self.inv_c = self.inv_x + n_inv
        self.atom_x = self.inv_c + n_inv
        self.atom_c = self.atom_x + n_atoms
        for i in range(self.n_clocks):
            self.max_const[i] = word(sem.max_const[i])
        cell = 0
        a = k = 0
        for p in range(n):
            self.cell_base[p] = cell
            for loc in range(len(sem.location_names[p])):
                self.urgent[cell] = bool(sem.urgent[p][loc])
                self.inv_start[cell], self.atom_start[cell] = k, a
                for x, c in sem.invariant[p][loc]:
                    self.inv_x[k], self.inv_c[k] = word(x), word(c)
                    k += 1
                for x, c in sem.atoms[p][loc]:
                    self.atom_x[a], self.atom_c[a] = word(x), word(c)
                    a += 1
                cell += 1
        self.inv_start[cell], self.atom_start[cell] = k, a

    def __dealloc__(self):
        free(self.block)

    cdef inline Py_ssize_t cell(self, tuple locs, Py_ssize_t p):
        return self.cell_base[p] + <Py_ssize_t>(<object>PyTuple_GET_ITEM(locs, p))

    def running(self, tuple locs) -> tuple:
        """As :meth:`swa.semantics.Semantics.running` (one tuple per pattern of running clocks)."""
        cdef long long stamp = self.stops.stop(locs)
        cdef Py_ssize_t i
        running = tuple([self.stops.mark[i] != stamp for i in range(self.n_clocks)])
        return self.running_cache.setdefault(running, running)

    cdef bint holds(self, tuple locs, Py_ssize_t p) except -1:
        """The invariant of ``p``'s location in ``locs`` on the values ``w``."""
        cdef Py_ssize_t c = self.cell(locs, p), k
        for k in range(self.inv_start[c], self.inv_start[c + 1]):
            if self.w[self.inv_x[k]] > self.inv_c[k]:
                return False
        return True

    cdef object fire(self, tuple state, Move a, Move b):
        """``Semantics._fire`` for the move ``a`` (and its partner ``b``, or None)."""
        cdef int i, p
        cdef bint reset = False, shared = False
        cdef Move m
        locs, vals, chans = state
        if a.ops or (b is not None and b.ops):
            chans = channels_after(chans, a.ops, None if b is None else b.ops, self.capacity)
            if chans is None:
                return None
        for i in range(self.n_clocks):
            self.w[i] = self.v[i]
        for m in ((a,) if b is None else (a, b)):
            for i in range(m.n_resets):
                self.w[m.rx[i]] = m.rv[i]
                reset = True
            shared = shared or (m.n_resets > 0 and m.shared)
        tl = moved(locs, a, b)
        if shared:
            for p in range(len(tl)):
                if not self.holds(tl, p):
                    return None
        else:
            if not self.holds(tl, a.p) or (b is not None and not self.holds(tl, b.p)):
                return None
        tv = words(self.w, self.n_clocks) if reset else vals
        return (tl, tv, chans)

    cdef object pair_action(self, Move a, Move b):
        """The action of the handshake ``a``, ``b``: one tuple per pair of edges, shared by the states
        (kept by ``a``, keyed on ``b``'s number)."""
        action = a.pairs.get(b.uid)
        if action is None:
            action = a.pairs[b.uid] = ((a.p, a.index), (b.p, b.index))
        return action

    def successors(self, tuple state) -> list:
        """Every successor ``(action, state, delay)`` of ``state``, in the order of
        :meth:`swa.semantics.Semantics.successors`."""
        cdef Py_ssize_t i, k, p, q, c
        cdef long long d, best = NO_BOUND, value, stamp
        cdef long long *mark = self.stops.mark
        cdef Move a, b
        cdef tuple locs = <tuple>state[0], vals = <tuple>state[1]
        for i in range(self.n_clocks):
            if not as_word(<object>PyTuple_GET_ITEM(vals, i), &self.v[i]):
                raise WordOverflow(vals[i])
        for p in range(self.n_procs):
            self.loc[p] = <Py_ssize_t>(<object>PyTuple_GET_ITEM(locs, p))
        out = []
        for p in range(self.n_procs):
            for entry in <list>(<list>self.local_moves[p])[self.loc[p]]:
                a = <Move>(<tuple>entry)[0]
                if a.enabled(self.v):
                    nxt = self.fire(state, a, None)
                    if nxt is not None:
                        out.append(((<tuple>entry)[1], nxt, 0))
        for p in range(self.n_procs):
            for entry in <list>(<list>self.send_moves[p])[self.loc[p]]:
                a = <Move>(<tuple>entry)[0]
                if not a.enabled(self.v):
                    continue
                for receiver in <list>self.receivers.get((<tuple>entry)[1], ()):
                    q = (<tuple>receiver)[0]
                    if q == p:
                        continue
                    for m in <list>(<list>(<tuple>receiver)[1])[self.loc[q]]:
                        b = <Move>m
                        if b.enabled(self.v):
                            nxt = self.fire(state, a, b)
                            if nxt is not None:
                                out.append((self.pair_action(a, b), nxt, 0))
        for p in range(self.n_procs):
            if self.urgent[self.cell_base[p] + self.loc[p]]:
                return out
        stamp = self.stops.stop_at(self.loc)
        for p in range(self.n_procs):
            c = self.cell_base[p] + self.loc[p]
            for k in range(self.inv_start[c], self.inv_start[c + 1]):
                if mark[self.inv_x[k]] != stamp and self.v[self.inv_x[k]] >= self.inv_c[k]:
                    return out
        for p in range(self.n_procs):
            c = self.cell_base[p] + self.loc[p]
            for k in range(self.atom_start[c], self.atom_start[c + 1]):
                if mark[self.atom_x[k]] != stamp:
                    d = self.atom_c[k] - self.v[self.atom_x[k]]
                    if 0 < d < best:
                        best = d
        if best == NO_BOUND:
            return out
        for i in range(self.n_clocks):
            value = self.v[i]
            if mark[i] != stamp:
                value = value + best if value + best <= self.max_const[i] else self.max_const[i] + 1
            self.w[i] = value
        out.append((None, (locs, words(self.w, self.n_clocks), state[2]), best))
        return out


def successors_for(sem) -> Successors | None:
    """The compiled successors of ``sem``, or None when a scaled constant or a clock's largest
    constant is not below 2**62 (or the clocks are not extrapolated): then values and sums might
    leave int64, and the pure-Python successors run."""
    constants = list(sem.max_const)
    for per_loc in sem.invariant:
        for inv in per_loc:
            constants += [c for _, c in inv]
    for edges in sem.edges:
        for e in edges:
            constants += [c for _, lo, hi in e.guard for c in (lo, hi) if type(c) is not float]
            constants += [r for _, r in e.resets]
    if any(type(c) is not int or not -2 <= c < 2**62 for c in constants):
        return None
    return Successors(sem)


def forced(tuple plan, tuple state, successors):
    """:func:`swa.reduction.forced`, compiled: the same answer (Python integers compared exactly)."""
    cdef tuple vals = <tuple>state[1]
    cdef bint hit
    everything = None
    for p, blocking, urgent in plan:
        hit = urgent
        if not hit:
            for x, c in blocking:
                if vals[x] >= c:
                    hit = True
                    break
        if hit:
            if everything is None:
                everything = list(successors(state))
            steps = []
            for s in everything:
                action = s[0]
                if action is not None:
                    for q, _ in action:
                        if q == p:
                            steps.append(s)
                            break
            if steps:
                return steps
    return everything


cdef class Bound:
    """:func:`swa.bounds.combined_bound` with the automatic (clock) bound of
    :func:`swa.bounds.automatic_bound` evaluated on int64 tables, then the other ``parts`` (the
    resource and the declared bounds: :class:`ResourceBound` and :class:`DeclaredBound` called in C,
    any other callable in Python); the same value. ``reference`` (the Python combined bound) answers
    a state whose clock values are no int64. Raises OverflowError when a table's constant is not
    below 2**62."""

    def __cinit__(self, list tables, list parts, reference):
        cdef Py_ssize_t i, k, e = 0, m = 0
        cdef Py_ssize_t n_entries = sum(len(rows) for _, _, rows in tables)
        cdef Py_ssize_t n_marks = sum(len(r[0]) for _, _, rows in tables for r in rows if type(r) is tuple)
        self.parts, self.reference = tuple(parts), reference
        self.n_tables = len(tables)
        self.proc = <long long *>malloc(max(self.n_tables, 1) * 3 * sizeof(long long))
        self.start = <long long *>malloc(max(n_entries, 1) * 3 * sizeof(long long))
        self.marks = <long long *>malloc(max(n_marks, 1) * 2 * sizeof(long long))
        if not (self.proc and self.start and self.marks):
            raise MemoryError()
        self.clock, self.base = self.proc + self.n_tables, self.proc + 2 * self.n_tables
        self.length, self.value = self.start + n_entries, self.start + 2 * n_entries
        self.row = self.marks + n_marks
        for i, (p, x, rows) in enumerate(tables):
            self.proc[i], self.clock[i], self.base[i] = p, x, e
            for r in rows:
                if type(r) is tuple:
                    self.start[e], self.length[e] = m, len(r[0])
                    for k in range(len(r[0])):
                        self.marks[m], self.row[m] = table_word(r[0][k]), table_word(r[1][k])
                        m += 1
                else:
                    self.start[e], self.value[e] = -1, table_word(r)
                e += 1

    def __dealloc__(self):
        free(self.proc)
        free(self.start)
        free(self.marks)

    cdef int tables(self, tuple state, long long *out) except -1:
        """The automatic bound's tables: 1 with their value in ``out``, 0 where it is infinite, 2 where
        a clock value is no int64 (then the Python reference answers)."""
        cdef tuple vals = <tuple>state[1]
        cdef const long long *loc = locations(<tuple>state[0])
        cdef const long long *x = valuation(vals)
        cdef Py_ssize_t t, e, lo, hi, mid
        cdef long long best = 0, d, v
        for t in range(self.n_tables):
            e = self.base[t] + loc[self.proc[t]]
            if self.start[e] < 0:
                d = self.value[e]
            else:
                if self.clock[t] >= PyTuple_GET_SIZE(vals) or x == NULL:
                    return 2
                v = x[self.clock[t]]
                lo, hi = self.start[e], self.start[e] + self.length[e]
                while lo < hi:  # bisect_left: the first mark >= v
                    mid = (lo + hi) // 2
                    if self.marks[mid] < v:
                        lo = mid + 1
                    else:
                        hi = mid
                d = self.row[lo]
            if d == NO_BOUND:
                return 0
            if d > best:
                best = d
        out[0] = best
        return 1

    def __call__(self, tuple state):
        cdef long long best
        cdef int k = self.tables(state, &best)
        if k == 2:
            return self.reference(state)
        if k == 0:
            return INFINITE
        result = best
        for part in self.parts:
            w = part_value(part, state)
            if w > result:
                result = w
        return result

    cdef int word_value(self, tuple state, long long cut, long long *out) except -1:
        """The bound of ``state`` as an int64 in ``out`` (NO_BOUND: infinite), or WordOverflow where it
        is neither (a value past int64, a Python part's float): the value of :meth:`__call__`, with the
        parts' int64 values compared in C; or, once the maximum so far reaches ``cut``, that maximum (a
        lower bound of the value, at least ``cut``, for a search that drops a state there: the rest
        cannot lower it, and no decision of the search depends on more than that it reached ``cut``)."""
        cdef long long best, v
        cdef int k = self.tables(state, &best)
        if k == 0:
            out[0] = NO_BOUND
            return 0
        result = None  # the Python maximum, once a part answers other than an int64
        if k == 2:
            result = self.reference(state)
        else:
            for part in self.parts:
                if result is None and best >= cut:
                    break
                if type(part) is ResourceBound:
                    w = (<ResourceBound>part).evaluate(state, cut if result is None else NO_BOUND)
                else:
                    w = part_value(part, state)
                if result is None:
                    if type(w) is int and as_word(w, &v):
                        if v > best:
                            best = v
                        continue
                    result = best
                if w > result:
                    result = w
            if result is None:
                out[0] = best
                return 0
        if type(result) is float and result == INFINITE:
            out[0] = NO_BOUND
            return 0
        if not as_word(result, out):
            raise WordOverflow(result)
        return 0


cdef inline object part_value(object part, tuple state):
    """The value of one part of a :class:`Bound` (a compiled bound called in C)."""
    if type(part) is ResourceBound:
        return (<ResourceBound>part).evaluate(state)
    if type(part) is DeclaredBound:
        return (<DeclaredBound>part).evaluate(state)
    return part(state)


cdef long long table_word(object v) except? -1:
    """A bound table's entry: an int below 2**62, or math.inf as NO_BOUND (else OverflowError)."""
    if v == INFINITE:
        return NO_BOUND
    if type(v) is not int or not -2**62 < v < 2**62:
        raise OverflowError("a bound table's constant is not below 2**62")
    return v


cdef class DeclaredBound:
    """:func:`swa.bounds.declared_bound`'s bound on int64 arrays: the same ``index`` (per filed process,
    per location of it, the declarations that location can switch on; ``-1`` for the unconditional
    ones), read in the same order, the same value. ``reference`` (the Python bound) answers a state
    where a clock value is no int64 or a sum leaves int64. Raises OverflowError when a constant is
    not below 2**62 (the Python bound then runs alone)."""

    cdef Py_ssize_t n_groups
    cdef object reference
    cdef long long *block
    cdef long long *group_proc   # per group: its process, -1 for the unconditional declarations
    cdef long long *group_cell   # per group: the cell of its location 0
    cdef long long *cell_start   # per cell (+1): its first entry in ``filed``
    cdef long long *filed        # declaration numbers
    cdef long long *offset       # per declaration
    cdef long long *cond_start   # per declaration (+1): its first condition, term, sum
    cdef long long *term_start
    cdef long long *sum_start
    cdef long long *cond_proc    # per condition: its process, its locations' flags, their count
    cdef long long *cond_base
    cdef long long *cond_size
    cdef long long *allow
    cdef long long *term_c       # per term: constant, clock (-1: none)
    cdef long long *term_x
    cdef long long *sum_proc     # per sum: its process and the entry of its location 0
    cdef long long *sum_base
    cdef long long *entry_c      # per entry: constant, clock (-1: none, -2: no entry)
    cdef long long *entry_x

    def __cinit__(self, tuple index, reference):
        cdef Py_ssize_t pos = 0
        numbers: dict = {}
        declarations: list = []
        group_proc, group_cell, cell_start, filed = [], [], [], []
        for p, per_location in index:
            group_proc.append(p)
            group_cell.append(len(cell_start))
            for ds in (per_location if p >= 0 else (per_location,)):
                cell_start.append(len(filed))
                for d in ds:
                    if id(d) not in numbers:
                        numbers[id(d)] = len(declarations)
                        declarations.append(d)
                    filed.append(numbers[id(d)])
        cell_start.append(len(filed))
        offset, cond_start, term_start, sum_start = [], [], [], []
        cond_proc, cond_base, cond_size, allow = [], [], [], []
        term_c, term_x, sum_proc, sum_base, entry_c, entry_x = [], [], [], [], [], []
        for rest, terms, off, sums in declarations:
            offset.append(table_word(off))
            cond_start.append(len(cond_proc))
            term_start.append(len(term_c))
            sum_start.append(len(sum_proc))
            for q, allowed in rest:
                cond_proc.append(q)
                cond_base.append(len(allow))
                size = max(allowed, default=-1) + 1
                cond_size.append(size)
                allow += [loc in allowed for loc in range(size)]
            for c, x in terms:
                term_c.append(table_word(c))
                term_x.append(-1 if x is None else x)
            for q, row in sums:
                sum_proc.append(q)
                sum_base.append(len(entry_c))
                for e in row:
                    entry_c.append(0 if e is None else table_word(e[0]))
                    entry_x.append(-2 if e is None else -1 if e[1] is None else e[1])
        cond_start.append(len(cond_proc))
        term_start.append(len(term_c))
        sum_start.append(len(sum_proc))
        arrays = (group_proc, group_cell, cell_start, filed, offset, cond_start, term_start, sum_start, cond_proc,
                  cond_base, cond_size, allow, term_c, term_x, sum_proc, sum_base, entry_c, entry_x)
        if any(v == NO_BOUND for v in offset + term_c + entry_c):
            raise OverflowError("an infinite declared constant")
        self.reference, self.n_groups = reference, len(index)
        self.block = <long long *>malloc((sum(len(a) for a in arrays) + 1) * sizeof(long long))
        if self.block == NULL:
            raise MemoryError()
        self.group_proc = self.words(group_proc, &pos)
        self.group_cell = self.words(group_cell, &pos)
        self.cell_start = self.words(cell_start, &pos)
        self.filed = self.words(filed, &pos)
        self.offset = self.words(offset, &pos)
        self.cond_start = self.words(cond_start, &pos)
        self.term_start = self.words(term_start, &pos)
        self.sum_start = self.words(sum_start, &pos)
        self.cond_proc = self.words(cond_proc, &pos)
        self.cond_base = self.words(cond_base, &pos)
        self.cond_size = self.words(cond_size, &pos)
        self.allow = self.words(allow, &pos)
        self.term_c = self.words(term_c, &pos)
        self.term_x = self.words(term_x, &pos)
        self.sum_proc = self.words(sum_proc, &pos)
        self.sum_base = self.words(sum_base, &pos)
        self.entry_c = self.words(entry_c, &pos)
        self.entry_x = self.words(entry_x, &pos)

    cdef long long *words(self, list values, Py_ssize_t *pos):
        """Copies ``values`` into the block at ``pos`` (moved past them); returns where they start."""
        cdef long long *start = self.block + pos[0]
        cdef Py_ssize_t i
        for i in range(len(values)):
            start[i] = values[i]
        pos[0] += len(values)
        return start

    def __dealloc__(self):
        free(self.block)

    cdef inline bint term(self, long long c, long long x, tuple vals, long long *out):
        """``c`` (no clock, ``x`` < 0) or ``c - vals[x]`` into ``out``; False where it leaves int64."""
        cdef long long v
        if x < 0:
            out[0] = c
            return True
        if x >= PyTuple_GET_SIZE(vals) or not as_word(<object>PyTuple_GET_ITEM(vals, x), &v):
            return False
        return not sub_overflow(c, v, out)

    cdef object evaluate(self, tuple state):
        cdef tuple locs = <tuple>state[0], vals = <tuple>state[1]
        cdef Py_ssize_t g, cell, k, d, i, loc, e
        cdef long long best = 0, top, v
        cdef bint holds
        for g in range(self.n_groups):
            cell = self.group_cell[g]
            if self.group_proc[g] >= 0:
                cell += <Py_ssize_t>(<object>PyTuple_GET_ITEM(locs, self.group_proc[g]))
            for k in range(self.cell_start[cell], self.cell_start[cell + 1]):
                d = self.filed[k]
                holds = True
                for i in range(self.cond_start[d], self.cond_start[d + 1]):
                    loc = <Py_ssize_t>(<object>PyTuple_GET_ITEM(locs, self.cond_proc[i]))
                    if loc >= self.cond_size[i] or not self.allow[self.cond_base[i] + loc]:
                        holds = False
                        break
                if not holds:
                    continue
                top = 0
                for i in range(self.term_start[d], self.term_start[d + 1]):
                    if not self.term(self.term_c[i], self.term_x[i], vals, &v):
                        return self.reference(state)
                    if v > top:
                        top = v
                for i in range(self.sum_start[d], self.sum_start[d + 1]):
                    e = self.sum_base[i] + <Py_ssize_t>(<object>PyTuple_GET_ITEM(locs, self.sum_proc[i]))
                    if self.entry_x[e] == -2:
                        continue
                    if not self.term(self.entry_c[e], self.entry_x[e], vals, &v):
                        return self.reference(state)
                    if v > 0 and add_overflow(top, v, &top):
                        return self.reference(state)
                if add_overflow(top, self.offset[d], &v):
                    return self.reference(state)
                if v > best:
                    best = v
        return best

    def __call__(self, tuple state):
        return self.evaluate(state)
