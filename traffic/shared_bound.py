"""A lower bound over many cars at once: the lanes, points and chains of two-way stretches that several
cars still have to pass, as one-machine problems with heads and tails, and each car's route through
them against the cars it meets there (issue 22, "stronger bounds for resources shared by many
processes"; docs/traffic.md, "What limits the size").

Given to the plan search as an admissible bound (``swa.check(..., bound=)``, with the gridlock test:
:func:`traffic.plan.find_plan`), in the engine's scaled integer units. Every step below is read off
the compiled automaton (:mod:`traffic.compile`), not off the physical rules, so it holds for every run
of the model that reaches the goal (every car ``done``; the goal time is the latest arrival). A lower
bound on the time still needed may be anything on a state from which no run reaches the goal.

**Clocks.** A car's clock ``x`` runs at rate 0 or 1, never decreases, and the car makes its passage
``i`` (entering leg ``i``; ``len(legs)``: its goal) exactly when ``x`` equals the passage's position
``a_i`` (every edge of a passage is guarded ``x == a_i``, every edge out of ``on_`` ``x == end``). So
a passage ahead is at least ``a_i - x`` from now, a later one at ``a_j`` at least ``a_j - a_i`` after
it, and the car's arrival at least ``total - a_i`` after it. A car's *lateness* at ``a_i``, the time of
its passage there less ``a_i - x``, never decreases along its route. While a controller keeps passage
``i`` closed (:func:`traffic.compile.wait_conditions`, the declared wait bounds' conditions: a point
``blocked``, held, a stretch with the other direction counted), the passage is no sooner than each of
its terms ``c - y`` from now, so the car is at least that less ``a_i - x`` late from ``a_i`` on: every
head below is raised by it.

**Resources** (:meth:`SharedBound.structure`; a *job* is one car's use of one, with a head ``r``, the
earliest start from now, a processing time ``p`` and a tail ``q``, the time its car still needs after
it):

* *a lane whose queue has fewer places than drivers* (``q_<piece>_<dir>``, capacity ``k``): a car is in
  the queue from its entry passage (push) to its exit passage (pop), at least ``b - a`` (the piece's
  length at nominal speed) apart; a push needs room, so at most ``k`` cars hold it at once; for
  ``k = 1`` the holding intervals are disjoint (a car pushes only after the previous one popped). Who
  holds it is read off the queue itself;
* *a controlled point* (``pt_<point>``): a ``pass_`` handshake moves it from ``free`` to ``blocked``,
  left only when its clock ``y`` reaches e (``y`` runs there): two passages are at least e apart. A
  passage at ``a`` is a job ``[t, t + e]`` with tail ``total - a - e``; while the point is ``blocked``
  no passage comes before ``e - y`` from now;
* *a chain of two-way stretches* that cars drive one after the other (:func:`_corridors`): a car of
  either direction holds it from the passage entering its first stretch (time 0 when it is counted
  there from the start) to the passage leaving its last, at least ``b - a``, and the cars of the two
  directions hold it at disjoint times. Within one stretch the counting controller keeps them apart
  (a car enters only while no car of the other direction is counted). Across the node joining two
  stretches of the chain: a car leaves one and enters the next in one passage, whose channel
  operations (pop, the test of the other direction, push) are one step, so two cars of opposite
  directions never swap stretches; while both are in the chain the one that entered later is held in
  a stretch before the other's, and neither can pass the other, yet each must drive every stretch of
  the chain: no run from there reaches the goal.

**One machine** (Carlier 1982, as :func:`swa.bounds.resource_bound`; :func:`one_machine`): the jobs of
any set ``A`` are processed in disjoint intervals after the smallest head, so the last ends no sooner
than ``min_A r + sum_A p`` and its car still needs its tail: the goal is at least ``min_A r + sum_A p +
min_A q`` from now (a negative tail only weakens it). The maximum over the sets ``{r >= h, q >= t}`` is
the maximum over every set. With ``k`` places the jobs fill at most ``k`` intervals at once: the sum
is divided by ``k``, rounded down.

**Two ways** (:func:`two_ways`, per chain of stretches). Same-direction cars may share it; consider the
car ``y`` that enters first and the car ``z`` that leaves last. Every car of the other direction than
``y``'s enters after ``y`` has left (disjoint, and after ``y``'s entry), so no sooner than ``F``, the
least ``r + p`` of ``y``'s direction (of those in it now, when some are: one of them entered first);
``z`` enters after every car of the other direction has left. Whichever directions ``y`` and ``z``
have, this bounds the goal from below; the bound is the least over the (at most four) cases, a case
with ``y`` and ``z`` of one direction needing two cars of it.

**One car's chain** (:func:`chain`). Take one car ``c`` and the jobs it has not started, in the order
of its route, and at each the jobs of the others there (on a unary resource: lanes of one place,
points, the other direction of a chain). In any run, at each one every other job ``j`` is before
``c``'s (``c`` starts no sooner than ``r_j + p_j``, plus e where ``j`` leaves a chain and ``c`` enters
it through one point: two ``pass_`` of a point) or after it (the goal is at least ``c``'s start plus
``p_c``, that e again where ``c`` leaves where ``j`` enters, ``p_j`` and ``q_j``); a job whose car holds
the resource now is before. For a start ``t`` of ``c``'s job (its head, its lateness, or the end of one
of the others) let those ending later be after: the run's own start is one of these values or above,
with at least its jobs after, so the least over ``t`` of what ``t`` forces is below the run's. ``c``'s
lateness then only grows along its route, and the least over the orders (kept as the pairs (lateness,
goal time forced) that no other pair beats, at most :data:`MAX_FRONTIER`, else one pair below them
all) of the goal it forces, ``c``'s own arrival included, is a lower bound.

**Where a car is** (:meth:`SharedBound.structure`). A car in ``at_<leg i>`` or driving the leg before
it has made passages ``0..i-1`` and none after; in an urgent step ``go<i>..`` of passage ``i`` it may
have made some of that passage's handshakes: its point jobs there are left out (fewer jobs, a smaller
bound) and its lane and chain jobs are read off the queues and the passages it has made (a car that
may just have left a chain is a job of length 0 there, which changes nothing above).

The bound of a state is the largest of these values. Its structure (which jobs, whose lateness) depends
on the locations and channels only: :class:`SharedBound` keeps it per (locations, channels), and the
compiled :mod:`traffic._shared_bound` builds it (:class:`traffic._shared_bound.Encoder`, the bytes of
:meth:`SharedBound.structure` encoded) and computes the values from it in the same steps as
:func:`value`, the Python reference (``tests/test_shared_bound.py`` compares both on every state of
searches).
"""

from __future__ import annotations

from collections.abc import Callable

from swa.bounds import INF
from swa.semantics import Semantics, State
from traffic.compile import car_process, counted_from_start, point_process, queue_name, wait_conditions
from traffic.geometry import Geometry

try:
    from traffic._shared_bound import Encoder, Values
except ImportError:  # a checkout that pip has not built: the Python bound runs
    Encoder = Values = None

Job = tuple[int, int, int, int]
"""``(clock, a, b, tail)``: the car whose clock has index ``clock`` holds the resource from when its
clock reaches ``a`` (at once if past it) until it reaches ``b``, then still needs ``tail``."""

CACHE_SIZE = 1 << 15
"""Structures kept per (locations, channels) (:class:`SharedBound`; emptied when full)."""

CACHE_JOBS = 1 << 21
"""Jobs those structures may hold together before the cache is emptied: a structure of the 24-car SUMO
grid holds about 300 (some 19 KB compiled), so the compiled cache stays near 100 MB."""

LIMIT = 2**55
"""The compiled bound runs only where every integer of the tables is below this (sums of up to
:data:`MAX_JOBS` of them stay below 2**62)."""

MAX_JOBS = 64
"""Cars the compiled bound holds (jobs per resource)."""

MAX_FRONTIER = 8
"""Orders one car's chain keeps apart (:func:`chain`); beyond, one point below them all."""


def one_machine(jobs: list[tuple[int, int, int]], machines: int = 1) -> int:
    """The largest ``min_A r + sum_A p // machines + min_A q`` over the sets ``A = {r >= h, q >= t}``
    of the jobs ``(r, p, q)`` (module docstring)."""
    best = -INF
    by_head = sorted(jobs, reverse=True)
    for k in range(len(by_head)):
        h = by_head[k][0]
        if k + 1 < len(by_head) and by_head[k + 1][0] == h:
            continue  # the set {r >= h} is complete only at the last job of that head
        total = 0
        for _, p, q in sorted(by_head[:k + 1], key=lambda job: -job[2]):
            total += p
            value = h + total // machines + q
            if value > best:
                best = value
    return best


def two_ways(*ways: list[tuple[int, int, int, bool]]) -> int:
    """The bound of a chain of stretches driven both ways (:func:`_corridors`) from the jobs ``(r, p, q,
    inside)`` of its two directions (both not empty): the least, over which direction enters first and
    which leaves last, of what that order forces (module docstring); 0 when no order is possible."""
    inside = [any(job[3] for job in way) for way in ways]
    best = None
    for first in (0, 1):
        if inside[1 - first]:
            continue  # a car of the other direction is in it already: it entered first
        mine, others = ways[first], ways[1 - first]
        end = min(r + p for r, p, _, is_in in mine if is_in or not inside[first])
        after = [(max(r, end), p, q) for r, p, q, _ in others]
        value = max(r + p + q for r, p, q in after)
        if len(mine) >= 2:  # the last to leave is of ``first`` too: every other car before it
            gone = max(r + p for r, p, _ in after)
            same = max(value, min(max(r, gone) + p + q for r, p, q, _ in mine))
        else:
            same = INF
        gone = max(r + p for r, p, _, _ in mine)
        other = max(value, min(max(r, gone) + p + q for r, p, q in after))
        value = min(same, other)
        best = value if best is None else min(best, value)
    return 0 if best is None else best


class SharedBound:
    """The bound of the module docstring for the states of ``sem`` (the compiled model of ``g``)."""

    def __init__(self, g: Geometry, sem: Semantics, compiled: bool = True) -> None:
        model = sem.model
        speed = g.scenario.params.nominal_speed
        procs = {p.name: i for i, p in enumerate(model.processes)}
        chans = {ch.name: i for i, ch in enumerate(model.channels)}
        self.gap = int(g.scenario.params.security_distance / speed * sem.scale)
        self.cars: list[tuple[int, int, dict[int, tuple[int, bool]]]] = []
        """(process, clock index, location -> (the first passage not made, whether it is half made))."""
        self.lanes: list[tuple[int, int, tuple[tuple[int, int, int, int, int, int], ...]]] = []
        """(queue channel, its capacity, per driver (process, its symbol, the passage entering the lane,
        clock, a, b, tail))."""
        self.points: list[tuple[int, int, int, tuple[tuple[int, int, int, int, int], ...]]] = []
        """(process, its ``blocked`` location, its clock, per passage of it (car process, passage, clock, a,
        tail))."""
        at: dict[str, list[int]] = {}
        for car, legs in g.network.routes.items():
            name = car_process(car)
            p = procs[name]
            total = legs[-1].offset + legs[-1].length
            at[car] = [int(pos / speed * sem.scale) for pos in (*(leg.offset for leg in legs), total)]
            stage: dict[int, tuple[int, bool]] = {}
            for k, location in enumerate(model.processes[p].locations):
                stage[k] = _stage(location.name, legs)
            self.cars.append((p, sem.clock_index[f"{name}.x"], stage))
        for piece, forward in g.lanes:
            q = queue_name(piece, forward)
            if q not in chans or model.channels[chans[q]].capacity >= len(g.drivers((piece, forward))):
                continue
            channel = model.channels[chans[q]]
            users = []
            for car in g.drivers((piece, forward)):
                legs = g.network.routes[car]
                j = next(i for i, leg in enumerate(legs) if leg.piece == piece)
                name = car_process(car)
                users.append((procs[name], channel.symbols.index(name), j, sem.clock_index[f"{name}.x"],
                              at[car][j], at[car][j + 1], at[car][-1] - at[car][j + 1]))
            self.lanes.append((chans[q], channel.capacity, tuple(users)))
        passing: dict[tuple[str, int], int] = {}
        """(car, passage) -> the point controller whose ``pass_`` it takes at its route point."""
        for point in sorted(g.controlled):
            name = point_process(point)
            pi = procs[name]
            locs = {loc.name: k for k, loc in enumerate(model.processes[pi].locations)}
            passes = []
            for car, legs in g.network.routes.items():
                rp = g.route_points[car]
                for i in range(len(legs) + 1):
                    here = [rp[i]] + (list(g.goal_near[car]) if i == len(legs) else [])
                    mine = any(h.car == car and h.passage == i for h in g.holds.get(point, ()))
                    if point in here and not mine:
                        cname = car_process(car)
                        if point == rp[i]:
                            passing[car, i] = pi
                        passes.append((procs[cname], i, sem.clock_index[f"{cname}.x"], at[car][i],
                                       at[car][-1] - at[car][i] - self.gap))
            if len(passes) >= 2:
                self.points.append((pi, locs["blocked"], sem.clock_index[f"{name}.y"], tuple(passes)))
        self.corridors: list[tuple[tuple[tuple[int, int, int, int, int, int, int], ...], ...]] = []
        """Per chain of two-way stretches that cars drive through one after the other (:func:`_corridors`),
        its two directions, per car of each (process, the passage entering it (-1: counted from time 0),
        the passage leaving it, clock, a, b, tail, the point controller passed entering it and leaving it
        or -1)."""
        for ways in _corridors(g):
            self.corridors.append(tuple(tuple(
                (procs[car_process(car)], enter, leave, sem.clock_index[f"{car_process(car)}.x"],
                 at[car][enter] if enter >= 0 else 0, at[car][leave], at[car][-1] - at[car][leave],
                 passing.get((car, enter), -1), passing.get((car, leave), -1))
                for car, enter, leave in way) for way in ways))
        self.waits: list[tuple[int, int, bool, int, int, frozenset[int], tuple[tuple[int, int], ...]]] = []
        """(car process, passage, clock, its position a, controller process, its closed locations, terms
        (clock, constant)): while the car has not made the passage and the controller is closed, the
        passage is no sooner than every ``constant - vals[clock]`` from now
        (:func:`traffic.compile.wait_conditions`)."""
        for car, i, proc, states, terms in wait_conditions(g, speed, g.scenario.params.security_distance / speed):
            pi = procs[proc]
            names = {loc.name: k for k, loc in enumerate(model.processes[pi].locations)}
            self.waits.append((procs[car_process(car)], i, sem.clock_index[f"{car_process(car)}.x"], at[car][i], pi,
                               frozenset(names[n] for n in states),
                               tuple((sem.clock_index[t.clock], sem.units(t.const)) for t in terms)))
        self._progress = [(p, [2 * stage + half for stage, half in (where[k] for k in range(len(where)))])
                          for p, _, where in self.cars]
        """(car process, per location its progress: ``2 * (the first passage not made) + (1 if half made)``)."""
        self._fast = self._tables()
        """:attr:`lanes`, :attr:`points`, :attr:`corridors` and :attr:`waits` as :meth:`structure` reads them."""
        self.structures: dict[tuple, tuple] = {}
        """(locations, channels) -> their structure (:meth:`structure`), at most :data:`CACHE_SIZE` of them
        with at most :data:`CACHE_JOBS` jobs in all."""
        self.jobs = 0
        """The jobs of the structures kept."""
        self.bound: Callable[[State], float] = self
        """The bound for ``swa.check(..., bound=)``: the compiled one (:mod:`traffic._shared_bound`, the same
        values) where it is built and every integer of the tables is below 2**55 with at most 64 cars, else
        this one."""
        largest = max((abs(v) for row in at.values() for v in row), default=0)
        largest = max([largest, self.gap, *(abs(c) for *_, terms in self.waits for _, c in terms)])
        if compiled and Values is not None and largest < LIMIT and len(self.cars) <= MAX_JOBS:
            self.encoder = Encoder(self._fast, self._progress, self.gap, len(sem.clocks), len(model.processes))
            """:meth:`structure` and its encoding (:func:`traffic._shared_bound.encode`), compiled."""
            self.bound = Values(self.encoder, CACHE_SIZE, CACHE_JOBS * 56, LIMIT)

    def __call__(self, state: State) -> float:
        locs, vals, chans = state
        key = (locs, chans)
        structure = self.structures.get(key)
        if structure is None:
            structure = self.structure(locs, chans)
            if len(self.structures) >= CACHE_SIZE or self.jobs >= CACHE_JOBS:
                self.structures.clear()
                self.jobs = 0
            self.structures[key] = structure
            self.jobs += sum(len(r[3]) for r in structure[2]) + sum(len(w) for c in structure[3] for w in c)
        return value(structure, vals)

    def structure(self, locs: tuple[int, ...], chans: tuple[tuple[int, ...], ...]) -> tuple:
        """(e; per car clock with closed passages ahead: (position, terms) by position; per resource with a
        job left: (machines, the clock value before which no job starts or 0, that clock, its jobs); per
        chain of stretches with a car left each way: its jobs each way, each marked whether its car is in it).
        A car's progress is ``2 * (the first passage not made) + (1 if half made)`` (:meth:`_tables`)."""
        lanes, points, ways_of, waits = self._fast
        made = {p: where[locs[p]] for p, where in self._progress}
        out = []
        for channel, capacity, users in lanes:
            held = chans[channel]
            jobs = [inside if symbol in held else outside for p, symbol, limit, inside, outside in users
                    if symbol in held or made[p] <= limit]
            if len(jobs) >= 2:  # one alone: its car's own bound, the declared ones
                out.append((capacity, 0, 0, tuple(jobs)))
        for proc, blocked, y, passes in points:
            jobs = [job for p, limit, job in passes if made[p] <= limit]
            if len(jobs) >= 2:
                out.append((1, self.gap if locs[proc] == blocked else 0, y, tuple(jobs)))
        corridors = []
        for ways in ways_of:
            left = tuple(tuple((*job[:4], made[p] >= inside, *job[4:]) for p, inside, limit, job in way
                               if made[p] <= limit) for way in ways)
            if all(left):
                corridors.append(left)
        conditions: dict[int, list[tuple[int, tuple[tuple[int, int], ...]]]] = {}
        for p, limit, x, a, proc, closed, terms in waits:
            if made[p] <= limit and locs[proc] in closed:
                conditions.setdefault(x, []).append((a, terms))
        late = tuple(sorted((x, tuple(sorted(mine))) for x, mine in conditions.items()))
        return self.gap, late, tuple(out), tuple(corridors)

    def _tables(self) -> tuple:
        """The tables of :meth:`structure` with each condition on a car's stage as a limit on its progress
        (``2 * stage + half``): a passage ``i`` not made, not even half: progress ``<= 2 i``; a lane's
        entry ``j`` not fully made: ``<= 2 j + 1``; in a chain from its entry ``e`` on: ``>= 2 e + 2``."""
        lanes = [(channel, capacity, tuple((p, symbol, 2 * j + 1, (x, a, b, tail, True), (x, a, b, tail, False))
                                           for p, symbol, j, x, a, b, tail in users))
                 for channel, capacity, users in self.lanes]
        points = [(proc, blocked, y, tuple((p, 2 * i, (x, a, a + self.gap, tail, False))
                                           for p, i, x, a, tail in passes))
                  for proc, blocked, y, passes in self.points]
        ways_of = [tuple(tuple((p, 2 * enter + 2 if enter >= 0 else -1, 2 * leave + 1, (x, a, b, tail, pin, pout))
                               for p, enter, leave, x, a, b, tail, pin, pout in way) for way in ways)
                   for ways in self.corridors]
        waits = [(p, 2 * i, x, a, proc, closed, terms) for p, i, x, a, proc, closed, terms in self.waits]
        return lanes, points, ways_of, waits


def value(structure: tuple, vals: tuple[int, ...]) -> int:
    """The bound of a state from its structure (:meth:`SharedBound.structure`) and its clocks: each car's
    lateness (how much later than its clock allows a closed passage ahead of it comes, at the earliest),
    the heads, processing times and tails of the jobs, and the largest one-machine and two-way value
    (the compiled :class:`traffic._shared_bound.Values` takes the same steps)."""
    gap, late_of, resources, corridors = structure
    late: dict[int, list[tuple[int, int]]] = {}
    for x, conditions in late_of:
        v = vals[x]
        worst, steps = 0, []
        for a, terms in conditions:  # by position: the car is late by ``worst`` from passage ``a`` on
            for clock, c in terms:
                worst = max(worst, c - vals[clock] - (a - v))
            steps.append((a, worst))
        late[x] = steps

    def row(x: int, a: int, b: int, tail: int) -> tuple[int, int, int]:
        v = vals[x]
        delay = 0
        for at, d in late.get(x, ()):
            if at > a:
                break
            delay = d
        return max(a - v, 0) + delay, b - max(a, v), tail

    best = 0
    meets: dict[int, list[tuple[int, int, int, int, list[tuple[int, int, int, int, int, bool]]]]] = {}
    """car clock -> its jobs not started yet: (a, head, processing, total, the others' jobs there)."""
    for machines, floor, clock, jobs in resources:
        rows = [row(*job[:4]) for job in jobs]
        if floor:
            rows = [(max(r, floor - vals[clock]), p, q) for r, p, q in rows]
        best = max(best, one_machine(rows, machines))
        if machines == 1:
            _meet(meets, jobs, rows, jobs, rows, vals)
    for ways in corridors:
        rows = [[(*row(*job[:4]), job[4]) for job in jobs] for jobs in ways]
        best = max(best, two_ways(*rows))
        for k in (0, 1):
            _meet(meets, ways[k], rows[k], ways[1 - k], rows[1 - k], vals, gap=gap)
    for x, mine in meets.items():
        best = max(best, chain(sorted(mine, key=lambda job: job[0]), vals[x]))
    return best


def _meet(meets: dict, jobs, rows, theirs, their_rows, vals, gap: int = 0) -> None:
    """Each job of ``jobs`` (their ``rows``) not started yet, with the jobs ``theirs`` (``their_rows``;
    less itself when they are the same) that its car meets there (:func:`chain`): (r, p, q, the gap forced
    between the two when that job goes before and when it goes after, whether its car holds the resource
    now). The gap is e where one leaves a chain of stretches and the other enters it at one point (the
    chains' jobs end with their entering and leaving point controllers)."""
    for k, (x, a, b, tail, _, *mine) in enumerate(jobs):
        if a >= vals[x]:
            pin, pout = mine or (-1, -1)
            rest = [(*o[:3], gap if pin >= 0 and job[6] == pin else 0, gap if pout >= 0 and job[5] == pout else 0,
                     job[4]) for m, (job, o) in enumerate(zip(theirs, their_rows, strict=True))
                    if theirs is not jobs or m != k]
            if rest:
                meets.setdefault(x, []).append((a, rows[k][0], rows[k][1], b + tail, rest))


def chain(jobs: list[tuple[int, int, int, int, list[tuple[int, int, int, int, int, bool]]]], v: int) -> int:
    """One car's route through the resources it still needs, in the order it reaches them (``(a, head,
    processing, its total, the others' jobs there (r, p, q, gap if before it, gap if after it, whether
    it holds the resource now))``), against the others' jobs there (module docstring, "One car's
    chain"): the least, over the ways it can be ordered with them (one that holds it now goes first), of
    the goal time that the order forces."""
    frontier = [(0, 0)]  # (how late the car is, the goal time forced so far), none dominated
    total = jobs[0][3]
    for a, head, p, _, others in jobs:
        grown = []
        for late, cost in frontier:
            start = max(head, a - v + late, *(ro + po + before for ro, po, _, before, _, held in others if held))
            ends = {ro + po + before for ro, po, _, before, _, _ in others}
            for t in sorted({start, *(end for end in ends if end > start)}):
                after = max((t + p + later + po + qo for ro, po, qo, before, later, _ in others
                             if ro + po + before > t), default=0)
                grown.append((t - (a - v), max(cost, after)))
        grown.sort()
        frontier = []
        for late, cost in grown:
            if not frontier or cost < frontier[-1][1]:
                frontier.append((late, cost))
        if len(frontier) > MAX_FRONTIER:  # one point below them all: a smaller bound, as the compiled one
            frontier = [(frontier[0][0], frontier[-1][1])]
    return min(max(cost, total - v + late) for late, cost in frontier)


def _corridors(g: Geometry) -> list[tuple[list[tuple[str, int, int]], list[tuple[str, int, int]]]]:
    """Every chain of two-way stretches that some car drives through one after the other (its route
    leaves one where it enters the next), with the cars that drive the whole chain in each direction:
    (car, the passage entering the chain (-1: counted in its first stretch from time 0), the passage
    leaving it). Cars of the two directions are never in a chain at once on a run that reaches the goal:
    within one stretch the counting controller keeps them apart, and neither can get past the other
    where two stretches meet (module docstring)."""
    runs: dict[str, list[tuple[tuple[str, str], int, int]]] = {}
    """car -> the stretches of its route in order: ((stretch, direction), entering passage, leaving one)."""
    for car, legs in g.network.routes.items():
        mine: list[tuple[tuple[str, str], int, int]] = []
        for i, leg in enumerate(legs):
            st = g.in_stretch(leg)
            if st is not None and (i == 0 or g.in_stretch(legs[i - 1]) is not st):
                enter = -1 if counted_from_start(st, car) else i
                leave = next((j for j in range(i, len(legs)) if g.in_stretch(legs[j]) is not st), len(legs))
                mine.append(((st.name, g.direction(leg)), enter, leave))
        runs[car] = mine
    chains: dict[tuple[tuple[str, str], ...], list[tuple[str, int, int]]] = {}
    for car, mine in runs.items():
        for i in range(len(mine)):
            for j in range(i, len(mine)):
                if j > i and mine[j][1] != mine[j - 1][2]:
                    break  # not one after the other
                key = tuple(k for k, _, _ in mine[i:j + 1])
                chains.setdefault(key, []).append((car, mine[i][1], mine[j][2]))
    out = []
    for key, cars in chains.items():
        other = tuple((name, "bwd" if d == "fwd" else "fwd") for name, d in reversed(key))
        if key < other and other in chains:
            out.append((cars, chains[other]))
    return out


def _stage(location: str, legs) -> tuple[int, bool]:
    """(the first passage not made, whether it is half made) of a car in ``location``."""
    if location == "done":
        return len(legs) + 1, False
    if location == "arrived":
        return len(legs), False
    if location.startswith("go"):
        return int(location[2:].split("_")[0].rstrip("bte")), True
    kind, _, piece = location.partition("_")
    index = next(i for i, leg in enumerate(legs) if leg.piece == piece)
    return (index, False) if kind == "at" else (index + 1, False)


def combined(*bounds: Callable[[State], float]) -> Callable[[State], float]:
    """The largest of ``bounds`` (each admissible), stopping at the first infinite one."""
    def bound(state: State) -> float:
        best = 0
        for b in bounds:
            v = b(state)
            if v >= INF:
                return v
            if v > best:
                best = v
        return best
    return bound
