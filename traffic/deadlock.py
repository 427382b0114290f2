"""Gridlock: states of the compiled model from which no car of a group can ever move again, or in
which a car that cannot stop will find its way closed (issue 23, "Bigger networks"; docs/traffic.md,
"Gridlock").

A car is *bound for* its next passage (:mod:`traffic.compile`) while it drives the piece before it
(``on_<piece>``, ``by_<piece>``: it cannot stop or turn, it reaches the piece's end) and while it
stands before it (in ``at_<piece>``, or in ``arrived`` before its goal), until it makes that
passage. The passage may have to wait for:

* (a) its turn on the lane behind: it pops the lane's queue, so the car at the queue's head goes first;
* (b) room on the lane ahead: it pushes onto the lane's queue, which may be full;
* (c) the stretch ahead: it is refused while cars of the other direction are counted in it;
* (d) the point: ``pass_`` is refused while the point is held by a car that has not made the passage
  that releases it.

Each of these is lifted only by a passage of another car ``h``: (a) ``h``, the head, pops it (only
the head of a queue can be popped, and only by its own car); (b) the head ``h`` pops it; (c) every
car counted there leaves it (a car bound for a passage after its entry, or counted from time 0,
and not after its leaving passage, is counted, and the count channels count exactly those,
:func:`traffic.compile._stretch_ops`);
(d) the holder ``h`` releases it (each holder once, at its own passage; the controller is held until
all have). Each condition, once it holds, holds until ``h`` makes such a passage, whatever the
others do in between (queues only grow at their tails, a count stays above 0 while ``h`` is in it,
a held point stays held). Call ``h`` a *blocker* of the car.

**Gridlock.** Let S be the largest set of cars bound for a passage in which every car has a condition
whose blocker is in S (a greatest fixpoint: start from every such car, drop those with none). If S is
not empty, no car of S ever makes its passage, so the goal (every car done) is unreachable: the
state's remaining time is infinite, an admissible bound (:class:`Gridlock`, given to the search as
``swa.check(..., bound=)``), and the search drops it at once instead of exploring every way the
other cars can still move. **Proof.** Every passage makes its handshakes that may wait (``pass_``),
then all its channel operations at the last of them (queues, stand and stretch counts), then the
handshakes that free something (``release_``; :func:`traffic.compile._passage_syncs`):
each car ``c`` of S needs its condition at some step ``need(c)`` of its passage, and each car frees
what it frees at steps ``free(c) >= need(c)``. Suppose every car of S makes its passage, and let
``b(c)`` be a blocker of ``c`` in S. ``c``'s condition can hold at ``need(c)`` only if ``b(c)`` has
freed it at an earlier step (a step that needs or frees one of these is a handshake of the car with a
controller or carries its own queue operations, never the other car's step; the eviction of tight
lanes, the one handshake between two cars, frees none of them): ``need(c) > free(b(c)) >=
need(b(c)) > ...``, an infinite descent in the steps of one run. So some car of S never makes its
passage. The test looks at locations and queues only, so it holds for every valuation of the clocks.
It is computed as a greatest fixpoint in which each car waits at the earliest passage where a car
still in the set blocks it, from a passage not before the one where that car waits (:func:`_stuck`),
after a cheaper test (:func:`_cyclic`): the largest set of cars each with *some* blocker in the set,
passages ignored, contains every set of the first kind (each of its cars has a blocker in it), so when
it is empty there is no gridlock.

**Too late** (:meth:`Gridlock._races`). A car that cannot stop before its next passage (it
drives towards it, ``on_``/``by_``, or stands before it, and may not wait there:
:meth:`traffic.geometry.Geometry.may_wait`) makes it the instant its clock reaches it, and time
cannot pass while it stands there. Each condition above is lifted no sooner than the car that
lifts it has driven to the passage that does (its clock runs at rate <= 1), and a point passed just
before is free again e after that passage (its clock ``y`` reaches e; passing it again only delays
that). If either is later than the car's arrival, the car can never make the passage: no goal.

**Cache.** Which cars are bound for which passage, who blocks whom and so the gridlock verdict depend
on the locations and channel contents alone; so do the comparisons of the too-late test, whose
clock values enter only as ``free - vals[y] > arrive - vals[x]`` (a :data:`Race`). A search meets the
same locations and channels again and again with other clocks, so :class:`Gridlock` keeps, per
(locations, channels), :data:`GRIDLOCK` or its races (:meth:`Gridlock._verdict`), and a state seen
again costs one look-up and those comparisons: the same answer as computing it afresh, for every
state. The cache holds at most :data:`CACHE_SIZE` verdicts and is emptied when full.
"""

from __future__ import annotations

from collections.abc import Callable

from swa.bounds import INF
from swa.semantics import Semantics, State
from traffic.compile import car_process, counted_from_start, gone_name, inside_name, point_process, queue_name
from traffic.geometry import Geometry

try:
    from traffic._deadlock import Verdicts
except ImportError:  # a checkout that pip has not built: the Python test runs
    Verdicts = None

Race = tuple[int, int, int, int]
"""``(x, arrive, y, free)``: a car that reaches its passage when its clock ``x`` reaches ``arrive``
loses the race, and the state has no goal, if ``free - vals[y] > arrive - vals[x]``: the clock ``y``
of whoever lifts its condition (a car's ``x``, a point's ``y``) reaches ``free`` only later."""

Verdict = tuple[Race, ...] | float
"""What the test finds from a state's locations and channels: :data:`GRIDLOCK` or the races to check
against its clocks."""

GRIDLOCK: float = INF
"""The verdict of a gridlock (module docstring): no goal whatever the clocks."""

CACHE_SIZE = 1 << 15
"""Verdicts kept (:class:`Gridlock`; the cache is emptied when full): a search meets the same locations
and channels again and again with other clock values (on the 12-car grid about 12 times each). With
their keys about 1 KB each on the 24-car grid, so at most some 33 MB."""


class Gridlock:
    """The gridlock test as a bound: ``INF`` for a state with a gridlock (module docstring), else 0.

    Built from the geometry and the semantics of the compiled model (:class:`swa.semantics.Semantics`);
    states are its states (location, valuation and channel indices in the model's order). The verdicts
    come from the compiled test (:mod:`traffic._deadlock`, the same verdicts) where it is built and
    holds the tables (at most 64 cars, integers below 2**62); ``compiled=False``: the Python test
    (:meth:`_verdict`) alone, the reference."""

    def __init__(self, g: Geometry, sem: Semantics, compiled: bool = True) -> None:
        model = sem.model
        speed = g.scenario.params.nominal_speed
        procs = {p.name: i for i, p in enumerate(model.processes)}
        loc = {p.name: {location.name: k for k, location in enumerate(p.locations)} for p in model.processes}
        chans = {ch.name: i for i, ch in enumerate(model.channels)}
        self.car_of = [{k: procs[s] for k, s in enumerate(ch.symbols) if s in procs} for ch in model.channels]
        """channel -> symbol -> the car process it names (a queue holds car names)."""
        self.bound_for: list[tuple[int, tuple[int | None, ...]]] = []
        """(car process, per location: the passage the car is bound for there, or None) per car."""
        self.queues: dict[tuple[int, int], tuple[tuple[int, int | None, int | None], ...]] = {}
        """(car, passage) -> (channel, its own symbol there (it pops: must be the head), capacity (it
        pushes: must not be full)), for the passage it is bound for."""
        self.ahead: dict[tuple[int, int], tuple[tuple, ...]] = {}
        """(car, passage) -> the controllers that may keep it closed: a stretch ``(stretch, the direction
        counted against it)`` or a point ``(its process, "held")``."""
        self.users: dict[tuple, list[tuple[int, int]]] = {}
        """controller -> (car, passage) for every passage that it may keep closed (:attr:`ahead`)."""
        stretches: list[tuple[str, tuple[tuple[str, int | None, int | None, int], ...],
                              dict[str, list[tuple[int, int, int]]]]] = []
        """(stretch, per direction (direction, its ``in_`` channel, its ``out_`` channel, the cars
        counted from time 0), direction -> (car, after which passage it is counted (-1: from time
        0), its leaving passage))."""
        self.points: list[tuple[int, set[int], tuple[tuple[int, int], ...]]] = []
        """(process, its held locations, its holders (car, the passage that releases it))."""
        self.clock = {procs[car_process(c)]: sem.clock_index[f"{car_process(c)}.x"] for c in g.network.routes}
        """car process -> the index of its clock ``x``."""
        self.at: dict[int, tuple[int, ...]] = {}
        """car process -> where each of its passages is, as a value of its clock (scaled units)."""
        self.exit_of: dict[tuple[int, int], int] = {}
        """(queue channel, car) -> the passage that pops the car from it."""
        self.no_stop: dict[int, set[int]] = {}
        """car process -> the passages it makes the instant it reaches them (it may not wait there)."""
        self.blocked: dict[tuple[int, int], tuple[tuple[int, int, int], ...]] = {}
        """(car, passage) -> (point process, its ``blocked`` location, its clock) of each point it passes."""
        self.verdicts: dict[tuple[tuple[int, ...], tuple[tuple[int, ...], ...]], Verdict] = {}
        """(locations, channels) -> their verdict (:meth:`_verdict`), at most :data:`CACHE_SIZE` of them."""
        gap = int(g.scenario.params.security_distance / speed * sem.scale)
        self.gap = gap
        for st in {st.name: st for st in g.stretch_of.values()}.values():
            members: dict[str, list[tuple[int, int, int]]] = {"fwd": [], "bwd": []}
            for car, legs in g.network.routes.items():
                legs_in = [i for i, leg in enumerate(legs) if g.in_stretch(leg) is st]
                if legs_in:
                    after = -1 if counted_from_start(st, car) else legs_in[0]
                    members[g.direction(legs[legs_in[0]])].append((procs[car_process(car)], after, legs_in[-1] + 1))
            starters = {d: sum(a == -1 for _, a, _ in m) for d, m in members.items()}
            counts = tuple((d, chans.get(inside_name(st.name, d)), chans.get(gone_name(st.name, d)), starters[d])
                           for d in ("fwd", "bwd"))
            stretches.append((st.name, counts, members))
        for point, holds in g.holds.items():
            if point in g.controlled and holds:
                name = point_process(point)
                held = {k for n, k in loc[name].items() if n.startswith("held_")}
                self.points.append((procs[name], held, tuple((procs[car_process(h.car)], h.passage) for h in holds)))
        for car, legs in g.network.routes.items():
            name = car_process(car)
            p = procs[name]
            total = legs[-1].offset + legs[-1].length
            self.at[p] = tuple(int((leg.offset if i < len(legs) else total) / speed * sem.scale)
                               for i, leg in enumerate((*legs, legs[-1])))
            self.no_stop[p] = {i for i in range(1, len(legs) + 1) if not g.may_wait(car, i)}
            for i, leg in enumerate(legs):
                if (q := queue_name(leg.piece, leg.forward)) in chans:
                    self.exit_of[chans[q], p] = i + 1
            where: list[int | None] = [None] * len(loc[name])
            for i in range(len(legs) + 1):
                stand = f"at_{legs[i].piece}" if i < len(legs) else "arrived"
                names = [stand] + ([f"on_{legs[i - 1].piece}", f"by_{legs[i - 1].piece}"] if i > 0 else [])
                for n in names:
                    if n in loc[name]:
                        where[loc[name][n]] = i
                lanes = []
                if i > 0 and (q := queue_name(legs[i - 1].piece, legs[i - 1].forward)) in chans:
                    lanes.append((chans[q], model.channels[chans[q]].symbols.index(name), None))
                if i < len(legs) and (q := queue_name(legs[i].piece, legs[i].forward)) in chans:
                    lanes.append((chans[q], None, model.channels[chans[q]].capacity))
                self.queues[p, i] = tuple(lanes)
                self.blocked[p, i] = tuple((procs[pt], loc[pt]["blocked"], sem.clock_index[f"{pt}.y"])
                                           for pt in map(point_process, _passed(g, car, i)))
                self.ahead[p, i] = tuple(_closed(g, car, i, procs))
                for key in self.ahead[p, i]:
                    self.users.setdefault(key, []).append((p, i))
            self.bound_for.append((p, tuple(where)))
        # only the controllers that may keep someone's passage closed matter
        self.counts = [((st, way), inside, gone, starters, members[way]) for st, counts, members in stretches
                       for way, inside, gone, starters in counts if (st, way) in self.users]
        """per stretch and direction that may keep someone's passage closed: ((stretch, direction), its
        ``in_`` channel, its ``out_`` channel, the cars counted from time 0, its members (car, after which
        passage it is counted (-1: from time 0), its leaving passage))."""
        self.points = [point for point in self.points if (point[0], "held") in self.users]
        self.verdict = self._verdict
        """(locations, channels) -> their verdict: the compiled test's, or :meth:`_verdict`."""
        self.bound: Callable[[State], float] = self
        """The test as a bound for ``swa.check(..., bound=)``: the compiled object (the same values, on the same
        cache), or this one."""
        if compiled and Verdicts is not None:
            try:
                self.bound = Verdicts(self, CACHE_SIZE)
                self.verdict = self.bound.verdict
            except OverflowError:  # more than 64 cars, or a table's integer past 2**62
                pass

    def __call__(self, state: State) -> float:
        locs, vals, chans = state
        key = (locs, chans)
        verdict = self.verdicts.get(key)
        if verdict is None:
            verdict = self.verdict(locs, chans)
            if len(self.verdicts) >= CACHE_SIZE:
                self.verdicts.clear()
            self.verdicts[key] = verdict
        if verdict is GRIDLOCK:
            return INF
        for x, arrive, y, free in verdict:
            if free - vals[y] > arrive - vals[x]:
                return INF
        return 0

    def _verdict(self, locs: tuple[int, ...], chans: tuple[tuple[int, ...], ...]) -> Verdict:
        """What the test finds from the locations and channels alone (module docstring, "Cache"):
        :data:`GRIDLOCK`, or the races of the cars that cannot stop (too late where any is lost)."""
        pending = {p: i for p, where in self.bound_for if (i := where[locs[p]]) is not None}
        if not pending:
            return ()
        closed: dict[tuple, list[tuple[int, int]]] = {}
        """closed controller (a stretch with a direction counted in it, a held point) -> its
        blockers (car, the passage that frees it)."""
        for key, inside, gone, starters, members in self.counts:
            if (inside is not None and chans[inside]) or (gone is not None and len(chans[gone]) < starters):
                closed[key] = [(h, leave) for h, after, leave in members
                               if h in pending and after < pending[h] <= leave]
        for proc, held, holders in self.points:
            if locs[proc] in held:
                closed[proc, "held"] = [(h, passage) for h, passage in holders
                                        if h in pending and pending[h] <= passage]
        options: dict[int, list[tuple[int, list[tuple[int, int]]]]] = {}
        """car -> (a passage it may wait at forever, its blockers there): its lanes at its next passage,
        the controllers closed at that one or a later one."""
        for p, i in pending.items():
            for channel, symbol, capacity in self.queues[p, i]:
                q = chans[channel]
                if q and (q[0] != symbol if capacity is None else len(q) >= capacity):
                    h = self.car_of[channel][q[0]]
                    if h in pending:
                        options.setdefault(p, []).append((i, [(h, pending[h])]))
        for key, blocking in closed.items():
            if blocking:
                for p, j in self.users[key]:
                    if j >= pending.get(p, j + 1):
                        options.setdefault(p, []).append((j, blocking))
        blockers = {p: {h for _, blocking in mine for h, _ in blocking} for p, mine in options.items()}
        if _cyclic(blockers) and _stuck(pending, options):
            return GRIDLOCK
        return self._races(pending, closed, locs, chans)

    def _races(self, pending: dict[int, int], closed: dict, locs: tuple[int, ...],
               chans: tuple[tuple[int, ...], ...]) -> tuple[Race, ...]:
        """The races of every car that cannot stop before its next passage (module docstring, "Too
        late"): it makes the passage the instant its clock reaches it (``on_``/``by_`` drive on, the
        ``at_`` there has no room to wait), and each condition it waits for is lifted no sooner than
        the car that lifts it has driven to the passage that lifts it (clocks run at rate <= 1), or,
        for a point just passed, no sooner than e after that passage."""
        x = self.clock
        races = []
        for p, i in pending.items():
            if i not in self.no_stop[p]:
                continue
            arrive = self.at[p][i]
            for channel, symbol, capacity in self.queues[p, i]:
                q = chans[channel]
                if q and (q[0] != symbol if capacity is None else len(q) >= capacity):
                    h = self.car_of[channel][q[0]]
                    if h in pending:
                        races.append((x[p], arrive, x[h], self.at[h][self.exit_of[channel, h]]))
            for key in self.ahead[p, i]:
                races += [(x[p], arrive, x[h], self.at[h][free]) for h, free in closed.get(key, ())]
            races += [(x[p], arrive, y, self.gap) for proc, blocked, y in self.blocked[p, i] if locs[proc] == blocked]
        return tuple(races)


def _cyclic(blockers: dict[int, set[int]]) -> bool:
    """Whether some cars each have a blocker among themselves (the greatest such set is not empty):
    necessary for a gridlock, which asks more (the passages in order, :func:`_stuck`), and cheap."""
    cars = set(blockers)
    while cars:
        free = [p for p in cars if blockers[p].isdisjoint(cars)]
        if not free:
            return True
        cars.difference_update(free)
    return False


def _stuck(pending: dict[int, int], options: dict[int, list[tuple[int, list[tuple[int, int]]]]]) -> bool:
    """Whether the gridlock set S of the module docstring is not empty: the greatest fixpoint of the cars
    with options, each at the earliest passage at which a car still in it blocks it (from a passage not
    before the one where that car waits)."""
    options = {p: sorted(mine, key=lambda option: option[0]) for p, mine in options.items()}
    stuck = {p: pending[p] for p in options}
    """car -> the passage it waits at forever (the earliest one that the cars still stuck block)."""
    changed = True
    while changed and stuck:
        changed = False
        for p in list(stuck):
            at = next((j for j, blockers in options[p]
                       if any(h in stuck and free >= stuck[h] for h, free in blockers)), None)
            if at is None:
                del stuck[p]
                changed = True
            elif at != stuck[p]:
                stuck[p] = at
                changed = True
    return bool(stuck)


def _passed(g: Geometry, car: str, i: int) -> list[str]:
    """The controlled points that ``car``'s passage ``i`` passes (``pass_``; not those it holds)."""
    legs = g.network.routes[car]
    here = [g.route_points[car][i]] + (list(g.goal_near[car]) if i == len(legs) else [])
    return [pt for pt in here if pt in g.controlled
            and not any(h.car == car and h.passage == i for h in g.holds.get(pt, ()))]


def _closed(g: Geometry, car: str, i: int, procs: dict[str, int]):
    """The controllers that may keep ``car``'s passage ``i`` closed for a long time: the stretch it
    enters there (closed while the other direction is counted in it) and the held points it passes."""
    legs = g.network.routes[car]
    st = g.in_stretch(legs[i]) if i < len(legs) else None
    if st is not None and i > 0 and g.in_stretch(legs[i - 1]) is not st and not counted_from_start(st, car):
        yield (st.name, "bwd" if g.direction(legs[i]) == "fwd" else "fwd")
    for point in [g.route_points[car][i]] + (list(g.goal_near[car]) if i == len(legs) else []):
        holds = g.holds.get(point, ())
        if point in g.controlled and holds and not any(h.car == car and h.passage == i for h in holds):
            yield (procs[point_process(point)], "held")
