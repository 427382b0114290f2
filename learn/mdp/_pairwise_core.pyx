# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True, initializedcheck=False
"""The per-car network's inputs compiled (learn.mdp.pairwise.from_observation).

One observation at a time, in loops over the cars and their pairs: the cars decoded from the
float32 observation as ``learn.mdp.features.decode`` does, then the same float operations, in the
same order, as ``learn.mdp.pairwise.pairwise_inputs`` (``learn.mdp.dynamics.move`` for the
continuations, ``pair_gaps`` for their gaps), so the numbers are the same bit for bit;
tests/test_pairwise.py checks them against the numpy definitions.
"""

from libc.math cimport INFINITY, NAN, fabs


cdef inline double _least(double a, double b) noexcept:
    """``np.minimum``: NaN if either is."""
    if a != a or b != b:
        return NAN
    return a if a < b else b


cdef class Core:
    """The layout's tables; :meth:`inputs` fills the own and pair numbers of each observation."""

    cdef int n, pieces, slots, sections, width, pairs, size, horizon, combos, fulls, rows, columns
    cdef int own_size, pair_size
    cdef double vmax, dt, up, down, scale, goal_max, security
    # the ordered pairs (a, b) then (b, a) of ``Layout.ordered_pairs``, for ``clearing.passes``
    cdef const double[:, :, ::1] o_const, o_mover, o_stander, o_same
    cdef const double[:, ::1] o_start, o_length, o_offset
    cdef const long[::1] o_first, o_second
    cdef unsigned char[:, ::1] waits  # (2 * pairs, 2): now, where the braking continuation ends
    cdef const double[:, ::1] piece_offset, section_offset
    cdef const double[::1] piece_length, goal
    cdef const float[:, ::1] code
    cdef const double[:, :, :, ::1] rules
    cdef const long[::1] first, second, full
    cdef const double[:, ::1] actions
    # per observation scratch: the continuations (pairwise._continuations) and the gaps (_gap_rows)
    cdef double[:, ::1] pos, spd
    cdef unsigned char[:, ::1] road
    cdef double[:, ::1] gaps

    def __init__(self, layout, piece_offset, double scale, int horizon, actions, full, int own_size,
                 int pair_size):
        """``layout``'s tables, ``piece_offset`` (``features._piece_offset``), the gap scale, the
        braking steps (``shield_reference.brake_horizon``), the (action of i, action of j)
        combinations (``pairwise.COMBOS``, each +1 or -1), the full-throttle steps
        (``pairwise.FULL``, increasing, from 2) and the sizes of the own and pair rows."""
        import numpy as np

        first, second = layout.pairs
        self.piece_length, self.piece_offset = layout.piece_lengths, piece_offset
        self.code, self.goal = np.ascontiguousarray(layout.car_code, np.float32), layout.goal
        self.section_offset, self.rules = layout.section_offset, np.ascontiguousarray(layout.rules)
        self.first, self.second = np.asarray(first, np.int64), np.asarray(second, np.int64)
        self.actions, self.full = np.ascontiguousarray(actions, np.float64), np.asarray(full, np.int64)
        if not set(np.ravel(actions)) <= {1.0, -1.0} or not (np.diff(full) > 0).all() or min(full) < 2:
            raise ValueError("the look-ahead actions must be +1 or -1, the full-throttle steps increasing from 2")
        self.n, self.pieces, self.slots = layout.n_cars, self.piece_length.shape[0], int(layout.slots)
        self.sections, self.width, self.pairs = self.section_offset.shape[1], self.rules.shape[1], self.first.shape[0]
        if not np.isinf(layout.section_offset[:, self.width:]).all():
            raise ValueError("section offsets beyond the rules' width must be +inf pads")
        self.size = self.pieces * self.slots * 5
        self.horizon, self.combos, self.fulls = horizon, self.actions.shape[0], self.full.shape[0]
        self.rows = 1 + 2 * (horizon + 1) + self.fulls
        self.columns = 1 + 2 * self.combos * (horizon + 1) + self.fulls
        self.own_size, self.pair_size = own_size, pair_size
        if pair_size != 10 + 2 * self.combos + self.fulls or own_size != 4:
            raise ValueError("inputs: row sizes that do not fit the combinations and steps")
        self.vmax, self.dt, self.scale = float(layout.max_speed), float(layout.time_step), scale
        self.up, self.down = float(layout.speed_step_up), float(layout.speed_step_down)
        self.goal_max = float(np.max(layout.goal))
        self.pos, self.spd = np.zeros((self.rows, self.n)), np.zeros((self.rows, self.n))
        self.road = np.zeros((self.rows, self.n), np.uint8)
        self.gaps = np.zeros((self.pairs, self.columns))
        t = layout.ordered_pairs
        self.o_const, self.o_mover, self.o_stander, self.o_same = (np.ascontiguousarray(x, np.float64) for x in (
            t.const, t.c_mover, t.c_stander, t.same))
        self.o_start, self.o_length = np.ascontiguousarray(t.start), np.ascontiguousarray(t.length)
        self.o_offset = np.ascontiguousarray(t.stander_offset)
        self.o_first, self.o_second = np.asarray(t.mover, np.int64), np.asarray(t.stander, np.int64)
        if not (np.array_equal(t.mover[:self.pairs], first) and np.array_equal(t.stander[:self.pairs], second)):
            raise ValueError("ordered pairs: expected the pairs i < j first, then swapped")
        self.security = float(layout.security_distance)
        self.waits = np.zeros((2 * self.pairs, 2), np.uint8)

    def inputs(self, const float[:, ::1] obs, float[:, ::1] own, float[:, ::1] pair):
        """Row i of ``own`` (n * 4) and ``pair`` (n * n * PAIR): the inputs of observation i."""
        cdef Py_ssize_t i
        if not (obs.shape[0] == own.shape[0] == pair.shape[0]) or obs.shape[1] < self.size or (
                own.shape[1] != self.n * self.own_size or pair.shape[1] != self.n * self.n * self.pair_size):
            raise ValueError("inputs: arrays of the wrong shape")
        for i in range(obs.shape[0]):
            self._decode(obs[i])
            self._continue()
            self._gaps()
            self._waits()
            self._write(own[i], pair[i])

    cdef void _decode(self, const float[::1] obs) noexcept:
        """``features.decode``: a filled slot whose code is a car's puts that car on the road."""
        cdef int piece, slot, car, base, found
        for car in range(self.n):
            self.road[0, car] = 0
            self.pos[0, car] = 0.0
            self.spd[0, car] = 0.0
        for piece in range(self.pieces):
            for slot in range(self.slots):
                base = (piece * self.slots + slot) * 5
                if obs[base + 4] != 1.0:
                    continue
                found = -1
                for car in range(self.n):
                    if obs[base + 2] == self.code[car, 0] and obs[base + 3] == self.code[car, 1]:
                        found = car
                        break
                if found < 0:
                    continue
                self.road[0, found] = 1
                self.pos[0, found] = self.piece_offset[found, piece] + <double>obs[base] * self.piece_length[piece]
                self.spd[0, found] = <double>obs[base + 1] * self.vmax

    cdef void _move(self, int prev, int row, double action) noexcept:
        """``dynamics.move`` of every car by ``action`` (+1 or -1) from state ``prev`` into ``row``."""
        cdef int car
        cdef double speed, dv = action * self.up if action >= 0 else action * self.down
        for car in range(self.n):
            if self.road[prev, car]:
                self.pos[row, car] = self.pos[prev, car] + self.dt * self.spd[prev, car]
                speed = self.spd[prev, car] + dv
                if speed < 0.0:
                    speed = 0.0
                if speed > self.vmax:
                    speed = self.vmax
                self.spd[row, car] = speed
                self.road[row, car] = not self.pos[row, car] >= self.goal[car]
            else:
                self.pos[row, car] = self.pos[prev, car]
                self.spd[row, car] = self.spd[prev, car]
                self.road[row, car] = 0

    cdef void _continue(self) noexcept:
        """``pairwise._continuations``."""
        cdef int side, k, row = 1, m = 0, step, full_row
        for side in range(2):
            self._move(0, row, 1.0 if side == 0 else -1.0)
            row += 1
            for k in range(self.horizon):
                self._move(row - 1, row, -1.0)
                row += 1
        full_row = 1
        for step in range(2, self.full[self.fulls - 1] + 1):
            self._move(full_row, row, 1.0)
            full_row = row
            if step == self.full[m]:
                row += 1
                m += 1

    cdef inline int _row(self, double action, int k) noexcept:
        """``pairwise._row``."""
        return k if action > 0 else self.horizon + 1 + k

    cdef void _gaps(self) noexcept:
        """``pair_gaps`` of every pair for each of ``pairwise._gap_rows``."""
        cdef int p, c, k, m, col, looks = self.combos * (self.horizon + 1)
        for p in range(self.pairs):
            self.gaps[p, 0] = self._gap(p, 0, 0)
            col = 1
            for c in range(self.combos):
                for k in range(1, self.horizon + 2):
                    self.gaps[p, col] = self._gap(p, self._row(self.actions[c, 0], k),
                                                  self._row(self.actions[c, 1], k))
                    self.gaps[p, col + looks] = self._gap(p, self._row(self.actions[c, 1], k),
                                                          self._row(self.actions[c, 0], k))
                    col += 1
            for m in range(self.fulls):
                self.gaps[p, 1 + 2 * looks + m] = self._gap(p, 2 * self.horizon + 3 + m, 2 * self.horizon + 3 + m)

    cdef void _waits(self) noexcept:
        """``clearing.passes`` of every ordered pair now and where the braking continuation ends
        (there only where both stand on the road)."""
        cdef int d, end = self._row(-1.0, self.horizon + 1), mover, stander
        for d in range(2 * self.pairs):
            mover, stander = self.o_first[d], self.o_second[d]
            self.waits[d, 0] = self._passes(d, self.pos[0, mover], self.pos[0, stander])
            self.waits[d, 1] = (self.road[end, mover] and self.road[end, stander]
                                and self._passes(d, self.pos[end, mover], self.pos[end, stander]))

    cdef bint _passes(self, int d, double x, double y) noexcept:
        """``clearing.passes`` of ordered pair ``d``: its mover driving from ``x`` to its goal
        breaks a rule with its stander standing at ``y``."""
        cdef int k, s, leg = -1, width = self.o_start.shape[1]
        cdef double rel, lo, hi, fixed, c, g_lo, g_hi, low
        for k in range(self.o_offset.shape[1]):
            if y >= self.o_offset[d, k]:
                leg += 1
        if leg > width - 1:
            leg = width - 1
        rel = y - self.o_offset[d, leg]
        for s in range(width):
            lo = x - self.o_start[d, s]
            if lo < 0.0:
                lo = 0.0
            hi = self.o_length[d, s]
            fixed = self.o_const[d, s, leg] + self.o_stander[d, s, leg] * rel
            c = self.o_mover[d, s, leg]
            g_lo = fixed + c * lo
            g_hi = fixed + c * hi
            if self.o_same[d, s, leg] > 0:
                low = 0.0 if g_lo * g_hi < 0 else _least(fabs(g_lo), fabs(g_hi))
            else:
                low = _least(g_lo, g_hi)
            if lo < hi and low < self.security:
                return True
        return False

    cdef double _gap(self, int p, int row_a, int row_b) noexcept:
        """The gap of pair ``p`` with its first car in continuation ``row_a``, its second in ``row_b``."""
        cdef int a = self.first[p], b = self.second[p], la, lb
        cdef double ra, rb, gap
        if not (self.road[row_a, a] and self.road[row_b, b]):
            return INFINITY
        la = self._section(a, self.pos[row_a, a])
        lb = self._section(b, self.pos[row_b, b])
        ra = self.pos[row_a, a] - self.section_offset[a, la]
        rb = self.pos[row_b, b] - self.section_offset[b, lb]
        gap = self.rules[p, la, lb, 0] + self.rules[p, la, lb, 1] * ra + self.rules[p, la, lb, 2] * rb
        return fabs(gap) if self.rules[p, la, lb, 3] > 0 else gap

    cdef inline int _section(self, int car, double position) noexcept:
        """``dynamics._leg`` on the section offsets."""
        cdef int k, leg = -1
        for k in range(self.sections):
            if position >= self.section_offset[car, k]:
                leg += 1
        return leg if leg > 0 else 0

    cdef inline float _scaled(self, double gap, double scale) noexcept:
        if gap < -scale:
            gap = -scale
        elif gap > scale:
            gap = scale
        return <float>(gap / scale)

    cdef void _write(self, float[::1] own, float[::1] pair) noexcept:
        """``pairwise_inputs``'s rows from the decoded state and the gaps."""
        cdef int car, p, side, i, j, c, k, m, base, start, related, mine, theirs, h = self.horizon + 1
        cdef int looks = self.combos * h
        cdef double goal_max = self.goal_max, least
        for car in range(self.n):
            base = car * self.own_size
            if self.road[0, car]:
                own[base] = 1.0
                own[base + 1] = <float>((self.goal[car] - self.pos[0, car]) / goal_max)
                own[base + 2] = <float>(self.spd[0, car] / self.vmax)
                own[base + 3] = <float>(self.pos[0, car] / self.goal[car])
            else:
                own[base] = own[base + 1] = own[base + 2] = own[base + 3] = 0.0
        for i in range(self.n * self.n * self.pair_size):
            pair[i] = 0.0
        for p in range(self.pairs):
            related = (self.waits[p, 0] or self.waits[p, 1] or self.waits[self.pairs + p, 0]
                       or self.waits[self.pairs + p, 1])
            for c in range(self.columns):
                if fabs(self.gaps[p, c]) != INFINITY and self.gaps[p, c] == self.gaps[p, c]:
                    related = 1
                    break
            for side in range(2):
                i = self.first[p] if side == 0 else self.second[p]
                j = self.second[p] if side == 0 else self.first[p]
                if not (self.road[0, i] and self.road[0, j]):
                    continue
                base = (i * self.n + j) * self.pair_size
                pair[base] = 1.0 if related else 0.0
                pair[base + 1] = <float>(self.spd[0, j] / self.vmax)
                pair[base + 2] = <float>((self.goal[j] - self.pos[0, j]) / goal_max)
                pair[base + 3] = 1.0 if i < j else 0.0
                pair[base + 4] = self._scaled(self.gaps[p, 0], self.scale)
                pair[base + 5] = self._scaled(self.gaps[p, 0], 4 * self.scale)
                for c in range(self.combos):
                    start = 1 + side * looks + c * h
                    least = self.gaps[p, start]
                    for k in range(1, h):
                        if self.gaps[p, start + k] < least or self.gaps[p, start + k] != self.gaps[p, start + k]:
                            least = self.gaps[p, start + k]
                    pair[base + 6 + 2 * c] = self._scaled(self.gaps[p, start], self.scale)
                    pair[base + 7 + 2 * c] = self._scaled(least, self.scale)
                for m in range(self.fulls):
                    pair[base + 6 + 2 * self.combos + m] = self._scaled(self.gaps[p, 1 + 2 * looks + m], self.scale)
                mine, theirs = p + side * self.pairs, p + (1 - side) * self.pairs  # i waits for j, j for i
                base += 6 + 2 * self.combos + self.fulls
                pair[base] = self.waits[mine, 0]
                pair[base + 1] = self.waits[theirs, 0]
                pair[base + 2] = self.waits[mine, 1]
                pair[base + 3] = self.waits[theirs, 1]
