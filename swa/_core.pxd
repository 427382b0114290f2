# The compiled core's classes that swa._search calls in C (swa/_core.pyx holds their code).

cdef extern from *:
    """
    #define SWA_NO_BOUND 0x7FFFFFFFFFFFFFFFLL

    /* v (a Python int, exactly) as an int64: 0 when it is no int or does not fit; one digit read
       directly (the values of a state are small ints), PyLong_AsLongLongAndOverflow for the rest. */
    static inline int swa_as_word(PyObject *v, long long *out) {
        int overflow = 0;
        if (!PyLong_CheckExact(v)) return 0;
    #if PY_VERSION_HEX >= 0x030C0000
        if (PyUnstable_Long_IsCompact((PyLongObject *)v)) {
            *out = (long long)PyUnstable_Long_CompactValue((PyLongObject *)v);
            return 1;
        }
    #else
        switch (Py_SIZE(v)) {
            case 0: *out = 0; return 1;
            case 1: *out = (long long)((PyLongObject *)v)->ob_digit[0]; return 1;
            case -1: *out = -(long long)((PyLongObject *)v)->ob_digit[0]; return 1;
        }
    #endif
        *out = PyLong_AsLongLongAndOverflow(v, &overflow);
        return overflow == 0;
    }
    """
    const long long NO_BOUND "SWA_NO_BOUND"  # the largest int64: no upper bound, or an infinite bound
    bint as_word "swa_as_word"(object v, long long *out)  # v as an int64; False: no int, or past int64

cdef class Packer:
    cdef int wl, wv, wc
    cdef long long top_l, top_v, top_c
    cdef Py_ssize_t size, n_locs, n_clocks, n_chans
    cdef unsigned char *scratch  # a key being packed by key_of

    cdef Py_ssize_t pack_into(self, unsigned char *buf, tuple locs, tuple vals, tuple chans,
                              long long *skip) except -1
    cdef bytes key_of(self, tuple state)
    cdef tuple state_of(self, bytes key)


cdef class TimeStore:
    cdef Packer packer
    cdef dict times
    cdef public str relation
    cdef object last_state  # as in ClockStore.key: the last state asked about, and its key
    cdef bytes last_key

    cdef bytes key(self, tuple state)
    cdef bint covers_at(self, tuple state, long long t) except -1
    cdef int add_at(self, tuple state, long long t) except -1
    cdef bint current_at(self, tuple state, long long t) except -1


cdef class _Split:
    cdef long long *skip
    cdef Py_ssize_t *record
    cdef int n_running, n_record


cdef class Stops:
    cdef Py_ssize_t n_clocks, n_procs
    cdef long long stamp
    cdef long long *block
    cdef long long *mark        # per clock: the stamp of the last location vector that stops it
    cdef long long *cell_base   # per process: the cell of its location 0
    cdef long long *stop_start  # per cell (and one past the last): the clocks it stops, stop_x
    cdef long long *stop_x
    cdef unsigned char *pattern  # per clock: scratch for a pattern of running clocks

    cdef long long stop(self, tuple locs) except -1
    cdef long long stop_at(self, const long long *loc) noexcept


cdef class ClockStore:
    cdef Stops stops
    cdef frozenset used
    cdef Packer packer
    cdef dict buckets
    cdef dict by_running
    cdef list recent  # per slot (the pattern's hash, modulo): the last (pattern, split) there, or None
    cdef unsigned long long recent_hash[256]
    cdef Py_ssize_t count
    cdef public str relation
    cdef unsigned char *buf
    cdef long long *records  # scratch of add: the bucket's records after it
    cdef Py_ssize_t room_size
    cdef object last_state  # the state of the last call, held (so ``is`` is its identity), its split and key
    cdef _Split last_split
    cdef bytes last_key

    cdef _Split split_of(self, tuple locs)
    cdef bytes key(self, tuple state)
    cdef int values(self, tuple vals, _Split split, long long *out) except -1
    cdef bint covers_at(self, tuple state, long long tt, bint discrete) except -1
    cdef int add_at(self, tuple state, long long tt, bint discrete) except -1
    cdef long long *room(self, Py_ssize_t words) except NULL
    cdef bint current_at(self, tuple state, long long tt) except -1


cdef class Bound:
    cdef int n_tables
    cdef long long *proc
    cdef long long *clock
    cdef long long *base
    cdef long long *start
    cdef long long *length
    cdef long long *value
    cdef long long *marks
    cdef long long *row
    cdef tuple parts
    cdef object reference

    cdef int tables(self, tuple state, long long *out) except -1
    cdef int word_value(self, tuple state, long long cut, long long *out) except -1
