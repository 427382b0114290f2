"""Compile a traffic scenario into a network of stopwatch automata (section 4.2, appendix A).

* one process ``car<id>`` per car with a progress clock ``x`` (distance driven, divided by the
  nominal speed): per leg ``at_<piece>`` (standing at the piece's entry node, ``x`` stopped),
  ``on_<piece>`` (driving at nominal speed) and finally ``done``;
* one process ``<piece>`` per piece driven by two or more cars (the paper: intersections only),
  with clock ``y`` reset at every entry: ``free`` / ``blocked_<dir>`` / ``semifree_<dir>``.
  Entries in one direction are at least e apart; an entry in the other direction waits until
  the last car has left and e more (length + e after the last entry, appendix A);
* one FIFO channel ``q_<piece>_<dir>`` per directed piece where two or more cars may stand at
  its exit: a car pushes itself when it reaches the exit and pops itself when it enters its next
  piece, so cars leave a node in the order they reached it (no overtaking);
* goal: every car ``done``; declared bounds: ``remaining >= max(total_i - car_i.x)``, the paper's
  ``keepExploring`` (appendix B), and one conditional bound per car and controlled piece ahead
  of it that a controller currently closes to the car (:func:`_wait_bounds`).

Where and why this departs from the paper: docs/traffic.md, "Deviations".
"""

from __future__ import annotations

from fractions import Fraction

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
from traffic.network import Leg, Network, subdivide
from traffic.scenario import Scenario

DIRECTIONS = {True: "fwd", False: "bwd"}


def car_process(car_id: str) -> str:
    return f"car{car_id}"


def enter_event(piece: str, forward: bool) -> str:
    return f"enter_{piece}_{DIRECTIONS[forward]}"


def queue_name(piece: str, forward: bool) -> str:
    return f"q_{piece}_{DIRECTIONS[forward]}"


def compile_scenario(scenario: Scenario, network: Network | None = None) -> Model:
    """The swa model of ``scenario`` (its time-optimal trace is the high-level plan)."""
    network = network or subdivide(scenario)
    speed = scenario.params.nominal_speed
    queues = exit_queues(network)
    controlled = {p.name for p in network.pieces if sum(map(len, network.users(p.name).values())) >= 2}
    cars = tuple(
        _car(car_id, legs, network.behind.get(car_id), queues, controlled, speed)
        for car_id, legs in network.routes.items()
    )
    controllers = tuple(
        _controller(p.name, network.users(p.name), p.length / speed, scenario.params.security_distance / speed)
        for p in network.pieces
        if p.name in controlled
    )
    channels = tuple(
        Channel(queue_name(piece, fwd), len(members), tuple(car_process(c) for c in members))
        for (piece, fwd), members in queues.items()
    )
    init = _init(network, queues)
    events = tuple(
        enter_event(p.name, fwd) for p in network.pieces if p.name in controlled
        for fwd, users in network.users(p.name).items() if users
    )
    return Model(
        name=scenario.name,
        events=events,
        channels=channels,
        processes=(*init, *cars, *controllers),
        goal=tuple(GoalAtom(car_process(c), "done") for c in network.routes),
        remaining=(
            Remaining(tuple(BoundTerm(_total(ls) / speed, f"{car_process(c)}.x") for c, ls in network.routes.items())),
            *_wait_bounds(network, controlled, speed, scenario.params.security_distance / speed),
        ),
    )


def _wait_bounds(network: Network, controlled: set[str], speed: Fraction, gap: Fraction) -> tuple[Remaining, ...]:
    """Lower bounds for a car that must still enter a piece its controller keeps closed to it.

    While car ``c`` has not yet entered piece ``p`` (it is in a location before ``on_p``) and the
    controller of ``p`` is in ``blocked_d``/``semifree_d`` of the other direction, ``c`` cannot enter
    before ``y`` reaches length + e (the controller's way back to ``free``; entries of the other
    direction only push it later); in ``blocked`` of its own direction, not before ``y`` reaches e.
    ``c`` cannot reach the entry before ``x`` reaches it either (clocks run at rate <= 1), and
    after entering it still drives the rest of its route at nominal speed, so
    ``max(entry - x, wait - y) + (total - entry)`` is admissible in such states. It makes the search
    see the forced waits at intersections that the largest remaining distance ignores.
    """
    out = []
    for car_id, legs in network.routes.items():
        name, total = car_process(car_id), _total(legs) / speed
        before: list[str] = []
        for leg in legs:
            before.append(f"at_{leg.piece}")
            if leg.piece in controlled:
                users = network.users(leg.piece)
                length, entry = network.piece(leg.piece).length / speed, leg.offset / speed
                own, other = DIRECTIONS[leg.forward], DIRECTIONS[not leg.forward]
                closed = ([((f"blocked_{other}", f"semifree_{other}"), length + gap), ((f"blocked_{own}",), gap)]
                          if users[True] and users[False] else [(("blocked",), gap)])
                for states, wait in closed:
                    out.append(Remaining(
                        (BoundTerm(entry, f"{name}.x"), BoundTerm(wait, f"{leg.piece}.y")),
                        total - entry,
                        (LocationSet(name, tuple(before)), LocationSet(leg.piece, states)),
                    ))
            before.append(f"on_{leg.piece}")
    return tuple(out)


def exit_queues(network: Network) -> dict[tuple[str, bool], list[str]]:
    """Directed piece -> the cars that may stand at its exit, when there are two or more.

    A car stands at the exit of every leg (at the last one it waits, in ``arrived``, until the
    cars ahead of it have left its goal node), and at the exit of the piece it starts behind
    (``Network.behind``).
    """
    members: dict[tuple[str, bool], list[str]] = {}
    for car_id, legs in network.routes.items():
        stops = [(leg.piece, leg.forward) for leg in legs]
        if car_id in network.behind:
            stops.insert(0, network.behind[car_id])
        for stop in stops:
            members.setdefault(stop, []).append(car_id)
    return {k: v for k, v in members.items() if len(v) >= 2}


def _total(legs: tuple[Leg, ...]) -> Fraction:
    return legs[-1].offset + legs[-1].length


def _car(car_id, legs, behind, queues, controlled, speed) -> Process:
    name = car_process(car_id)
    x = f"{name}.x"
    locations: list[Location] = []
    edges: list[Edge] = []
    stands_behind = behind if behind in queues else None
    for k, leg in enumerate(legs):
        start, end = leg.offset / speed, (leg.offset + leg.length) / speed
        here = (leg.piece, leg.forward)
        locations.append(Location(f"at_{leg.piece}", initial=k == 0, stopped=(x,)))
        locations.append(Location(f"on_{leg.piece}", invariant=(Atom(x, "<=", end),)))
        previous = (legs[k - 1].piece, legs[k - 1].forward) if k else stands_behind
        edges.append(Edge(
            f"at_{leg.piece}", f"on_{leg.piece}",
            guard=(Atom(x, "==", start),),
            sync=Sync(enter_event(*here), True) if leg.piece in controlled else None,
            channel_ops=(ChannelOp(queue_name(*previous), False, name),) if previous in queues else (),
        ))
        queued = (ChannelOp(queue_name(*here), True, name),) if here in queues else ()
        last = k == len(legs) - 1
        target = f"at_{legs[k + 1].piece}" if not last else "arrived" if queued else "done"
        edges.append(Edge(f"on_{leg.piece}", target, guard=(Atom(x, "==", end),), channel_ops=queued))
        if last and queued:
            locations.append(Location("arrived", stopped=(x,)))
            edges.append(Edge("arrived", "done", channel_ops=(ChannelOp(queue_name(*here), False, name),)))
    locations.append(Location("done", stopped=(x,)))
    return Process(name, (x,), tuple(locations), tuple(edges))


def _controller(piece: str, users: dict[bool, list[str]], length: Fraction, gap: Fraction) -> Process:
    """Free / blocked / semi-free (appendix A, figure "intersection automaton").

    ``blocked_d``: a car just entered in direction d, nobody may enter for ``gap`` (= e);
    ``semifree_d``: one more car may enter in direction d; after length + e without entry the
    section is empty and ``free`` again. With a single direction, semi-free and free allow the
    same entries, so the automaton is just free <-> blocked.
    """
    y = f"{piece}.y"
    directions = [fwd for fwd in (True, False) if users[fwd]]
    free = Location("free", initial=True, stopped=(y,))
    locations = [free]
    edges = []
    for fwd in directions:
        d = DIRECTIONS[fwd]
        enter = Sync(enter_event(piece, fwd), False)
        reset = (Reset(y, Fraction(0)),)
        if len(directions) == 1:
            locations.append(Location("blocked", invariant=(Atom(y, "<=", gap),)))
            edges += [
                Edge("free", "blocked", sync=enter, resets=reset),
                Edge("blocked", "free", guard=(Atom(y, "==", gap),), resets=reset),
            ]
            continue
        blocked, semi = f"blocked_{d}", f"semifree_{d}"
        locations += [
            Location(blocked, invariant=(Atom(y, "<=", gap),)),
            Location(semi, invariant=(Atom(y, "<=", length + gap),)),
        ]
        edges += [
            Edge("free", blocked, sync=enter, resets=reset),
            Edge(blocked, semi, guard=(Atom(y, "==", gap),)),
            Edge(semi, blocked, sync=enter, resets=reset),
            Edge(semi, "free", guard=(Atom(y, "==", length + gap),), resets=reset),
        ]
    return Process(piece, (y,), tuple(locations), tuple(edges))


def _init(network: Network, queues) -> tuple[Process, ...]:
    """Cars that start inside a section stand at the exit of the piece behind them: an urgent
    first move puts them in its queue before anyone can reach that exit (time 0)."""
    pushes = tuple(
        ChannelOp(queue_name(*network.behind[c]), True, car_process(c))
        for c in network.routes if network.behind.get(c) in queues
    )
    if not pushes:
        return ()
    return (Process("init", (), (Location("setup", initial=True, urgent=True), Location("ready")),
                    (Edge("setup", "ready", channel_ops=pushes),)),)
