"""The independent validator catches every rule broken on purpose (hand-made trajectories)."""

from fractions import Fraction as F

import pytest

from traffic.scenario import parse
from traffic.trajectory import Trajectory
from traffic.validate import validate

# a --30-- b --30-- c, and b --30-- d. Path P drives a b c, Q drives c b a (opposite), R drives
# d b c (merges into b c). Loose kinematic bounds, one time unit per step, e = 3.
TEXT = """
name: tiny
params: {security_distance: 3, time_step: 1, max_speed: 10, max_acceleration: 10, max_deceleration: 10}
nodes: {a: {x: 0, y: 0}, b: {x: 1, y: 0}, c: {x: 2, y: 0}, d: {x: 1, y: 1}}
sections:
  - {from: a, to: b, length: 30}
  - {from: b, to: c, length: 30}
  - {from: d, to: b, length: 30}
paths: {P: [a, b, c], Q: [c, b, a], R: [d, b, c]}
cars:
  - {id: "1", path: P, start: 0, goal: 60}
  - {id: "2", path: P, start: 10, goal: 60}
  - {id: "3", path: Q, start: 0, goal: 20}
  - {id: "4", path: R, start: 0, goal: 40}
"""


@pytest.fixture(scope="module")
def scenario():
    return parse(TEXT, "tiny.yaml")


def drive(scenario, speeds, starts=None):
    """A trajectory from per-car speeds (steps = len of each list - 1), positions summed exactly."""
    steps = len(next(iter(speeds.values()))) - 1
    positions = {}
    for car in scenario.cars:
        p = [starts.get(car.id, car.start) if starts else car.start]
        for v in speeds[car.id][:-1]:
            p.append(p[-1] + v)
        positions[car.id] = tuple(F(x) for x in p)
    return Trajectory(steps, F(1), positions, {c: tuple(F(v) for v in vs) for c, vs in speeds.items()})


def found(violations):
    return {(v.rule, v.step, v.cars) for v in violations}


def base():
    """Valid, 9 steps: car 2 leads car 1 by 10 on P; car 3 reaches its goal (10 before b) before
    car 2 gets to b; car 4 waits at d, then enters b_c 20 behind car 1."""
    go = [0] + [10] * 9
    return {"1": list(go), "2": list(go), "3": list(go), "4": [0, 0, 0] + [10] * 7}


def test_a_valid_trajectory_has_no_violation(scenario):
    assert validate(scenario, drive(scenario, base())) == []


def test_rule_1_same_section_too_close(scenario):
    speeds = base()
    speeds["2"] = [0, 1] + [10] * 8  # step 2: car 1 at 10, car 2 at 11 on a_b
    v = found(validate(scenario, drive(scenario, speeds)))
    # 1 apart from step 2 on, also through b while car 2 is past it and car 1 not yet (t in [3.9, 4])
    assert v == {("same-section", 2, ("1", "2")), ("neighbouring", 3, ("1", "2")), ("same-section", 4, ("1", "2"))}


def test_rule_2_neighbouring_sections_across_a_node(scenario):
    speeds = base()
    speeds["2"] = [0, 10, 10, 0] + [10] * 6  # car 2 stands on b (30, start of b_c) at steps 3 and 4
    speeds["1"] = [0, 10, 10, 8, 2] + [10] * 5  # step 4: car 1 at 28 on a_b, 2 before b: 2 + 0 < 3
    v = found(validate(scenario, drive(scenario, speeds)))
    assert v == {("neighbouring", 4, ("1", "2"))}


def test_rule_2_merge_into_a_node_from_two_sections(scenario):
    speeds = base()
    speeds["4"] = [0, 10, 10, 9] + [0] * 6  # car 4 at 20 on d_b at step 3, then at 29 (1 before b)
    speeds["2"] = [0, 10, 10, 0] + [10] * 6  # car 2 stands on b (30) at steps 3 and 4
    speeds["1"] = [0, 0, 0] + [10] * 7  # car 1 waits, out of the way
    v = found(validate(scenario, drive(scenario, speeds)))
    assert ("neighbouring", 4, ("2", "4")) in v  # 0 + 1 < 3 through b
    assert ("neighbouring", 3, ("2", "4")) not in v  # 0 + 10


def test_rule_3_opposite_directions_on_one_section(scenario):
    speeds = base()
    speeds["3"] = [0] + [5] * 9  # car 3 (c -> b) is still on b_c at 10 when car 2 enters it at step 3
    v = found(validate(scenario, drive(scenario, speeds)))
    assert ("opposite", 3, ("2", "3")) in v


def test_speed_acceleration_initial_dynamics_goal(scenario):
    speeds = base()
    speeds["4"] = [0, 0, 0, 11] + [10] * 6  # speed 11 > 10 at step 3, a jump of 11 at step 3
    v = found(validate(scenario, drive(scenario, speeds)))
    assert ("speed", 3, ("4",)) in v and ("acceleration", 3, ("4",)) in v
    speeds = base()
    speeds["3"] = [-1] + [10] * 9
    assert ("speed", 0, ("3",)) in found(validate(scenario, drive(scenario, speeds)))
    t = drive(scenario, base())
    moved = Trajectory(t.steps, t.time_step, dict(t.positions, **{"1": (F(1),) + t.positions["1"][1:]}), t.speeds)
    v = found(validate(scenario, moved))
    assert ("initial", 0, ("1",)) in v and ("dynamics", 1, ("1",)) in v
    started = Trajectory(t.steps, t.time_step, t.positions, dict(t.speeds, **{"2": (F(1),) + t.speeds["2"][1:]}))
    v = found(validate(scenario, started))
    assert ("initial", 0, ("2",)) in v and ("dynamics", 1, ("2",)) in v
    slow = base()
    slow["4"] = [0] * 10
    assert found(validate(scenario, drive(scenario, slow))) == {("goal", 9, ("4",))}


def test_shape_and_horizon(scenario):
    t = drive(scenario, base())
    short = Trajectory(t.steps, t.time_step, dict(t.positions, **{"1": t.positions["1"][:-1]}), t.speeds)
    assert [v.rule for v in validate(scenario, short)] == ["shape"]
    assert validate(scenario, Trajectory(t.steps, F(2), t.positions, t.speeds))[0].rule == "shape"
    assert validate(scenario, Trajectory(86, t.time_step, t.positions, t.speeds))[0].rule == "shape"
    extra = Trajectory(t.steps, t.time_step, dict(t.positions, x=t.positions["1"]), t.speeds)
    assert validate(scenario, extra)[0].cars == ("x",)


def test_a_car_at_its_goal_has_left_the_road(scenario):
    speeds = base()
    speeds["3"] = [0, 10, 10] + [0] * 7  # car 3 stops at its goal 20 (10 from b on b_c) and stays
    assert validate(scenario, drive(scenario, speeds)) == []  # car 2 passes that spot at step 4


def test_violations_name_step_rule_and_cars(scenario):
    speeds = base()
    speeds["2"] = [0, 1] + [10] * 8
    text = str(validate(scenario, drive(scenario, speeds))[0])
    assert text == ("t = 2, step 2: same-section: cars 1, 2: 1 apart on a_b (security distance 3),"
                    " from t = 1 to t = 39/10 (3.9)")
