"""The independent validator catches every rule broken on purpose (hand-made trajectories and motions),
at every instant (issue 10), and the step-only refinement's trajectories kept in tests/regression."""

import json
from fractions import Fraction as F
from pathlib import Path

import pytest

from traffic.scenario_yaml import load, parse
from traffic.trajectory import Trajectory
from traffic.validate import check_motions, validate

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
                    " from t = 16/9 (1.77778) to t = 39/10 (3.9)")


# --- continuous time (issue 10): the rules at every instant, exactly --------------------------

REGRESSION = Path(__file__).parent / "regression"


def motions_of(**cars):
    """Motions from ``car=[(t, p), ...]`` with exact rationals."""
    return {c: tuple((F(t), F(p)) for t, p in m) for c, m in cars.items()}


def at_instants(scenario, motions, times):
    """The rules at the given instants only (what a step-only check sees)."""
    out = []
    for t in times:
        still = {c: ((F(0), _position(m, F(t))),) for c, m in motions.items()}
        out += check_motions(scenario, still)
    return out


def _position(motion, t):
    for (t0, p0), (t1, p1) in zip(motion, motion[1:], strict=False):
        if t0 <= t <= t1:
            return p0 + (p1 - p0) * (t - t0) / (t1 - t0)
    return motion[-1][1]


def rules(violations):
    return {(v.rule, v.cars, v.time) for v in violations}


def test_rule_1_overtaking_between_two_steps(scenario):
    m = motions_of(**{"1": [(0, 0), (1, 20)], "2": [(0, 10), (1, 10)]})  # car 1 drives through car 2
    assert at_instants(scenario, m, [0, 1]) == []
    (v,) = check_motions(scenario, m)
    assert (v.rule, v.cars, v.time) == ("same-section", ("1", "2"), F(1, 2)) and "0 apart on a_b" in v.message
    assert "from t = 7/20 (0.35) to t = 13/20 (0.65)" in v.message  # closer than 3
    m = motions_of(**{"1": [(0, 0), (1, 20)], "2": [(0, 10), (1, 10), (2, 30)]})  # car 1 stands at 20 after t = 1
    assert rules(check_motions(scenario, m)) == {("same-section", ("1", "2"), F(1, 2)),
                                                 ("same-section", ("1", "2"), F(3, 2))}


def test_rule_3_head_on_swap_inside_a_step(scenario):
    # car 2 (a -> c) from 5 before b to 15 past it, car 3 (c -> a) from 10 before b to 10 past it:
    # 5 + 10 and 15 + 10 apart through b at the steps, both on b_c head-on for t in (1/4, 1/2)
    other = parse(TEXT.replace("goal: 20", "goal: 60"), "tiny.yaml")
    m = motions_of(**{"2": [(0, 25), (1, 45)], "3": [(0, 20), (1, 40)]})
    assert at_instants(other, m, [0, 1]) == []
    found_ = check_motions(other, m)
    assert ("opposite", ("2", "3"), F(1, 4)) in rules(found_)
    assert "both on b_c in opposite directions, from t = 1/4 (0.25) to t = 1/2 (0.5)" in str(found_)
    assert len(found_) == 1  # through b they are 5 apart when one of them is at b


def test_rule_2_through_a_node_between_steps_at_non_dyadic_instants(scenario):
    # car 1 (a -> b -> c) crosses b at t = 2/3; car 4 (d -> b) stands 8/3 before b: 8/3 < e apart then
    drive = [(0, F(130, 7)), (1, F(250, 7))]
    m = motions_of(**{"1": drive, "4": [(0, 30 - F(8, 3))]})
    assert at_instants(scenario, m, [0, 1]) == []
    (v,) = check_motions(scenario, m)
    assert (v.rule, v.cars, v.time) == ("neighbouring", ("1", "4"), F(2, 3))
    assert v.message.startswith("8/3 (2.66667) apart through node b (b_c, d_b; security distance 3)")
    # below 3 while car 1 is within 1/3 of b, at speed 120/7: for |t - 2/3| < 7/360
    assert v.message.endswith("from t = 233/360 (0.647222) to t = 247/360 (0.686111)")
    assert check_motions(scenario, motions_of(**{"1": drive, "4": [(0, 27)]})) == []  # exactly e: allowed
    assert check_motions(scenario, motions_of(**{"1": drive, "4": [(0, 30 - F(10, 3))]})) == []


def test_a_gap_below_e_only_inside_an_interval_is_found(scenario):
    # car 2 catches up on car 1 (both on a_b) and then stops; at t = 0 and 3 they are 4 apart,
    # in between car 2 comes within 1 of car 1 at t = 2 (a breakpoint of car 2, not of car 1)
    m = motions_of(**{"1": [(0, 10), (3, 25)], "2": [(0, 6), (2, 19), (3, 21)]})
    assert at_instants(scenario, m, [0, 3]) == []
    (v,) = check_motions(scenario, m)
    assert (v.rule, v.time) == ("same-section", F(2)) and v.message.startswith("1 apart on a_b")


def test_a_car_is_on_the_road_until_the_instant_it_reaches_its_goal(scenario):
    # car 3 (c -> b -> a, goal 20: 10 before b on b_c) drives from 10 to 30 in one step and
    # reaches its goal at t = 1/2; car 2 (a -> b -> c) reaches b_c at t = 3/4: no conflict
    m = motions_of(**{"2": [(0, 15), (1, 35)], "3": [(0, 10), (1, 30)]})
    assert check_motions(scenario, m) == []
    slow = motions_of(**{"2": [(0, 15), (1, 35)], "3": [(0, 10), (1, 20)], })  # goal at t = 1: head-on
    (v,) = check_motions(scenario, slow)
    assert (v.rule, v.cars, v.time) == ("opposite", ("2", "3"), F(3, 4))
    assert "from t = 3/4 (0.75) to t = 1" in v.message
    assert at_instants(scenario, slow, [0, 1]) == []


def test_a_motion_that_ends_early_stands_still(scenario):
    m = motions_of(**{"1": [(0, 0), (2, 20)], "2": [(0, 10)]})
    assert rules(check_motions(scenario, m)) == {("same-section", ("1", "2"), F(1))}


def test_motions_must_be_motions(scenario):
    with pytest.raises(ValueError, match="not a car"):
        check_motions(scenario, motions_of(x=[(0, 0)]))
    with pytest.raises(ValueError, match="time 0"):
        check_motions(scenario, motions_of(**{"1": [(1, 0)]}))
    with pytest.raises(ValueError, match="must not decrease"):
        check_motions(scenario, motions_of(**{"1": [(0, 5), (1, 4)]}))
    with pytest.raises(ValueError, match="increase"):
        check_motions(scenario, motions_of(**{"1": [(0, 5), (0, 6)]}))


def load_regression(name):
    scenario = load(REGRESSION / f"{name}.yaml")
    data = json.loads((REGRESSION / f"{name}.json").read_text())
    steps = data["steps"]
    trajectory = Trajectory(steps, F(data["parameters"]["time_step"]),
                            {c["id"]: tuple(map(F, c["positions"])) for c in data["cars"]},
                            {c["id"]: tuple(map(F, c["speeds"])) for c in data["cars"]})
    return scenario, trajectory


@pytest.mark.parametrize("name", ["paper", "random0", "corridor"])
def test_step_only_refinements_break_the_rules_between_steps(name):
    """tests/regression: trajectories of the step-only refinement (commit 1e8a8e0); every rule holds
    at the step instants, the continuous check finds the violations of ``<name>.expected``."""
    scenario, trajectory = load_regression(name)
    dt, n = trajectory.time_step, trajectory.steps
    violations = validate(scenario, trajectory)
    assert [str(v) for v in violations] == (REGRESSION / f"{name}.expected").read_text().splitlines()
    assert violations and {v.rule for v in violations} <= {"same-section", "opposite", "neighbouring"}
    motions = {c: tuple((k * dt, p) for k, p in enumerate(ps)) for c, ps in trajectory.positions.items()}
    assert at_instants(scenario, motions, [k * dt for k in range(n + 1)]) == []


def test_regression_cases_of_the_issue():
    """The moments issue 10 names, as found."""
    def rows(name):
        return {(v.rule, v.cars, v.time) for v in validate(*load_regression(name))}
    assert ("neighbouring", ("1", "5"), F(135, 4)) in rows("paper")  # 2.7316 apart through n3
    assert ("opposite", ("3", "7"), F(12838, 587)) in rows("random0")  # head-on on n4_n6, 21.87 .. 24
    assert ("same-section", ("5", "6"), F(51)) in rows("corridor")  # 0 apart, as both reach the goal
