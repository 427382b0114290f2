# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True, initializedcheck=False
"""The runtime shield's decision, compiled (learn.mdp.shield, docs/shield.md).

One state at a time, in loops over the 9 cars and their pairs instead of numpy calls on arrays of a
few hundred numbers: the same arithmetic, operation for operation, as the env's own
``learn.mdp.dynamics.move``, ``step_windows`` and ``broken_windows`` (the braking continuations
and the rule verdicts on each step) and as ``learn.mdp.clearing.passes`` (the drives of a
clearing), so the verdicts are the same floats; tests/test_shield_core.py checks them against
those numpy definitions on random states and candidates, and the decisions against the ones
recorded from the numpy implementation.
"""

from libc.math cimport INFINITY, fabs

DEF NMAX = 9
DEF MODES = 3
DEF WMAX = 8
DEF HMAX = 48


cdef inline double dmin(double a, double b) nogil:
    return a if a <= b else b


cdef inline double dmax(double a, double b) nogil:
    return a if a >= b else b


cdef inline int bit_length(long long x) nogil:
    cdef int k = 0
    while x:
        x >>= 1
        k += 1
    return k


cdef class Core:
    """The layout's tables and the decision of :class:`learn.mdp.shield.Shield` on a batch."""

    cdef int n, width, m, horizon, pairs
    cdef double dt, up, down, vmax, e, scale
    cdef double[:, ::1] offset
    cdef double[::1] goal
    cdef double[:, :, :, ::1] rules
    cdef long[:, ::1] pair_of
    cdef long[:, ::1] directed_of
    cdef double[:, :, ::1] d_const, d_mover, d_stander, d_same
    cdef double[:, ::1] d_start, d_length, d_offset
    # per state: continuations, windows, verdict bits
    cdef double pos[MODES][HMAX][NMAX]
    cdef double spd[MODES][HMAX][NMAX]
    cdef bint fin[MODES][HMAX][NMAX]
    cdef bint w_live[MODES][HMAX][NMAX][WMAX]
    cdef int w_sec[MODES][HMAX][NMAX][WMAX]
    cdef double w_lo[MODES][HMAX][NMAX][WMAX]
    cdef double w_hi[MODES][HMAX][NMAX][WMAX]
    cdef double w_rel[MODES][HMAX][NMAX][WMAX]
    cdef long long bits[NMAX][MODES][NMAX][MODES]
    cdef long long moving[NMAX][MODES]
    cdef bint end_road[NMAX][MODES]
    cdef bint pass_[NMAX][MODES][NMAX][MODES]
    cdef int modes_done

    def __init__(self, layout, int horizon):
        self.n, self.width, self.m, self.horizon = layout.n_cars, layout.rules.shape[1], layout.step_sections, horizon
        if self.n > NMAX or self.m > WMAX or horizon + 1 > HMAX:
            raise ValueError(f"the compiled shield holds at most {NMAX} cars, {WMAX} sections within one step and "
                             f"{HMAX - 1} braking steps")
        self.pairs = len(layout.pairs[0])
        self.dt, self.up, self.down = layout.time_step, layout.speed_step_up, layout.speed_step_down
        self.vmax, self.e = layout.max_speed, layout.security_distance
        self.scale = 4.0 * self.n + 4
        import numpy as np
        self.offset, self.goal = np.array(layout.section_offset), np.array(layout.goal)
        self.rules = np.array(layout.rules)
        pair_of = np.full((self.n, self.n), -1, dtype=np.int_)
        a, b = layout.pairs
        pair_of[a, b] = np.arange(len(a))
        self.pair_of = pair_of
        t = layout.ordered_pairs
        directed = np.full((self.n, self.n), -1, dtype=np.int_)
        directed[t.mover, t.stander] = np.arange(len(t.mover))
        self.directed_of = directed
        self.d_const, self.d_mover = np.array(t.const), np.array(t.c_mover)  # own writable copies
        self.d_stander, self.d_same = np.array(t.c_stander), np.array(t.same)
        self.d_start, self.d_length, self.d_offset = np.array(t.start), np.array(t.length), np.array(t.stander_offset)

    # --- one state -----------------------------------------------------------------------------

    cdef void continuations(self, double[::1] p, double[::1] v, const unsigned char[::1] present,
                            const unsigned char[::1] finished, double* first, int k) nogil:
        """Mode k's next state move(s, first) (learn.mdp.dynamics.move) and its braking continuation
        (learn.mdp.shield_reference.braking), for every car (those off the road drive on; no rule sees them)."""
        cdef int c, h
        cdef double a, dv, speed
        cdef bint road, reached
        for c in range(self.n):
            road = present[c] and not finished[c]
            a = dmin(dmax(first[c], -1.0), 1.0)
            dv = a * self.up if a >= 0 else a * self.down
            if road:
                self.pos[k][0][c] = p[c] + self.dt * v[c]
                speed = v[c] + dv
                self.spd[k][0][c] = dmin(dmax(speed, 0.0), self.vmax)
            else:
                self.pos[k][0][c] = p[c]
                self.spd[k][0][c] = v[c]
            self.fin[k][0][c] = finished[c] or (road and self.pos[k][0][c] >= self.goal[c])
            reached = False
            for h in range(self.horizon):
                self.spd[k][h + 1][c] = dmax(self.spd[k][h][c] - self.down, 0.0)
                self.pos[k][h + 1][c] = self.pos[k][h][c] + self.dt * self.spd[k][h][c]
                reached = reached or self.pos[k][h + 1][c] >= self.goal[c]
                self.fin[k][h + 1][c] = self.fin[k][0][c] or (present[c] and reached)
            self.moving[c][k] = 1 if (present[c] and not self.fin[k][self.horizon][c]
                                      and self.spd[k][self.horizon][c] > 0) else 0
            self.end_road[c][k] = present[c] and not self.fin[k][self.horizon][c]

    cdef void windows(self, const unsigned char[::1] present, int k) nogil:
        """The step windows of every state of mode k's continuations: learn.mdp.dynamics.step_windows."""
        cdef int c, h, w, leg0, leg, x
        cdef double p, v, pace, enter, leave, lo, hi
        cdef bint moving, road
        for h in range(self.horizon + 1):
            for c in range(self.n):
                p, v = self.pos[k][h][c], self.spd[k][h][c]
                road = present[c] and not self.fin[k][h][c]
                leg0 = -1
                for x in range(self.width + self.m):
                    if p >= self.offset[c, x]:
                        leg0 += 1
                moving = v > 0
                pace = v if moving else 1.0
                for w in range(self.m):
                    leg = leg0 + w
                    enter, leave = self.offset[c, leg], self.offset[c, leg + 1]
                    if w == 0:
                        lo = 0.0
                    elif moving:
                        lo = (enter - p) / pace
                    else:
                        lo = INFINITY
                    hi = dmin((dmin(leave, self.goal[c]) - p) / pace, self.dt) if moving else self.dt
                    self.w_live[k][h][c][w] = road and lo < hi
                    self.w_sec[k][h][c][w] = leg if leg < self.width - 1 else self.width - 1
                    self.w_lo[k][h][c][w], self.w_hi[k][h][c][w] = lo, hi
                    self.w_rel[k][h][c][w] = p - enter

    cdef void verdicts(self, int ma, int mb) nogil:
        """Per pair of cars (a, b), a in mode ma and b in mode mb, the steps of the continuation where
        it breaks a rule, as bits (step h is bit horizon - h): learn.mdp.dynamics.broken_windows."""
        cdef int a, b, q, h, x, y
        cdef long long found
        cdef double e0, e1, ra0, ra1, rb0, rb1, g0, g1, low, va, vb
        cdef double* row
        for a in range(self.n):
            for b in range(a + 1, self.n):
                q = self.pair_of[a, b]
                found = 0
                for h in range(self.horizon + 1):
                    va, vb = self.spd[ma][h][a], self.spd[mb][h][b]
                    for x in range(self.m):
                        if not self.w_live[ma][h][a][x]:
                            continue
                        for y in range(self.m):
                            if not self.w_live[mb][h][b][y]:
                                continue
                            row = &self.rules[q, self.w_sec[ma][h][a][x], self.w_sec[mb][h][b][y], 0]
                            if not row[0] < INFINITY:
                                continue
                            e0 = dmax(self.w_lo[ma][h][a][x], self.w_lo[mb][h][b][y])
                            e1 = dmin(self.w_hi[ma][h][a][x], self.w_hi[mb][h][b][y])
                            ra0, ra1 = self.w_rel[ma][h][a][x] + va * e0, self.w_rel[ma][h][a][x] + va * e1
                            rb0, rb1 = self.w_rel[mb][h][b][y] + vb * e0, self.w_rel[mb][h][b][y] + vb * e1
                            g0 = row[0] + row[1] * ra0 + row[2] * rb0
                            g1 = row[0] + row[1] * ra1 + row[2] * rb1
                            if row[3] > 0:
                                low = 0.0 if g0 * g1 < 0 else dmin(fabs(g0), fabs(g1))
                            else:
                                low = dmin(g0, g1)
                            if e0 < e1 and low < self.e:
                                found |= (<long long> 1) << (self.horizon - h)
                self.bits[a][ma][b][mb] = found

    cdef void drives(self, int mi, int mj) nogil:
        """Whether car i's drive from its end position in mode mi passes car j standing at its end
        position in mode mj, for every ordered pair: learn.mdp.clearing.passes."""
        cdef int i, j, d, s, leg, x
        cdef double px, y, rel, lo, hi, fixed, g_lo, g_hi, low, cm
        cdef bint hit
        for i in range(self.n):
            for j in range(self.n):
                if i == j:
                    continue
                d = self.directed_of[i, j]
                px, y = self.pos[mi][self.horizon][i], self.pos[mj][self.horizon][j]
                leg = -1
                for x in range(self.width + self.m):
                    if y >= self.d_offset[d, x]:
                        leg += 1
                if leg > self.width - 1:
                    leg = self.width - 1
                rel = y - self.d_offset[d, leg]
                hit = False
                for s in range(self.width):
                    lo = dmax(px - self.d_start[d, s], 0.0)
                    hi = self.d_length[d, s]
                    if not lo < hi:
                        continue
                    fixed = self.d_const[d, s, leg] + self.d_stander[d, s, leg] * rel
                    cm = self.d_mover[d, s, leg]
                    g_lo, g_hi = fixed + cm * lo, fixed + cm * hi
                    if self.d_same[d, s, leg] > 0:
                        low = 0.0 if g_lo * g_hi < 0 else dmin(fabs(g_lo), fabs(g_hi))
                    else:
                        low = dmin(g_lo, g_hi)
                    if low < self.e:
                        hit = True
                        break
                self.pass_[i][mi][j][mj] = hit

    cdef void tables(self, int modes) nogil:
        """The verdicts and drives of every pair of the first ``modes`` modes not computed yet."""
        cdef int ma, mb
        for ma in range(modes):
            for mb in range(modes):
                if ma < self.modes_done and mb < self.modes_done:
                    continue
                self.verdicts(ma, mb)
                self.drives(ma, mb)
        self.modes_done = modes

    cdef int safety(self, int* mode) nogil:
        """Leading safe steps of a candidate's braking continuation, 0 to horizon + 1."""
        cdef long long unsafe = 0
        cdef int a, b
        for a in range(self.n):
            unsafe |= self.moving[a][mode[a]]
            for b in range(a + 1, self.n):
                unsafe |= self.bits[a][mode[a]][b][mode[b]]
        return self.horizon + 1 - bit_length(unsafe)

    cdef bint clearable(self, int* mode) nogil:
        """The standing end of a candidate's braking continuation can be cleared one car at a time:
        the relation "i waits for j" has no cycle (peel the cars that wait for nobody left)."""
        cdef int i, j
        cdef unsigned int left = 0, free
        cdef unsigned int waits[NMAX]
        for i in range(self.n):
            waits[i] = 0
            if not self.end_road[i][mode[i]]:
                continue
            left |= 1u << i
            for j in range(self.n):
                if j != i and self.end_road[j][mode[j]] and self.pass_[i][mode[i]][j][mode[j]]:
                    waits[i] |= 1u << j
        while left:
            free = 0
            for i in range(self.n):
                if (left >> i) & 1 and not (waits[i] & left):
                    free |= 1u << i
            if not free:
                return False
            left &= ~free
        return True

    # --- the batch -----------------------------------------------------------------------------

    def verdicts_of(self, double[:, ::1] position, double[:, ::1] speed, const unsigned char[:, ::1] present,
                    const unsigned char[:, ::1] finished, const float[:, ::1] own, const long[:, :, ::1] modes,
                    long[:, ::1] safety, unsigned char[:, ::1] clear):
        """The safety and clearability of candidates: state r, candidate c, car i plays mode
        ``modes[r, c, i]`` (0 ``own``, 1 full throttle, 2 full brake)."""
        cdef int r, c, i, k
        cdef double first[MODES][NMAX]
        cdef int mode[NMAX]
        for r in range(position.shape[0]):
            for i in range(self.n):
                first[0][i], first[1][i], first[2][i] = own[r, i], 1.0, -1.0
            for k in range(MODES):
                self.continuations(position[r], speed[r], present[r], finished[r], first[k], k)
                self.windows(present[r], k)
            self.modes_done = 0
            self.tables(MODES)
            for c in range(modes.shape[1]):
                for i in range(self.n):
                    mode[i] = modes[r, c, i]
                safety[r, c] = self.safety(mode)
                clear[r, c] = self.clearable(mode)

    def decide(self, double[:, ::1] position, double[:, ::1] speed, const unsigned char[:, ::1] present,
               const unsigned char[:, ::1] finished, const float[:, ::1] proposed, bint liveness,
               float[:, ::1] action, unsigned char[::1] overridden, unsigned char[::1] safe,
               unsigned char[::1] live):
        """:meth:`learn.mdp.shield.Shield.filter` on each state r (``action`` etc. are written)."""
        cdef int r
        with nogil:
            for r in range(position.shape[0]):
                self.decide_one(position[r], speed[r], present[r], finished[r], proposed[r], liveness,
                                action[r], &overridden[r], &safe[r], &live[r])

    cdef void decide_one(self, double[::1] p, double[::1] v, const unsigned char[::1] present,
                         const unsigned char[::1] finished, const float[::1] proposed, bint liveness,
                         float[::1] action, unsigned char* overridden, unsigned char* safe,
                         unsigned char* live) nogil:
        cdef int i, c, k, count
        cdef float own[NMAX]
        cdef float cand[NMAX]
        cdef double first[MODES][NMAX]
        cdef int mode[NMAX]
        cdef int over[NMAX]
        cdef bint road[NMAX]
        cdef bint alone[NMAX]
        cdef bint ok
        cdef double key, best = -INFINITY
        cdef double recoverable = 2 * (self.horizon + 1) * self.scale - self.scale / 2
        for i in range(self.n):
            own[i] = proposed[i]
            if own[i] < -1:
                own[i] = -1
            elif own[i] > 1:
                own[i] = 1
            first[0][i], first[1][i], first[2][i] = own[i], 1.0, -1.0
            road[i] = present[i] and not finished[i]
            mode[i] = 0
        self.continuations(p, v, present, finished, first[0], 0)
        self.windows(present, 0)
        self.modes_done = 0
        self.tables(1)
        safe[0] = self.safety(mode) == self.horizon + 1
        live[0] = safe[0] and (not liveness or self.clearable(mode))
        overridden[0] = not live[0]
        if live[0]:
            for i in range(self.n):
                action[i] = proposed[i]
            return
        for k in range(1, MODES):
            self.continuations(p, v, present, finished, first[k], k)
            self.windows(present, k)
        self.tables(MODES)
        for i in range(self.n):
            action[i] = -1.0  # full brake, until something better is found
        # stage 1: one car braked, one car at full throttle, all braked but one, full brake
        for c in range(3 * self.n + 1):
            for i in range(self.n):
                if c < self.n:
                    over[i] = -1 if i == c else 0
                elif c < 2 * self.n:
                    over[i] = 1 if i == c - self.n else 0
                elif c < 3 * self.n:
                    over[i] = 0 if i == c - 2 * self.n else -1
                else:
                    over[i] = -1
            key = self.attempt(over, own, road, liveness, &ok, cand)
            if c >= 2 * self.n and c < 3 * self.n:
                alone[c - 2 * self.n] = ok and road[c - 2 * self.n]
                if not road[c - 2 * self.n]:
                    key = -INFINITY  # "all braked but car j" for a car j off the road is full brake
            if key > best:
                best = key
                for i in range(self.n):
                    action[i] = cand[i]
        # stage 2: the cars that may go alone go together, the others brake
        count = 0
        for i in range(self.n):
            count += alone[i]
        if count >= 2:
            for i in range(self.n):
                over[i] = 0 if alone[i] else -1
            key = self.attempt(over, own, road, liveness, &ok, cand)
            if key > best:
                best = key
                for i in range(self.n):
                    action[i] = cand[i]
        safe[0] = best >= recoverable
        live[0] = best >= recoverable + self.scale

    cdef double attempt(self, int* over, float* own, bint* road, bint liveness, bint* ok, float* cand) nogil:
        """A candidate's key (safety, then live, then closeness; -inf when it changes nothing), its
        action in ``cand`` and whether it is live in ``ok``."""
        cdef int i, j, steps
        cdef int mode[NMAX]
        cdef float terms[8]
        cdef float change
        for i in range(self.n):
            if over[i] == -1:
                cand[i], mode[i] = -1.0, 2
            elif over[i] == 1:
                cand[i], mode[i] = 1.0, 1
            else:
                cand[i], mode[i] = own[i], 0
        # change: numpy's float32 sum over the cars (pairwise: 8 partial sums, then the rest)
        if self.n < 8:
            change = 0
            for i in range(self.n):
                change = change + (<float> fabs(cand[i] - own[i]) if road[i] else 0)
        else:
            for j in range(8):
                terms[j] = <float> fabs(cand[j] - own[j]) if road[j] else 0
            change = ((terms[0] + terms[1]) + (terms[2] + terms[3])) + ((terms[4] + terms[5]) + (terms[6] + terms[7]))
            for i in range(8, self.n):
                change = change + (<float> fabs(cand[i] - own[i]) if road[i] else 0)
        if not change > 0:
            ok[0] = False
            return -INFINITY
        steps = self.safety(mode)
        ok[0] = steps == self.horizon + 1 and (not liveness or self.clearable(mode))
        return (2 * steps + ok[0]) * self.scale - change
