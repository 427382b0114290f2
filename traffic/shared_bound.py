"""A lower bound over many cars at once: the lanes, points and two-way stretches that several cars
still have to pass, each as a one-machine problem with heads and tails (issue 22, "stronger bounds for
resources shared by many processes"; docs/traffic.md, "What limits the size").

Given to the plan search as an admissible bound (``swa.check(..., bound=)``, with the gridlock test,
:func:`traffic.plan.find_plan`). Everything below is read off the compiled automaton
(:mod:`traffic.compile`), not off the physical rules, so it holds for every run of the model.

**Clocks.** A car's clock ``x`` runs at rate 0 or 1, never decreases, and the car makes its passage
``i`` (entering leg ``i``, or its goal) exactly when ``x`` equals the passage's position ``a_i``
(every edge of a passage is guarded ``x == a_i``, every edge out of ``on_`` ``x == end``). So from a
state where ``x`` is below ``a_i``, the passage is at least ``a_i - x`` from now, the next passage at
least ``a_j - a_i`` after it, and the goal (every car ``done``: the goal time is the largest of their
arrivals) at least ``total - a_i`` after it.

**Resources.** Each of the following lets its users through one at a time, each holding it for a time
that its clock bounds from below:

* *a lane whose queue has fewer places than drivers* (``q_<piece>_<dir>``, capacity ``k``): a car is
  in the queue from its entry passage (push) to its exit passage (pop), at least ``b - a`` (the piece's
  length at nominal speed) apart; a push needs room, so at most ``k`` cars hold it at once. For
  ``k = 1`` the holding intervals are disjoint (a car pushes only after the previous one popped);
* *a controlled point* (``pt_<point>``): a ``pass_`` handshake moves it from ``free`` to ``blocked``,
  which it leaves only when its clock ``y`` reaches e (``y`` runs there): two passages of the point are
  at least e apart. A passage at ``a`` is a job ``[t, t + e]`` with tail ``total - a - e`` (the car
  still drives ``total - a`` after ``t``); while the point is ``blocked`` no passage comes before
  ``e - y`` from now;
* *a two-way stretch*, per direction (:func:`_stretch_jobs`).

**One machine** (Carlier 1982, as :func:`swa.bounds.resource_bound`): for jobs with heads ``r``
(earliest start from now), processing ``p`` and tails ``q`` (time still needed after it) on one machine,
for every set ``A`` the goal is at least ``min_A r + sum_A p + min_A q`` from now: the jobs of ``A``
are processed in disjoint intervals after the smallest head, the last one ends no sooner than that
plus their sum, and its own car still needs its tail (a negative tail only weakens the inequality).
The maximum over the sets ``{r >= h, q >= t}`` is the maximum over every set (:func:`one_machine`).
With ``k`` machines (a lane of ``k`` places) the jobs of ``A`` fill at most ``k`` intervals at once,
so their sum is divided by ``k`` (rounded down).

**Where a car is** (:class:`SharedBound`). A car in ``at_<leg i>`` or driving the leg before it has
made passages ``0..i-1`` and none after; a car in an urgent step ``go<i>..`` of passage ``i`` may
have made some of its handshakes: its point jobs of that passage are left out (fewer jobs, a smaller
bound). Who holds a lane is read off the queue itself (a car is in it from its push to its pop), so a
car half-way through a passage is counted exactly.
"""

from __future__ import annotations

from collections.abc import Callable

from swa.bounds import INF
from swa.semantics import Semantics, State
from traffic.compile import car_process, point_process, queue_name, wait_conditions
from traffic.geometry import Geometry

Job = tuple[int, int, int, int]
"""``(clock, a, b, tail)``: the car whose clock has index ``clock`` holds the resource from when its
clock reaches ``a`` (at once if past it) until it reaches ``b``, then still needs ``tail``."""

CACHE_SIZE = 1 << 15
"""Structures kept per (locations, channels) (:class:`SharedBound`; emptied when full)."""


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


class SharedBound:
    """The bound of the module docstring for the states of ``sem`` (the compiled model of ``g``)."""

    def __init__(self, g: Geometry, sem: Semantics) -> None:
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
                        passes.append((procs[cname], i, sem.clock_index[f"{cname}.x"], at[car][i],
                                       at[car][-1] - at[car][i] - self.gap))
            if len(passes) >= 2:
                self.points.append((pi, locs["blocked"], sem.clock_index[f"{name}.y"], tuple(passes)))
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
        self.structures: dict[tuple, tuple] = {}

    def __call__(self, state: State) -> float:
        locs, vals, chans = state
        key = (locs, chans)
        structure = self.structures.get(key)
        if structure is None:
            structure = self._structure(locs, chans)
            if len(self.structures) >= CACHE_SIZE:
                self.structures.clear()
            self.structures[key] = structure
        late_of, resources = structure
        late: dict[int, list[tuple[int, int]]] = {}
        for x, conditions in late_of:
            v = vals[x]
            worst, steps = 0, []
            for a, terms in conditions:  # by position: the car is late by ``worst`` from passage ``a`` on
                for clock, c in terms:
                    if c - vals[clock] - (a - v) > worst:
                        worst = c - vals[clock] - (a - v)
                steps.append((a, worst))
            late[x] = steps
        best = 0
        for machines, floor, clock, jobs in resources:
            rows = []
            for x, a, b, tail in jobs:
                v = vals[x]
                delay = 0
                for at, d in late.get(x, ()):
                    if at > a:
                        break
                    delay = d
                rows.append((max(a - v, 0) + delay, b - max(a, v), tail))
            if floor:
                start = floor - vals[clock]
                rows = [(max(r, start), p, q) for r, p, q in rows]
            value = one_machine(rows, machines)
            if value > best:
                best = value
        return best

    def _structure(self, locs: tuple[int, ...], chans: tuple[tuple[int, ...], ...]) -> tuple:
        """(per car clock with closed passages ahead: (position, terms) by position; per resource with a
        job left: (machines, the clock value before which no job starts or 0, that clock, its jobs))."""
        stage = {p: where[locs[p]] for p, _, where in self.cars}
        out = []
        for channel, capacity, users in self.lanes:
            held = chans[channel]
            jobs = [(x, a, b, tail) for p, symbol, j, x, a, b, tail in users
                    if symbol in held or stage[p][0] <= j]
            if jobs:
                out.append((capacity, 0, 0, tuple(jobs)))
        for proc, blocked, y, passes in self.points:
            jobs = [(x, a, a + self.gap, tail) for p, i, x, a, tail in passes
                    if stage[p][0] < i or (stage[p][0] == i and not stage[p][1])]
            if jobs:
                out.append((1, self.gap if locs[proc] == blocked else 0, y, tuple(jobs)))
        conditions: dict[int, list[tuple[int, tuple[tuple[int, int], ...]]]] = {}
        for p, i, x, a, proc, closed, terms in self.waits:
            if (stage[p][0] < i or stage[p] == (i, False)) and locs[proc] in closed:
                conditions.setdefault(x, []).append((a, terms))
        late = tuple((x, tuple(sorted(mine))) for x, mine in conditions.items())
        return late, tuple(out)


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
