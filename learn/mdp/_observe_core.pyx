# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True, initializedcheck=False
"""The observation of appendix D and its per-car features, compiled (learn.mdp.features.observation).

One state at a time, in loops over the cars and their pairs instead of numpy calls on arrays of a
few hundred numbers: the same float operations, in the same order, as
``learn.mdp.dynamics.observe`` (the slots) followed by ``learn.mdp.features.augment`` (the cars
decoded from the float32 observation, then ``car_features``), so the numbers are the same bit for
bit; tests/test_observe_core.py checks them against those numpy definitions on random states of
both distributions.
"""

from libc.math cimport INFINITY, fabs
from libc.string cimport memset


cdef class Core:
    """The layout's tables; :meth:`observe` fills one observation row per state."""

    cdef int n, pieces, slots, legs, sections, width, pairs, size
    cdef double vmax, dt, scale, goal_max
    cdef const double[:, ::1] leg_offset, piece_offset, section_offset
    cdef const long[:, ::1] leg_piece
    cdef const double[::1] piece_length, goal, lookahead
    cdef const float[:, ::1] code
    cdef const double[:, :, :, ::1] rules
    cdef const long[::1] first, second
    # per state scratch, n each
    cdef double[::1] rel, quotient, pos, spd, ahead
    cdef long[::1] piece, slot
    cdef unsigned char[::1] road

    def __init__(self, layout, piece_offset, double scale, lookahead):
        """``layout``'s tables (``learn.mdp.layout.Layout``), ``piece_offset`` (``features._piece_offset``),
        the gap scale and the look-ahead steps of the features."""
        import numpy as np

        first, second = layout.pairs
        self.leg_offset, self.leg_piece = layout.leg_offset, np.ascontiguousarray(layout.leg_piece, np.int64)
        self.piece_length, self.piece_offset = layout.piece_lengths, piece_offset
        self.code, self.goal = np.ascontiguousarray(layout.car_code, np.float32), layout.goal
        self.section_offset, self.rules = layout.section_offset, np.ascontiguousarray(layout.rules)
        self.first, self.second = np.asarray(first, np.int64), np.asarray(second, np.int64)
        self.lookahead = lookahead
        self.n, self.legs = self.leg_offset.shape[0], self.leg_offset.shape[1]
        self.pieces, self.slots = self.piece_length.shape[0], int(layout.slots)
        self.sections, self.width, self.pairs = self.section_offset.shape[1], self.rules.shape[1], self.first.shape[0]
        if not np.isinf(layout.section_offset[:, self.width:]).all():
            raise ValueError("section offsets beyond the rules' width must be +inf pads")
        self.size = self.pieces * self.slots * 5
        self.vmax, self.dt, self.scale = float(layout.max_speed), float(layout.time_step), scale
        self.goal_max = float(np.max(layout.goal))
        self.rel, self.quotient, self.pos, self.spd, self.ahead = (np.zeros(self.n) for _ in range(5))
        self.piece, self.slot = np.zeros(self.n, np.int64), np.zeros(self.n, np.int64)
        self.road = np.zeros(self.n, np.uint8)

    def observe(self, const double[:, ::1] position, const double[:, ::1] speed,
                const unsigned char[:, ::1] present, const unsigned char[:, ::1] finished,
                bint features, float[:, ::1] out):
        """Row i of ``out``: the observation of state i, with the per-car features if ``features``."""
        cdef Py_ssize_t i
        if not (speed.shape[0] == present.shape[0] == finished.shape[0] == out.shape[0] == position.shape[0]) or (
                min(position.shape[1], speed.shape[1], present.shape[1], finished.shape[1]) < self.n
                or out.shape[1] < self.size + (5 * self.n if features else 0)):
            raise ValueError("observe: arrays of the wrong shape")
        for i in range(position.shape[0]):
            if not self._slots(position[i], speed[i], present[i], finished[i], out[i]):
                raise ValueError(f"state {i}: more cars on one piece than its {self.slots} slots")
            if features:
                self._features(out[i])

    cdef bint _slots(self, const double[::1] position, const double[::1] speed, const unsigned char[::1] present,
                     const unsigned char[::1] finished, float[::1] out) noexcept:
        """``observe``: the cars on a piece fill its first slots, front car first, ties by car order;
        false where a piece has more cars than slots."""
        cdef int car, other, k, leg, rank, base
        cdef double length
        memset(&out[0], 0, out.shape[0] * sizeof(float))
        for car in range(self.n):
            self.road[car] = present[car] and not finished[car]
            leg = -1
            for k in range(self.legs):
                if position[car] >= self.leg_offset[car, k]:
                    leg += 1
            if leg < 0:
                leg = 0
            self.rel[car] = position[car] - self.leg_offset[car, leg]
            self.piece[car] = self.leg_piece[car, leg]
            length = self.piece_length[self.piece[car]]
            self.quotient[car] = -self.rel[car] / length
        for car in range(self.n):
            if not self.road[car]:
                continue
            rank = 0
            for other in range(self.n):
                if other != car and self.road[other] and self.piece[other] == self.piece[car] and (
                        self.quotient[other] < self.quotient[car]
                        or (self.quotient[other] == self.quotient[car] and other < car)):
                    rank += 1
            if rank >= self.slots:
                return False
            self.slot[car] = rank
            base = (self.piece[car] * self.slots + rank) * 5
            out[base] = <float>(self.rel[car] / self.piece_length[self.piece[car]])
            out[base + 1] = <float>(speed[car] / self.vmax)
            out[base + 2] = self.code[car, 0]
            out[base + 3] = self.code[car, 1]
            out[base + 4] = 1.0
        return True

    cdef void _features(self, float[::1] out) noexcept:
        """``augment``: each car decoded from its float32 slot (``decode``), then ``car_features``."""
        cdef int car, p, a, b, k, j, la, lb, base
        cdef double gap, best, kt, ra, rb
        cdef int n = self.n
        for car in range(n):
            if self.road[car]:
                base = (self.piece[car] * self.slots + self.slot[car]) * 5
                self.pos[car] = (self.piece_offset[car, self.piece[car]]
                                 + <double>out[base] * self.piece_length[self.piece[car]])
                self.spd[car] = <double>out[base + 1] * self.vmax
            else:
                self.pos[car] = 0.0
                self.spd[car] = 0.0
            base = self.size + car * 5
            out[base] = 1.0 if self.road[car] else 0.0
            out[base + 1] = <float>((self.goal[car] - self.pos[car]) / self.goal_max) if self.road[car] else 0.0
        for k in range(self.lookahead.shape[0]):
            kt = self.lookahead[k] * self.dt
            for car in range(n):
                self.ahead[car] = self.pos[car] + kt * self.spd[car]
            for car in range(n):
                if not self.road[car]:
                    out[self.size + car * 5 + 2 + k] = 0.0
                    continue
                best = INFINITY
                for p in range(self.pairs):
                    a, b = self.first[p], self.second[p]
                    if a != car and b != car:
                        continue
                    gap = INFINITY
                    if (self.road[a] and not self.ahead[a] >= self.goal[a]
                            and self.road[b] and not self.ahead[b] >= self.goal[b]):
                        la = self._section(a)
                        lb = self._section(b)
                        ra = self.ahead[a] - self.section_offset[a, la]
                        rb = self.ahead[b] - self.section_offset[b, lb]
                        gap = self.rules[p, la, lb, 0] + self.rules[p, la, lb, 1] * ra + self.rules[p, la, lb, 2] * rb
                        if self.rules[p, la, lb, 3] > 0:
                            gap = fabs(gap)
                    if gap < best or gap != gap:
                        best = gap
                    if best != best:
                        break
                if best < -self.scale:
                    best = -self.scale
                elif best > self.scale:
                    best = self.scale
                out[self.size + car * 5 + 2 + k] = <float>(best / self.scale)

    cdef inline int _section(self, int car) noexcept:
        """``dynamics._leg`` on the section offsets at the look-ahead position."""
        cdef int k, leg = -1
        for k in range(self.sections):
            if self.ahead[car] >= self.section_offset[car, k]:
                leg += 1
        return leg if leg > 0 else 0
