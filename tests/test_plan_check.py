"""The plan checker drives a plan's motions and rejects every plan that is unsafe at some instant,
or whose motion does not match its events (issue 10). Bad plans are built by hand from the
plans issue 10 found (before the sound abstraction), good ones come from the planner."""

from __future__ import annotations

from fractions import Fraction

import pytest

from traffic.plan import find_plan, to_json
from traffic.plan_check import check_motion
from traffic.scenario_yaml import load


def straight(car_id: str, pieces: list[tuple[str, str, int]], t0: int = 0, start: int = 0) -> dict:
    """A car driving its pieces (name, direction, length) without a stop, leaving at ``t0``."""
    events, t = [], t0
    for name, direction, length in pieces:
        events.append({"section": name, "direction": direction, "enter": str(t), "leave": str(t + length)})
        t += length
    waits = [{"section": pieces[0][0], "from": "0", "to": str(t0)}] if t0 else []
    motion = [["0", str(start)]] + ([[str(t0), str(start)]] if t0 else []) + [[str(t), str(start + t - t0)]]
    return {"id": car_id, "path": [p[0] for p in pieces], "events": events, "waits": waits, "done": str(t),
            "motion": motion}


X = [("a_p", "fwd", 5), ("p_m", "fwd", 10), ("m_q", "fwd", 10), ("q_c", "fwd", 5)]
Y = [("d_q", "fwd", 5), ("m_q", "bwd", 10), ("p_m", "bwd", 10), ("p_f", "fwd", 5)]


def test_head_on_through_a_single_lane_is_rejected():
    """Issue 10's 33: X and Y enter the single lane at once and swap places through each other at m
    (at 15, both at m: never on one section, but 0 apart through m)."""
    plan = {"status": "reached", "cars": [straight("X", X), straight("Y", Y)]}
    problems = check_motion(plan, load("models/traffic/single_lane.yaml"))
    assert any("neighbouring: cars X, Y: 0 apart through node m" in p for p in problems)


def test_one_after_the_other_is_accepted():
    plan = {"status": "reached", "cars": [straight("X", X), straight("Y", Y, t0=23)]}
    assert check_motion(plan, load("models/traffic/single_lane.yaml")) == []
    early = {"status": "reached", "cars": [straight("X", X), straight("Y", Y, t0=22)]}
    problems = check_motion(early, load("models/traffic/single_lane.yaml"))
    assert any("neighbouring" in p for p in problems)  # Y reaches q 2 after X passed it (rule 2 at q)


def test_four_cars_at_one_node_at_once_are_rejected():
    """Issue 10's 40: all four pass o at 20."""
    cars = [straight(c, [(f"{a}_o", "fwd", 20), (f"o_{b}", "fwd", 20)]) for c, a, b in
            (("N", "n1", "s1"), ("S", "s2", "n2"), ("E", "e2", "w1"), ("W", "w2", "e1"))]
    problems = check_motion({"status": "reached", "cars": cars}, load("models/traffic/four_way.yaml"))
    assert any("neighbouring" in p for p in problems)


def test_driving_through_a_standing_car_is_rejected():
    """Issue 10's 39 on opposite_start: B drives p_q while C still stands on it."""
    scenario = load("models/traffic/opposite_start.yaml")
    a = straight("A", [("a_p", "fwd", 5), ("p_q_1", "fwd", 10), ("p_q_2", "fwd", 10), ("q_c", "fwd", 5)], t0=31)
    b = straight("B", [("d_q", "fwd", 8), ("p_q_2", "bwd", 10), ("p_q_1", "bwd", 10), ("p_f", "fwd", 5)])
    c = straight("C", [("p_q_2", "fwd", 10), ("q_c", "fwd", 5)], t0=21, start=15)
    problems = check_motion({"status": "reached", "cars": [a, b, c]}, scenario)
    assert any("opposite" in p and "B, C" in p for p in problems)


def test_motion_must_match_the_plan():
    scenario = load("models/traffic/single_lane.yaml")
    doc = to_json(find_plan(scenario))
    y = next(c for c in doc["cars"] if c["waits"])
    assert y["motion"] == [["0", "0"], ["2", "2"], ["25", "2"], ["53", "30"]]  # stands e before q (or p)
    assert check_motion(doc, scenario) == []
    other = [c for c in doc["cars"] if c is not y]

    def problems(motion):
        return check_motion({"status": "reached", "cars": [*other, dict(y, motion=motion)]}, scenario)

    end = y["motion"][-1]
    assert any("expected 0 or nominal speed" in p for p in problems([["0", "0"], ["1", "2"], ["24", "2"], end]))
    assert any("reaches the entry of" in p and "at t = 5," in p
               for p in problems([["0", "0"], ["5", "5"], [str(Fraction(end[0]) - 25), "5"], end]))
    assert any("expected its goal" in p for p in problems(y["motion"][:-1]))
    assert check_motion({"status": "reached", "cars": other}, scenario) == [f"car {y['id']}: not in the plan"]


@pytest.mark.parametrize("name", ["single_lane", "opposite_start", "four_way", "merge", "crossing"])
def test_planned_motions_pass_and_stand_e_before_the_point(name):
    scenario = load(f"models/traffic/{name}.yaml")
    doc = to_json(find_plan(scenario, timeout=30))
    assert check_motion(doc, scenario) == []
    e = scenario.params.security_distance
    waits = 0
    for car in doc["cars"]:
        entry, position = {}, scenario.car(car["id"]).start
        for ev in car["events"]:
            entry[ev["section"]] = position
            position += Fraction(ev["leave"]) - Fraction(ev["enter"])
        motion = car["motion"]
        stands = {(Fraction(t1), Fraction(p)) for (_, p), (t1, q) in zip(motion, motion[1:], strict=False) if p == q}
        for w in car["waits"]:
            if w["section"] != car["path"][0]:  # not at its start: e before the point, until e before passing
                waits += 1
                assert (Fraction(w["to"]) - e, entry[w["section"]] - e) in stands
    assert waits >= 1
