"""A plan driven as motions: where each car really stands while the plan has it wait (issue 10).

The automaton has a waiting car "at" the point it waits to pass. Physically it stands on the piece
that ends there, e before the point, and the cars queued behind it e, 2e, ... before (the
automaton's queue capacity makes room for them, :mod:`traffic.geometry`): every car's motion is

    r_i(t) = min(a_i(t), h_i(t), r_j(t) - e)

where ``a_i`` drives the plan at nominal speed (standing where the plan waits), ``h_i`` keeps it
e before each point it waits at until e before it passes it, and ``j`` is the car just ahead of
it on a piece where cars queue (while both drive it; a car that has arrived constrains nobody).
The fixpoint is computed exactly (rationals); a motion that would have to jump (the construction
did not leave room) is an internal error, never a plan. Positions are path positions
(docs/traffic.md, "Semantics").
"""

from __future__ import annotations

from bisect import bisect_left
from fractions import Fraction
from operator import itemgetter

from traffic.geometry import Geometry

Motion = tuple[tuple[Fraction, Fraction], ...]


class RealizeError(Exception):
    """The plan cannot be driven as continuous motions (a bug of the construction)."""


def _value(f: Motion, t: Fraction) -> Fraction:
    """``f`` at ``t``: linear between its breakpoints, constant before the first and after the last."""
    if t <= f[0][0]:
        return f[0][1]
    k = bisect_left(f, t, 1, key=itemgetter(0))  # the first breakpoint at or after t
    if k == len(f):
        return f[-1][1]
    (t0, p0), (t1, p1) = f[k - 1], f[k]
    return p0 if p0 == p1 else p0 + (p1 - p0) * (t - t0) / (t1 - t0)


def _simplify(points: list[tuple[Fraction, Fraction]]) -> Motion:
    out: list[tuple[Fraction, Fraction]] = []
    for t, p in points:
        if out and out[-1][0] == t:
            if out[-1][1] != p:
                raise RealizeError(f"the motion jumps at t = {t}")
            continue
        if len(out) >= 2:
            (t0, p0), (t1, p1) = out[-2], out[-1]
            if (p1 - p0) * (t - t1) == (p - p1) * (t1 - t0):
                out[-1] = (t, p)
                continue
        out.append((t, p))
    return tuple(out)


def _min(f: Motion, g: Motion, lo: Fraction, hi: Fraction) -> Motion:
    """``f`` with ``min(f, g)`` on [lo, hi]; the two must agree in value at both ends or ``g`` be
    above there (a lower ``g`` at an end would make the motion jump)."""
    times = sorted({t for t, _ in f} | {t for t, _ in g if lo < t < hi} | {lo, hi})
    inside = [t for t in times if lo <= t <= hi]
    cuts = []
    for a, b in zip(inside, inside[1:], strict=False):
        da, db = _value(f, a) - _value(g, a), _value(f, b) - _value(g, b)
        if da * db < 0:
            cuts.append(a + (b - a) * da / (da - db))
    out = []
    for t in sorted(set(times) | set(cuts)):
        v = _value(f, t)
        if lo <= t <= hi:
            w = _value(g, t)
            if w < v and t in (lo, hi):
                raise RealizeError(f"no room for the queue at t = {t}")
            v = min(v, w)
        out.append((t, v))
    return _simplify(out)


def plan_motion(events, start: Fraction, done: Fraction) -> Motion:
    """The plan at nominal speed: (enter, entry position), (leave, exit position) per leg, then
    standing at the goal until ``done``; positions from the events' offsets."""
    pts = [(Fraction(0), start)]
    for enter, leave, entry, exit_ in events:
        pts += [(enter, entry), (leave, exit_)]
    pts.append((done, pts[-1][1]))
    return _simplify(sorted(set(pts)))


def realize(g: Geometry, cars, e: Fraction, speed: Fraction) -> dict[str, Motion]:
    """Motions of a plan (``cars``: :class:`traffic.plan.CarPlan`), times at nominal speed."""
    network = g.network
    starts = {c.id: c.start for c in g.scenario.cars}
    info = {}
    for car in cars:
        legs = network.routes[car.id]
        rows = []
        for leg, ev in zip(legs, car.events, strict=True):
            entry = starts[car.id] + leg.offset
            rows.append((ev.enter, ev.leave, entry, entry + leg.length))
        departs = [ev.enter for ev in car.events[1:]] + [car.done]
        info[car.id] = (legs, rows, departs)
    motions: dict[str, Motion] = {}
    for car in cars:
        legs, rows, departs = info[car.id]
        m = plan_motion(rows, starts[car.id], car.done)
        for row, depart in zip(rows, departs, strict=True):
            arrive, point = row[1], row[3]
            if depart > arrive:
                hold = ((Fraction(0), point - e), (depart - e / speed, point - e), (depart, point))
                m = _min(m, hold, Fraction(0), depart)
        motions[car.id] = m
    queues: dict[tuple[str, bool], list[tuple[Fraction, Fraction, str]]] = {}
    for car in cars:
        legs, rows, departs = info[car.id]
        for leg, row, depart in zip(legs, rows, departs, strict=True):
            queues.setdefault((leg.piece, leg.forward), []).append((depart, row[0], car.id))
    done = {car.id: car.done for car in cars}
    first = {car.id: car.events[0].enter for car in cars}
    for car, lane in g.start_lane.items():
        if lane in queues:
            queues[lane].append((first[car], Fraction(-1), car))
    windows = []
    for lane, visits in queues.items():
        if g.capacity.get(lane, 0) < 1:  # nobody stands on it
            continue
        piece = network.piece(lane[0])
        exit_ = piece.end if lane[1] else piece.start
        visits.sort()
        for (_, _, ahead), (depart, enter, me) in zip(visits, visits[1:], strict=False):
            if enter >= 0:
                shift = g.points[me][exit_] - g.points[ahead][exit_]
                windows.append((me, ahead, shift, enter, min(depart, done[ahead])))
    for _ in range(4 * len(windows) + 2):
        changed = False
        for me, ahead, shift, lo, hi in windows:
            if hi <= lo:
                continue
            behind = tuple((t, p + shift - e) for t, p in motions[ahead])
            new = _min(motions[me], behind, lo, hi)
            if new != motions[me]:
                motions[me], changed = new, True
        if not changed:
            return motions
    raise RealizeError("the queues do not settle")
