"""An independent check of a plan against the rules of the abstraction (section 4.2, appendix A).

It reads only the plan JSON (docs/traffic.md) and shares no code with the compiler: a piece's
driving time is read off the plan itself (``leave - enter``, the same for every car at nominal
speed). Rules, for every piece:

* same direction: two entries at least e (the security distance, in time units) apart;
* opposite directions: an entry at least length + e after every earlier entry the other way;
* no overtaking: cars leave a piece's exit node (enter their next piece, or finish) in the order
  they entered the piece; a car that starts behind a piece's exit (``behind``) leaves it first.

Plus the car's own consistency: its events follow one another in time and its waits are the gaps.
"""

from __future__ import annotations

from collections import defaultdict
from fractions import Fraction
from typing import Any


def check_plan(plan: dict[str, Any], security_time: Fraction,
               behind: dict[str, tuple[str, str]] | None = None) -> list[str]:
    """Every violation found in ``plan`` (empty when it is sound).

    ``behind`` maps a car id to the (piece, direction) whose exit the car stands at initially.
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
    problems += _entries(visits, durations, security_time)
    first_enter = {str(c["id"]): Fraction(c["events"][0]["enter"]) for c in plan["cars"]}
    problems += _order(visits, {car: tuple(v) for car, v in (behind or {}).items()}, first_enter)
    return problems


def _entries(visits, durations, e: Fraction) -> list[str]:
    problems = []
    for (sec, direction), cars in visits.items():
        entries = sorted(cars)
        for (t1, _, a), (t2, _, b) in zip(entries, entries[1:], strict=False):
            if t2 - t1 < e:
                problems.append(f"{sec} {direction}: car {b} enters {t2 - t1} after car {a} (expected >= {e})")
        other = "bwd" if direction == "fwd" else "fwd"
        length = min(durations[sec])
        for t1, _, a in entries:
            for t2, _, b in visits.get((sec, other), ()):
                if t1 <= t2 < t1 + length + e:
                    problems.append(f"{sec}: car {b} enters {other} {t2 - t1} after car {a} entered {direction}"
                                    f" (expected >= length + e = {length + e})")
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
