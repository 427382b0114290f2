"""Compile a traffic scenario into a network of stopwatch automata (section 4.2, appendix A),
sound at every instant for cars driven at nominal speed with instantaneous stops (issue 10).

* one process ``car<id>`` per car with a progress clock ``x`` (distance driven, divided by the
  nominal speed): per leg ``at_<piece>`` (before the piece's entry point: standing, ``x``
  stopped, where the car may wait there, else it must go on at once), ``on_<piece>`` (driving)
  and finally ``done``; a passage that needs several handshakes goes through urgent ``go_``
  locations at the same instant;
* one process ``pt_<point>`` per point (node of the subdivided network) used by two or more cars
  (:mod:`traffic.geometry`): ``free`` / ``blocked`` (``y <= e``), and ``held`` while a car that
  starts at or near it has not passed it: two passages are at least e apart in time;
* per two-way stretch, the counting stretch controller as channels (:func:`_count_channels`,
  :func:`_stretch_ops`): per direction the cars that entered it and have not left it (and those
  counted from time 0 that have left); a car enters only while no car of the other direction is
  counted, and waits and queues inside it like on any lane;
* one FIFO channel ``q_<piece>_<dir>`` per lane where cars may stand: a car pushes itself when it
  enters the piece and pops itself when it leaves its exit, so its capacity bounds the cars on
  the piece and they leave in the order they entered (a car standing at a lane's exit at time 0
  holds that point instead: nobody passes it before it departs);
* with ``tight`` geometry (:func:`traffic.geometry.analyse`), on a lane whose drivers outnumber its
  standing places, a second channel ``s_<piece>_<dir>`` counts only the cars that may stand there
  (driving in ``on_``); the others drive it in ``by_`` and pass its exit the instant they reach it
  (:func:`_car`; the soundness argument: docs/traffic.md, "Tight queues");
* goal: every car ``done``; declared bounds: ``remaining >= max(total_i - car_i.x)``, the paper's
  ``keepExploring`` (appendix B), and one conditional bound per car and controller ahead of it
  that currently keeps the car back (:func:`_wait_bounds`).

The model is an initialized stopwatch automaton (the class whose explicit-valuation semantics is
exact; ``swa check`` refuses any other, :func:`swa.wellformed.check_model`): every edge where a clock
starts or stops resets it or pins it with an equality guard. ``x`` stops only in ``at_`` (where the
car may wait), in the urgent ``go_`` steps and in ``done``; every edge of a passage (``at_`` ->
``go_`` -> ... -> ``on_``, ``arrived`` -> ... -> ``done``) carries ``x == position`` and every edge
out of ``on_`` carries ``x == end``. The pins on the later steps of a passage change no run: its
first step fires only with ``x == position`` and ``x`` is stopped in the ``go_`` steps, so ``x`` still
equals ``position`` there. A controller's ``y`` stops only in ``free`` and ``held_``, and every edge
out of those resets it (:func:`checked` runs the same checks on the model built in memory).

Why every plan of this model is safe at every instant (the waits realised e, 2e, ... before the
point, :mod:`traffic.realize`) and where it departs from the paper: docs/traffic.md.
"""

from __future__ import annotations

from fractions import Fraction

from swa.errors import Diagnostic
from swa.model import (
    Atom,
    BoundTerm,
    Channel,
    ChannelOp,
    Edge,
    GoalAtom,
    Location,
    LocationSet,
    Model,
    Process,
    Remaining,
    Reset,
    Sync,
)
from swa.wellformed import check_model
from traffic.geometry import Geometry, Stretch, analyse
from traffic.network import Leg, Network, subdivide
from traffic.scenario import Scenario

DIRECTIONS = {True: "fwd", False: "bwd"}


def car_process(car_id: str) -> str:
    return f"car{car_id}"


def queue_name(piece: str, forward: bool) -> str:
    return f"q_{piece}_{DIRECTIONS[forward]}"


def stand_name(piece: str, forward: bool) -> str:
    return f"s_{piece}_{DIRECTIONS[forward]}"


STANDING = "standing"
"""The one symbol of a stand count (a counter: its cars leave in any order)."""


def driven_piece(location: str) -> str | None:
    """The piece a car drives in ``location`` (``on_p`` or ``by_p``), else None."""
    kind, _, piece = location.partition("_")
    return piece if kind in ("on", "by") else None


class CompileError(Exception):
    """The construction built a model that swa's static checks refuse: a bug of this module (exit 70)."""

    def __init__(self, diagnostics: list[Diagnostic]) -> None:
        self.diagnostics = list(diagnostics)
        super().__init__("\n".join(str(d) for d in self.diagnostics))


def checked(model: Model) -> Model:
    """``model`` once it passes the static checks that ``swa check`` runs on a model's text
    (:func:`swa.wellformed.check_model`: names, handshakes, the ISWA condition); else :class:`CompileError`."""
    errors = [d for d in check_model(model, f"<compiled {model.name}>") if d.severity == "error"]
    if errors:
        raise CompileError(errors)
    return model


def compile_scenario(scenario: Scenario, network: Network | None = None,
                     geometry: Geometry | None = None) -> Model:
    """The swa model of ``scenario`` (its time-optimal trace is the high-level plan).

    Raises :class:`traffic.geometry.GeometryError` for a scenario the construction does not support,
    :class:`CompileError` if the model built fails swa's static checks (:func:`checked`).
    """
    network = network or subdivide(scenario)
    g = geometry or analyse(scenario, network)
    speed = scenario.params.nominal_speed
    gap = scenario.params.security_distance / speed
    lanes = {lane: g.drivers(lane) for lane in g.lanes if g.fifo(lane)}
    cars = tuple(_car(g, car_id, lanes, speed) for car_id in network.routes)
    points = tuple(_point(g, name, gap) for name in sorted(g.controlled))
    stretches = {st.name: st for st in g.stretch_of.values()}
    channels = tuple(
        channel for lane, members in lanes.items()
        for channel in (Channel(queue_name(*lane), _queue_size(g, lane, members),
                                tuple(car_process(c) for c in members)),
                        *((Channel(stand_name(*lane), g.capacity[lane], (STANDING,)),) if g.crowded(lane) else ()))
    ) + tuple(Channel(name, size, (symbol,)) for _, st in sorted(stretches.items())
              for name, size, symbol in _count_channels(g, st))
    events = sorted({e.sync.label for p in (*cars, *points) for e in p.edges if e.sync})
    return checked(Model(
        name=scenario.name,
        events=tuple(events),
        channels=channels,
        processes=(*cars, *points),
        goal=tuple(GoalAtom(car_process(c), "done") for c in network.routes),
        remaining=(
            Remaining(tuple(BoundTerm(_total(ls) / speed, f"{car_process(c)}.x") for c, ls in network.routes.items())),
            *_wait_bounds(g, speed, gap),
        ),
    ))


def point_process(point: str) -> str:
    return f"pt_{point}"


INSIDE, GONE = "inside", "gone"
"""The symbols of a stretch's counts (:func:`_count_channels`)."""


def inside_name(stretch: str, direction: str) -> str:
    """The channel counting the cars of ``direction`` that entered ``stretch`` and have not left it."""
    return f"in_{stretch}_{direction}"


def gone_name(stretch: str, direction: str) -> str:
    """The channel counting the cars counted in ``stretch`` from time 0 that have left it."""
    return f"out_{stretch}_{direction}"


def _passage_syncs(g: Geometry, car: str, index: int) -> list[Sync]:
    """The handshakes of the car's passage ``index`` (entering leg ``index``; len(legs): goal):
    first those that may have to wait (``pass_`` a point, ``enter_`` a stretch), then those that
    free something for others (``release_`` a held point, ``leave_`` a stretch; the lanes' queues
    are popped and pushed at the last of the first kind, :func:`_car`), so that a car frees
    nothing before it has all it waits for (the deadlock test relies on it,
    :mod:`traffic.deadlock`)."""
    legs = g.network.routes[car]
    rp = g.route_points[car]
    here = [rp[index]] + (list(g.goal_near[car]) if index == len(legs) else [])

    def mine(name: str) -> bool:
        return any(h.car == car and h.passage == index for h in g.holds.get(name, ()))

    checks = [Sync(f"pass_{name}", True) for name in here if name in g.controlled and not mine(name)]
    frees = [Sync(f"release_{name}_{car}", True) for name in here if name in g.controlled and mine(name)]
    frees += [Sync(f"release_{name}_{car}", True) for name in sorted(g.holds) if mine(name) and name not in here]
    return checks + frees


def waits(sync: Sync) -> bool:
    """Whether a passage's handshake may have to wait (``pass_``; :func:`_passage_syncs`)."""
    return sync.label.startswith("pass_")


def _count_channels(g: Geometry, st: Stretch) -> list[tuple[str, int, str]]:
    """The counting stretch controller as channels (name, capacity, symbol), per direction d:
    ``in_<stretch>_<d>`` holds one symbol per car of d that entered it and has not left it, and
    ``out_<stretch>_<d>`` one per car counted in it from time 0 (``st.starters``) that has left
    it; the cars of d counted there are ``|in| + starters - |out|`` (channels start empty)."""
    drivers = {"fwd": 0, "bwd": 0}
    for car, _, leave in counted_locations(g, st):
        if not counted_from_start(st, car):
            drivers[g.direction(g.network.routes[car][leave - 1])] += 1
    out = [(inside_name(st.name, d), n, INSIDE) for d, n in drivers.items() if n]
    if st.starters:
        out.append((gone_name(st.name, DIRECTIONS[st.starters[0][2]]), len(st.starters), GONE))
    return out


def _stretch_ops(g: Geometry, car: str, index: int) -> tuple[ChannelOp, ...]:
    """The counting stretch controller's part of passage ``index``: leaving a stretch counts the car
    out (pop ``in_``, or push ``out_`` for a car counted from time 0); entering one (unless counted
    from time 0) is refused while any car of the other direction is counted in it (``in_`` of that
    direction empty, ``out_`` full) and counts it in (push ``in_``). No clock: who passes the
    stretch's ends when is kept e apart by the controllers of its points (docs/traffic.md,
    "Soundness")."""
    legs = g.network.routes[car]
    ops: list[ChannelOp] = []
    st = g.in_stretch(legs[index - 1]) if index > 0 else None
    if st is not None and (index == len(legs) or g.in_stretch(legs[index]) is not st):
        d = g.direction(legs[index - 1])
        ops.append(ChannelOp(gone_name(st.name, d), True, GONE) if counted_from_start(st, car)
                   else ChannelOp(inside_name(st.name, d), False, INSIDE))
    st = g.in_stretch(legs[index]) if index < len(legs) else None
    if st is not None and index > 0 and g.in_stretch(legs[index - 1]) is not st and not counted_from_start(st, car):
        d = g.direction(legs[index])
        other = "bwd" if d == "fwd" else "fwd"
        sizes = {name: size for name, size, _ in _count_channels(g, st)}
        if inside_name(st.name, other) in sizes:
            ops += _empty_test(inside_name(st.name, other), sizes[inside_name(st.name, other)], INSIDE)
        if gone_name(st.name, other) in sizes:
            ops += _full_test(gone_name(st.name, other), sizes[gone_name(st.name, other)], GONE)
        ops.append(ChannelOp(inside_name(st.name, d), True, INSIDE))
    return tuple(ops)


def counted_from_start(st: Stretch, car: str) -> bool:
    """Whether ``car`` is counted in the stretch from time 0 (it enters without a handshake)."""
    return any(c == car for c, _, _ in st.starters)


def _wait_bounds(g: Geometry, speed: Fraction, gap: Fraction) -> tuple[Remaining, ...]:
    """Lower bounds for a car whose next passages a controller currently keeps closed to it.

    While car ``c`` has not yet made passage ``i`` (it is in a location before ``on_p``) and a
    controller that this passage handshakes with cannot take it before its clock ``y`` reaches W
    (a point controller in ``blocked``: W = e), ``c`` cannot make the
    passage before ``W - y`` from now, nor before ``x`` reaches the passage's position (clocks run
    at rate <= 1), and it still drives the rest of its route at nominal speed after it, so
    ``max(entry - x, W - y) + (total - entry)`` is admissible in such states. For the entry into a
    stretch (:func:`_against`) the condition is a car of the other direction counted in it instead.
    """
    out = []
    for car_id, i, proc, states, terms in wait_conditions(g, speed, gap):
        legs = g.network.routes[car_id]
        name, total, entry = car_process(car_id), _total(legs) / speed, legs[i].offset / speed
        before = [loc for leg in legs[:i] for loc in (f"at_{leg.piece}", f"on_{leg.piece}", *(
            (f"by_{leg.piece}",) if g.crowded((leg.piece, leg.forward)) else ()))] + [f"at_{legs[i].piece}"]
        out.append(Remaining(
            (BoundTerm(entry, f"{name}.x"), *terms),
            total - entry,
            (LocationSet(name, tuple(before)), LocationSet(proc, states)),
        ))
    return tuple(out)


def wait_conditions(g: Geometry, speed: Fraction, gap: Fraction) -> list[tuple[str, int, str, tuple[str, ...],
                                                                               tuple[BoundTerm, ...]]]:
    """``(car, passage i, controller, its closed states, terms)``: while ``car`` has not made passage
    ``i`` and the controller is in one of those states, the passage is no sooner than every term's
    ``constant - clock`` from now (:func:`_wait_bounds`; also read by :mod:`traffic.shared_bound`)."""
    out = []
    for car_id, legs in g.network.routes.items():
        for i, leg in enumerate(legs):
            closed = []  # (controller, its states, the terms that bound the car's passage)
            for sync in _passage_syncs(g, car_id, i):
                kind, _, rest = sync.label.partition("_")
                if kind == "pass":
                    proc = point_process(rest)
                    closed.append((proc, ("blocked",), (BoundTerm(gap, f"{proc}.y"),)))
                    holds = g.holds.get(rest, ())
                    if holds:  # not before the holders' passages, then e - reset more
                        closed.append((proc, _held_states(holds), tuple(
                            _passage_term(g, h.car, h.passage, gap - h.reset, speed) for h in holds)))
            st = g.in_stretch(leg)
            if st is not None and i > 0 and g.in_stretch(legs[i - 1]) is not st and not counted_from_start(st, car_id):
                closed += _against(g, car_id, i, speed, gap)
            out += [(car_id, i, proc, states, terms) for proc, states, terms in closed]
    return out


def _against(g: Geometry, car: str, index: int, speed: Fraction, gap: Fraction) -> list:
    """The cars that keep ``car``'s entry ``index`` into a stretch closed: every car ``h`` of the
    other direction, while it is counted there (:func:`counted_locations`). ``car`` cannot enter
    before ``h`` has left, when ``h``'s clock reaches the position of its leaving passage, and e
    after that when ``h`` leaves where ``car`` enters (that point's controller)."""
    legs = g.network.routes[car]
    st = g.in_stretch(legs[index])
    own = g.direction(legs[index])
    out = []
    for other, locations, leave in counted_locations(g, st):
        if other == car or g.direction(g.network.routes[other][leave - 1]) == own:
            continue
        rp = g.route_points[other]
        then = gap if rp[leave] == g.route_points[car][index] else Fraction(0)
        out.append((car_process(other), locations, (_passage_term(g, other, leave, then, speed),)))
    return out


def counted_locations(g: Geometry, st: Stretch) -> list[tuple[str, tuple[str, ...], int]]:
    """Per car that drives ``st``: (car, the locations in which it is counted there, the passage
    that leaves it). A car is counted from its entry (from time 0 when it is counted from the
    start) until that passage: driving the stretch's pieces, standing before the next one, and
    standing before the passage that leaves (``at_`` of the piece after, or ``arrived``)."""
    out = []
    for car, legs in g.network.routes.items():
        inside = [i for i, leg in enumerate(legs) if g.in_stretch(leg) is st]
        if not inside:
            continue
        first, leave = inside[0], inside[-1] + 1
        lo = 0 if counted_from_start(st, car) else first
        locations = []
        for i in range(lo, leave):
            if i > lo or lo == 0:
                locations.append(f"at_{legs[i].piece}")
            locations.append(f"on_{legs[i].piece}")
            if g.crowded((legs[i].piece, legs[i].forward)):
                locations.append(f"by_{legs[i].piece}")
        locations.append(f"at_{legs[leave].piece}" if leave < len(legs) else "arrived")
        out.append((car, tuple(locations), leave))
    return out


def _passage_term(g: Geometry, car: str, index: int, then: Fraction, speed: Fraction) -> BoundTerm:
    """``car`` makes passage ``index`` no sooner than its clock reaches it; ``then`` more after."""
    legs = g.network.routes[car]
    at = (legs[index].offset if index < len(legs) else _total(legs)) / speed
    return BoundTerm(at + then, f"{car_process(car)}.x")


def _total(legs: tuple[Leg, ...]) -> Fraction:
    return legs[-1].offset + legs[-1].length


def _car(g: Geometry, car_id: str, lanes, speed: Fraction) -> Process:
    """The car's automaton. On a lane with a stand count (:meth:`Geometry.crowded`) the car drives
    in ``on_p`` while it is counted among the cars that stand or may stand there (it may wait at
    the lane's exit: in ``at_`` of its next piece or in ``arrived``) and in ``by_p`` while it is not
    (it drives the lane through and makes its next passage the instant it reaches the exit, ``x ==
    end``). A car entering the lane is counted when there is room; when there is none it enters
    ``by_p``, or takes the count of a counted car still driving in ``on_p`` (``evict_<lane>``:
    that car goes on in ``by_p``). So a car is left uncounted only when the count is full."""
    name = car_process(car_id)
    x = f"{name}.x"
    legs = g.network.routes[car_id]
    locations: list[Location] = []
    edges: list[Edge] = []

    def stand(loc: str, index: int, position: Fraction, initial: bool = False) -> Location:
        if g.may_wait(car_id, index):
            return Location(loc, initial=initial, stopped=(x,))
        return Location(loc, initial=initial, invariant=(Atom(x, "<=", position),))

    def passage(index: int, position: Fraction, previous, here, target: str) -> None:
        """Every way to make passage ``index`` at ``position`` from ``at_`` (``arrived``: the goal,
        ``here`` None) and, after a lane driven through, from ``by_`` of the previous piece; into
        ``target`` (``on_``) and, on a lane with a stand count, into ``by_`` of ``here``."""
        syncs = _passage_syncs(g, car_id, index)
        sources = [("", f"at_{legs[index].piece}" if here else "arrived", True)]
        if index > 0 and g.crowded(previous):
            sources.append(("b", f"by_{legs[index - 1].piece}", False))
        ways = [("", target, ())]  # (tag, target, steps before the passage: (sync, channel ops))
        if here is not None and g.crowded(here):
            full = _full_test(stand_name(*here), g.capacity[here])
            ways.append(("t", f"by_{legs[index].piece}", ()))
            if g.tight:
                ways.append(("e", target, ((Sync(f"evict_{stand_name(*here)[2:]}", True), full),)))
        for source_tag, source, counted in sources:
            pops = _lane_ops(g, lanes, previous, name, push=False, counted=counted)
            for way_tag, goal, before in ways:
                pushes = _lane_ops(g, lanes, here, name, push=True, counted=goal == target) if here else ()
                chain = [*before, *((sync, ()) for sync in syncs)] or [(None, ())]
                # the step that pops the lane behind and pushes this one: the last that may wait
                k0 = len(before) + max(sum(map(waits, syncs)) - 1, 0) if syncs else 0
                test = full if way_tag == "t" else ()
                chain[k0] = (chain[k0][0], chain[k0][1] + test + pops + pushes + _stretch_ops(g, car_id, index))
                tag = source_tag + way_tag
                steps = [source] + [f"go{index}{tag}_{k}" for k in range(1, len(chain))] + [goal]
                locations.extend(Location(step, urgent=True, stopped=(x,)) for step in steps[1:-1])
                edges.extend(Edge(steps[k], steps[k + 1], guard=(Atom(x, "==", position),), sync=sync,
                                  channel_ops=ops) for k, (sync, ops) in enumerate(chain))

    previous = None
    for k, leg in enumerate(legs):
        start, end = leg.offset / speed, (leg.offset + leg.length) / speed
        here = (leg.piece, leg.forward)
        locations.append(stand(f"at_{leg.piece}", k, start, initial=k == 0))
        locations.append(Location(f"on_{leg.piece}", invariant=(Atom(x, "<=", end),)))
        if g.crowded(here):
            locations.append(Location(f"by_{leg.piece}", invariant=(Atom(x, "<=", end),)))
        if g.crowded(here) and g.tight:
            edges.append(Edge(f"on_{leg.piece}", f"by_{leg.piece}", sync=Sync(f"evict_{stand_name(*here)[2:]}", False),
                              channel_ops=(ChannelOp(stand_name(*here), False, STANDING),)))
        passage(k, start, previous, here, f"on_{leg.piece}")
        previous = here
        if k < len(legs) - 1:
            edges.append(Edge(f"on_{leg.piece}", f"at_{legs[k + 1].piece}", guard=(Atom(x, "==", end),)))
    last = legs[-1]
    end = _total(legs) / speed
    if previous in lanes or _passage_syncs(g, car_id, len(legs)):
        edges.append(Edge(f"on_{last.piece}", "arrived", guard=(Atom(x, "==", end),)))
        locations.append(stand("arrived", len(legs), end))
        passage(len(legs), end, previous, None, "done")
    else:
        edges.append(Edge(f"on_{last.piece}", "done", guard=(Atom(x, "==", end),)))
    locations.append(Location("done", stopped=(x,)))
    return Process(name, (x,), tuple(locations), tuple(edges))


def _queue_size(g: Geometry, lane, members) -> int:
    """A queue holds every car on its lane: all its drivers with a stand count, else as many as can stand."""
    return len(members) if g.crowded(lane) else min(len(members), g.capacity[lane])


def _lane_ops(g: Geometry, lanes, lane, car: str, push: bool, counted: bool) -> tuple[ChannelOp, ...]:
    """Push onto (or pop from) the lane's queue, and its stand count when the car is counted."""
    if lane not in lanes:
        return ()
    count = (ChannelOp(stand_name(*lane), push, STANDING),) if counted and g.crowded(lane) else ()
    return (ChannelOp(queue_name(*lane), push, car), *count)


def _full_test(channel: str, capacity: int, symbol: str = STANDING) -> tuple[ChannelOp, ...]:
    """Channel operations enabled only while the count ``channel`` is full (and leaving it so)."""
    return (*(ChannelOp(channel, False, symbol) for _ in range(capacity)),
            *(ChannelOp(channel, True, symbol) for _ in range(capacity)))


def _empty_test(channel: str, capacity: int, symbol: str) -> tuple[ChannelOp, ...]:
    """Channel operations enabled only while the count ``channel`` is empty (and leaving it so)."""
    return (*(ChannelOp(channel, True, symbol) for _ in range(capacity)),
            *(ChannelOp(channel, False, symbol) for _ in range(capacity)))


def _held_states(holds) -> tuple[str, ...]:
    return tuple(f"held_{k}" for k in range(1, len(holds) + 1))


def _point(g: Geometry, point: str, gap: Fraction) -> Process:
    """Passages of a point at least e apart; ``held_k`` while k cars at or near it have not passed.

    Holders past the point release it when they depart, in any order (each one sets the clock to
    how far past it is, or to 0 when others follow, to count e from the last departure); a
    holder before it passes it last, e after those (none when there are two: they cannot move).
    """
    y = f"{point_process(point)}.y"
    holds = g.holds.get(point, ())
    locations = [Location("free", initial=not holds, stopped=(y,)),
                 Location("blocked", invariant=(Atom(y, "<=", gap),))]
    edges = [
        Edge("free", "blocked", sync=Sync(f"pass_{point}", False), resets=(Reset(y, Fraction(0)),)),
        Edge("blocked", "free", guard=(Atom(y, "==", gap),), resets=(Reset(y, Fraction(0)),)),
    ]
    past = [h for h in holds if h.reset > 0]
    before = [h for h in holds if h.reset == 0]
    n = len(holds)
    for k in range(n, 0, -1):
        locations.insert(0, Location(f"held_{k}", initial=k == n, stopped=() if k < n else (y,)))
        for h in past:
            last = k == 1
            target = "blocked" if last else f"held_{k - 1}"
            reset = h.reset if n == 1 else Fraction(0)
            edges.append(Edge(f"held_{k}", target, sync=Sync(f"release_{point}_{h.car}", False),
                              resets=(Reset(y, reset),)))
    if len(before) == 1:
        h = before[0]
        edges.append(Edge("held_1", "blocked", guard=(Atom(y, ">=", gap),) if past else (),
                          sync=Sync(f"release_{point}_{h.car}", False), resets=(Reset(y, Fraction(0)),)))
    return Process(point_process(point), (y,), tuple(locations), tuple(edges))
