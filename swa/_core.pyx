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
