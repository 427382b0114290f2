"""An independent check of a plan (section 4.2, appendix A; issue 10).

It reads the plan JSON (docs/traffic.md) and the scenario and shares no code with the compiler:
a piece's driving time is read off the plan itself (``leave - enter``, the same for every car
at nominal speed).

The physical check (:func:`check_motion`): every car's ``motion`` is driven at nominal speed or
standing, from its start at time 0 to its goal at ``done``, passes the entry of each piece of its
plan exactly at that piece's ``enter`` time (and not before: it never stands on a point it is
about to pass), and all motions together obey the three rules at every instant
(:func:`traffic.validate.check_motions`, the continuous-time semantics of docs/traffic.md).

The abstraction's own promises, for every piece:

* same direction: two entries at least e (the security distance, in time units) apart;
* opposite directions: an entry at least e after every car that entered earlier the other way
  has left the piece (departed from its exit node, or reached its goal);
* no overtaking: cars leave a piece's exit node (enter their next piece, or finish) in the order
  they entered the piece; a car that starts behind a piece's exit (``behind``) leaves it first.

Plus the car's own consistency: its events follow one another in time and its waits are the gaps.
"""

from __future__ import annotations

from collections import defaultdict
from fractions import Fraction
from typing import Any

from traffic.scenario import Scenario
from traffic.validate import check_motions


def check_plan(plan: dict[str, Any], security_time: Fraction,
               behind: dict[str, tuple[str, str]] | None = None, scenario: Scenario | None = None) -> list[str]:
    """Every violation found in ``plan`` (empty when it is sound).

    ``behind`` maps a car id to the (piece, direction) whose exit the car stands at initially;
    with ``scenario``, the motions are checked too (:func:`check_motion`).
    """
    problems: list[str] = []
    visits: dict[tuple[str, str], list[tuple[Fraction, Fraction, str]]] = defaultdict(list)
    """(piece, direction) -> (enter, departure from the exit node, car)."""
    durations: dict[str, set[Fraction]] = defaultdict(set)
    for car in plan["cars"]:
        events = [(e["section"], e["direction"], Fraction(e["enter"]), Fraction(e["leave"])) for e in car["events"]]
        if [e[0] for e in events] != list(car["path"]):
            problems.append(f"car {car['id']}: events do not follow its path")
        clock = Fraction(0)
        gaps = []
        for i, (sec, direction, enter, leave) in enumerate(events):
            if enter < clock or leave <= enter:
                problems.append(f"car {car['id']}: {sec} entered at {enter}, left at {leave}, after {clock}")
            if enter > clock:
                gaps.append((sec, clock, enter))
            durations[sec].add(leave - enter)
            depart = events[i + 1][2] if i + 1 < len(events) else Fraction(car.get("done", leave))
            visits[sec, direction].append((enter, depart, str(car["id"])))
            clock = leave
        stated = [(w["section"], Fraction(w["from"]), Fraction(w["to"])) for w in car["waits"]]
        if stated != gaps:
            problems.append(f"car {car['id']}: waits {stated} are not the gaps between its events {gaps}")
    for sec, values in durations.items():
        if len(values) > 1:
            problems.append(f"{sec}: driving times differ between cars {sorted(values)}")
    problems += _entries(visits, security_time)
    first_enter = {str(c["id"]): Fraction(c["events"][0]["enter"]) for c in plan["cars"]}
    problems += _order(visits, {car: tuple(v) for car, v in (behind or {}).items()}, first_enter)
    if scenario is not None:
        problems += check_motion(plan, scenario)
    return problems


def check_motion(plan: dict[str, Any], scenario: Scenario) -> list[str]:
    """The plan's motions: each consistent with its car's plan, all safe at every instant."""
    speed = scenario.params.nominal_speed
    problems: list[str] = []
    motions = {}
    listed = {str(c["id"]) for c in plan["cars"]}
    problems += [f"car {c.id}: not in the plan" for c in scenario.cars if c.id not in listed]
    for car in plan["cars"]:
        cid = str(car["id"])
        try:
            spec = scenario.car(cid)
        except StopIteration:
            problems.append(f"car {cid}: not a car of the scenario")
            continue
        motion = [(Fraction(t), Fraction(p)) for t, p in car.get("motion", [])]
        mine = _motion_problems(cid, motion, car, spec.start, spec.goal, speed)
        problems += mine
        if not mine:
            motions[cid] = tuple(motion)
    if not problems:
        problems += [str(v) for v in check_motions(scenario, motions)]
    return problems


def _motion_problems(cid, motion, car, start: Fraction, goal: Fraction, speed: Fraction) -> list[str]:
    if not motion or motion[0] != (0, start):
        return [f"car {cid}: motion does not start at time 0 at its start {start}"]
    out = []
    for (t0, p0), (t1, p1) in zip(motion, motion[1:], strict=False):
        if t1 <= t0 or (p1 - p0) not in (0, speed * (t1 - t0)):
            out.append(f"car {cid}: from t = {t0} to {t1} it moves {p1 - p0} (expected 0 or nominal speed)")
    done = Fraction(car.get("done", motion[-1][0]))
    if motion[-1] != (done, goal):
        out.append(f"car {cid}: motion ends at t = {motion[-1][0]} at {motion[-1][1]}"
                   f" (expected its goal {goal} at done = {done})")
    if out:
        return out
    offset = start
    for k, e in enumerate(car["events"]):
        enter, leave = Fraction(e["enter"]), Fraction(e["leave"])
        reached = _first_time(motion, offset)
        if reached != enter and not (k == 0 and _last_time(motion, offset) == enter):
            out.append(f"car {cid}: reaches the entry of {e['section']} ({offset}) at t = {reached},"
                       f" leaves it at t = {_last_time(motion, offset)} (plan: enters at {enter})")
        offset += (leave - enter) * speed
    if offset != goal:
        out.append(f"car {cid}: its events end at {offset}, not at its goal {goal}")
    return out


def _first_time(motion, position: Fraction) -> Fraction | None:
    for (t0, p0), (t1, p1) in zip(motion, motion[1:], strict=False):
        if p0 <= position <= p1 and p1 > p0:
            return t0 + (position - p0) * (t1 - t0) / (p1 - p0)
        if p0 == position:
            return t0
    return motion[-1][0] if motion[-1][1] == position else None


def _last_time(motion, position: Fraction) -> Fraction | None:
    """The instant the motion leaves ``position`` (the end of its standing there)."""
    for (t0, p0), (t1, p1) in zip(motion, motion[1:], strict=False):
        if p0 <= position < p1:
            return t0 + (position - p0) * (t1 - t0) / (p1 - p0)
    return None


def _entries(visits, e: Fraction) -> list[str]:
    problems = []
    for (sec, direction), cars in visits.items():
        entries = sorted(cars)
        for (t1, _, a), (t2, _, b) in zip(entries, entries[1:], strict=False):
            if t2 - t1 < e:
                problems.append(f"{sec} {direction}: car {b} enters {t2 - t1} after car {a} (expected >= {e})")
        other = "bwd" if direction == "fwd" else "fwd"
        for t1, d1, a in entries:
            for t2, _, b in visits.get((sec, other), ()):
                if t1 <= t2 < d1 + e:
                    problems.append(f"{sec}: car {b} enters {other} at {t2}, {d1 + e - t2} too early after car {a}"
                                    f" entered {direction} at {t1} (expected >= e after it left, at {d1})")
    return problems


def _order(visits, behind, first_enter) -> list[str]:
    problems = []
    for (sec, direction), cars in visits.items():
        entries = sorted(cars)
        for (_, d1, a), (_, d2, b) in zip(entries, entries[1:], strict=False):
            if d2 < d1:
                problems.append(f"{sec} {direction}: car {b} overtakes car {a} (leaves at {d2} < {d1})")
        for car, stop in behind.items():
            if stop == (sec, direction):
                problems += [
                    f"{sec} {direction}: car {other} overtakes car {car}, which starts at its exit"
                    for _, depart, other in entries if depart < first_enter[car]
                ]
    return problems
