# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True, initializedcheck=False
"""The compiled hot path of the search (docs/benchmarks.md, "Compiled core"): machine words, exact.

Every quantity is a scaled integer (:mod:`swa.semantics`) held in an ``int64``; every sum is
checked (``__builtin_*_overflow``), and a value that does not fit, or a sum that would overflow,
makes the function answer ``None`` ("not computed here"): the caller then takes the pure-Python
path, which computes in Python's exact integers. So the compiled core answers exactly what the
pure-Python reference answers, or nothing.
"""

from cpython.long cimport PyLong_AsLongLongAndOverflow
from cpython.tuple cimport PyTuple_GET_ITEM, PyTuple_GET_SIZE
from libc.stdlib cimport free, malloc


cdef extern from *:
    bint add_overflow "__builtin_add_overflow"(long long a, long long b, long long *out) nogil
    bint sub_overflow "__builtin_sub_overflow"(long long a, long long b, long long *out) nogil


cdef inline bint as_word(object v, long long *out):
    """``v`` (a Python int) as an int64; False when it is no int or does not fit."""
    cdef int overflow = 0
    if type(v) is not int:
        return False
    out[0] = PyLong_AsLongLongAndOverflow(v, &overflow)
    return overflow == 0


cdef class ResourcePlan:
    """One location vector's plan of :func:`swa.bounds.resource_bound`, in int64 arrays.

    ``specs``: per process slot, its dwell spec ``((clock, c_min), ...)``; ``per_resource``: per
    resource, its entries ``(slot, held, s, head, tail)`` sorted by tail, descending. Raises
    OverflowError when a constant is no int64 (then the plan stays in Python)."""

    cdef int n_slots, n_spec, n_res, n_entries
    cdef long long *spec_x
    cdef long long *spec_c
    cdef int *spec_end
    cdef int *res_end
    cdef long long *entry
    cdef long long *rests
    cdef long long *jobs

    def __cinit__(self, tuple specs, tuple per_resource):
        cdef long long w
        cdef int i = 0, k
        self.n_slots = len(specs)
        self.n_spec = sum(len(s) for s in specs)
        self.n_res = len(per_resource)
        self.n_entries = sum(len(es) for es in per_resource)
        self.spec_x = <long long *>malloc(max(self.n_spec, 1) * sizeof(long long))
        self.spec_c = <long long *>malloc(max(self.n_spec, 1) * sizeof(long long))
        self.spec_end = <int *>malloc(max(self.n_slots, 1) * sizeof(int))
        self.res_end = <int *>malloc(max(self.n_res, 1) * sizeof(int))
        self.entry = <long long *>malloc(max(self.n_entries, 1) * 5 * sizeof(long long))
        self.rests = <long long *>malloc(max(self.n_slots, 1) * sizeof(long long))
        self.jobs = <long long *>malloc(max(self.n_entries, 1) * 3 * sizeof(long long))
        if not (self.spec_x and self.spec_c and self.spec_end and self.res_end and self.entry and self.rests
                and self.jobs):
            raise MemoryError()
        for k, spec in enumerate(specs):
            for x, c in spec:
                if not (as_word(x, &self.spec_x[i]) and as_word(c, &self.spec_c[i])):
                    raise OverflowError("a dwell constant is no int64")
                i += 1
            self.spec_end[k] = i
        i = 0
        for k, entries in enumerate(per_resource):
            for e in entries:
                for f in range(5):
                    v = e[f]
                    if f == 1:
                        v = int(bool(v))
                    if not as_word(v, &w):
                        raise OverflowError("a resource constant is no int64")
                    self.entry[5 * i + f] = w
                i += 1
            self.res_end[k] = i

    def __dealloc__(self):
        free(self.spec_x)
        free(self.spec_c)
        free(self.spec_end)
        free(self.res_end)
        free(self.entry)
        free(self.rests)
        free(self.jobs)

    def value(self, tuple vals):
        """The bound of the state with clock values ``vals`` (as the Python loop computes it), or
        None when a value or a sum leaves int64."""
        cdef int k, i = 0, r, e, a, b, n_jobs
        cdef long long v, rest, d, s, h, total, best = 0, f
        cdef long long *ent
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
        e = 0
        for r in range(self.n_res):
            n_jobs = 0
            while e < self.res_end[r]:
                ent = &self.entry[5 * e]
                s = ent[2]
                if ent[1]:
                    if add_overflow(s, self.rests[ent[0]], &s):
                        return None
                    if s > 0:
                        self.jobs[3 * n_jobs] = 0
                        self.jobs[3 * n_jobs + 1] = s
                        self.jobs[3 * n_jobs + 2] = ent[4]
                        n_jobs += 1
                elif s > 0:
                    if add_overflow(self.rests[ent[0]], ent[3], &h):
                        return None
                    self.jobs[3 * n_jobs] = h
                    self.jobs[3 * n_jobs + 1] = s
                    self.jobs[3 * n_jobs + 2] = ent[4]
                    n_jobs += 1
                e += 1
            for a in range(n_jobs):
                h = self.jobs[3 * a]
                total = 0
                for b in range(n_jobs):
                    if self.jobs[3 * b] >= h:
                        if add_overflow(total, self.jobs[3 * b + 1], &total):
                            return None
                        if add_overflow(h, total, &f) or add_overflow(f, self.jobs[3 * b + 2], &f):
                            return None
                        if f > best:
                            best = f
        return best


class WordOverflow(ArithmeticError):
    """A time or a clock value left the machine words of a compiled store: the search is run again
    on the pure-Python engine (:func:`swa.check.check`)."""


cdef inline int width_of(long long top):
    """Bytes for the unsigned values 0..top."""
    if top < 0x100:
        return 1
    if top < 0x10000:
        return 2
    if top < 0x100000000:
        return 4
    return 8


cdef inline void put(unsigned char *buf, Py_ssize_t *pos, unsigned long long v, int w):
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

    cdef int wl, wv, wc
    cdef long long top_l, top_v, top_c
    cdef Py_ssize_t size

    def __cinit__(self, long long top_location, long long top_value, long long top_symbol, int n_locs,
                  int n_clocks, tuple capacity):
        self.top_l, self.top_v, self.top_c = top_location, top_value, top_symbol
        self.wl, self.wv, self.wc = width_of(top_location), width_of(top_value), width_of(top_symbol)
        self.size = n_locs * self.wl + n_clocks * self.wv + sum(1 + c for c in capacity) * self.wc

    cdef Py_ssize_t pack_into(self, unsigned char *buf, tuple locs, tuple vals, tuple chans,
                              long long *skip) except -1:
        """Write the key (clock ``i`` left out where ``skip[i]``, if given); returns its length."""
        cdef Py_ssize_t pos = 0, i
        cdef long long v
        for i in range(PyTuple_GET_SIZE(locs)):
            put(buf, &pos, word(<object>PyTuple_GET_ITEM(locs, i)), self.wl)
        for i in range(PyTuple_GET_SIZE(vals)):
            if skip != NULL and skip[i]:
                continue
            v = word(<object>PyTuple_GET_ITEM(vals, i))
            if v < 0 or v > self.top_v:
                raise WordOverflow(v)
            put(buf, &pos, v, self.wv)
        for q in chans:
            put(buf, &pos, len(q), self.wc)
            for sym in q:
                put(buf, &pos, word(sym), self.wc)
        return pos

    def pack(self, tuple state) -> bytes:
        """The key of ``state``."""
        cdef unsigned char *buf = <unsigned char *>malloc(self.size + 1)
        if buf == NULL:
            raise MemoryError()
        try:
            n = self.pack_into(buf, <tuple>state[0], <tuple>state[1], <tuple>state[2], NULL)
            return buf[:n]
        finally:
            free(buf)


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

    cdef Packer packer
    cdef dict times
    cdef public str relation

    def __cinit__(self, Packer packer):
        self.packer = packer
        self.times = {}
        self.relation = "time"

    def covers(self, tuple state, t, bint discrete=True) -> bool:
        old = self.times.get(self.packer.pack(state))
        return old is not None and old <= t

    def add(self, tuple state, t, bint discrete=True) -> None:
        self.times[self.packer.pack(state)] = t

    def current(self, tuple state, t) -> bool:
        return self.times.get(self.packer.pack(state)) == t

    def containers(self) -> object:
        """What the store holds (for :func:`swa.memory.deep_size`)."""
        return self.times

    def __len__(self) -> int:
        return len(self.times)


cdef class _Split:
    """Per location vector: which clocks go into the bucket key (stopped, used) and which into the
    records (running and used first, then the unused ones)."""

    cdef long long *skip
    cdef Py_ssize_t *record
    cdef int n_running, n_record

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


cdef class ClockStore:
    """:class:`swa.dominance.ClockStore` on packed keys: per bucket (locations, channels, stopped
    used clocks, packed) one ``bytes`` of int64 records ``(t, discrete, running used clock values,
    unused clock values)``; a record's start times are ``t - value``. The same Pareto fronts, so the
    same decisions and counts; a time outside int64 raises WordOverflow."""

    cdef object sem
    cdef frozenset used
    cdef Packer packer
    cdef dict buckets
    cdef dict splits
    cdef Py_ssize_t count
    cdef public str relation
    cdef unsigned char *buf

    def __cinit__(self, sem, frozenset used, Packer packer):
        self.sem = sem
        self.used = used
        self.packer = packer
        self.buckets = {}
        self.splits = {}
        self.count = 0
        self.relation = "clock"
        self.buf = <unsigned char *>malloc(packer.size + 1)
        if self.buf == NULL:
            raise MemoryError()

    def __dealloc__(self):
        free(self.buf)

    cdef _Split split_of(self, tuple locs):
        split = self.splits.get(locs)
        if split is None:
            running = self.sem._config(locs).running
            n = len(running)
            split = _Split(n, [i for i in range(n) if not running[i] and i in self.used],
                           [i for i in range(n) if running[i] and i in self.used],
                           [i for i in range(n) if i not in self.used])
            self.splits[locs] = split
        return <_Split>split

    cdef bytes key(self, tuple state, _Split split):
        n = self.packer.pack_into(self.buf, <tuple>state[0], <tuple>state[1], <tuple>state[2], split.skip)
        return self.buf[:n]

    cdef int values(self, tuple vals, _Split split, long long *out) except -1:
        cdef int i
        if split.n_record > MAX_RECORD:
            raise WordOverflow("too many clocks for a record")
        for i in range(split.n_record):
            out[i] = word(<object>PyTuple_GET_ITEM(vals, split.record[i]))
        return 0

    def covers(self, tuple state, t, bint discrete=True) -> bool:
        """As :meth:`swa.dominance.ClockStore.covers`."""
        cdef _Split split = self.split_of(<tuple>state[0])
        records = self.buckets.get(self.key(state, split))
        if records is None:
            return False
        cdef long long v[MAX_RECORD]
        cdef long long tt = word(t), a, b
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
                            raise WordOverflow(t)
                        if a > b:
                            below = False
                if same or below:
                    return True
            r += width
        return False

    def add(self, tuple state, t, bint discrete=True) -> None:
        """As :meth:`swa.dominance.ClockStore.add`."""
        cdef _Split split = self.split_of(<tuple>state[0])
        key = self.key(state, split)
        records = self.buckets.get(key, b"")
        cdef long long v[MAX_RECORD]
        cdef long long tt = word(t), a, b
        cdef const long long *r = <const long long *><const char *>records
        cdef Py_ssize_t width = 2 + split.n_record, n = len(records) // (8 * width), k, kept = 0
        cdef int i
        cdef bint same, above
        self.values(<tuple>state[1], split, v)
        out = bytearray(8 * width * (n + 1))
        cdef long long *o = <long long *><char *>out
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
                            raise WordOverflow(t)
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
        self.buckets[key] = bytes(out[:8 * width * (kept + 1)])

    def current(self, tuple state, t) -> bool:
        """Whether ``state`` is stored at ``t`` (its record, same values, has time ``t``)."""
        cdef _Split split = self.split_of(<tuple>state[0])
        records = self.buckets.get(self.key(state, split))
        if records is None:
            return False
        cdef long long v[MAX_RECORD]
        cdef long long tt = word(t)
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
