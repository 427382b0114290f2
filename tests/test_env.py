"""LayeredTraffic-v0 (learn.mdp.env): spaces, observation layout, dynamics, the three rules, rewards,
truncation, reset, initial distribution, check_env and render, on hand-set states of the paper's
network."""

from __future__ import annotations

import warnings
from fractions import Fraction
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import learn  # noqa: F401  (registers LayeredTraffic-v0)
from learn.mdp.dynamics import Cars, Rewards, collides
from learn.mdp.env import LayeredTrafficEnv
from learn.mdp.initial import InitialState, sample_instance
from learn.mdp.layout import default_layout

LAYOUT = default_layout()
CARS = {c: k for k, c in enumerate(LAYOUT.car_ids)}  # "1".."9" -> index 0..8


def state(**cars: tuple[float, float]) -> dict[str, np.ndarray]:
    """An explicit initial state: car name c<id> -> (position, speed); other cars absent."""
    present, position, speed = np.zeros(9, bool), np.zeros(9), np.zeros(9)
    for name, (x, v) in cars.items():
        k = CARS[name[1:]]
        present[k], position[k], speed[k] = True, x, v
    return {"present": present, "position": position, "speed": speed}


def env_at(**cars: tuple[float, float]) -> tuple[LayeredTrafficEnv, np.ndarray]:
    env = LayeredTrafficEnv()
    obs, _ = env.reset(options={"state": state(**cars)})
    return env, obs


def slot(obs: np.ndarray, piece: str, s: int) -> np.ndarray:
    p = LAYOUT.piece_names.index(piece)
    return obs.reshape(24, 6, 5)[p, s]


def test_layout_is_the_paper_network_subdivided():
    assert LAYOUT.n_pieces == 24 and LAYOUT.slots == 6 and LAYOUT.obs_size == 720 and LAYOUT.n_cars == 9
    assert LAYOUT.piece_names[:3] == ("n0_n1_1", "n0_n1_2", "n0_n1_3")
    assert LAYOUT.goal[CARS["9"]] == 150 and LAYOUT.goal[CARS["3"]] == pytest.approx(162.4264)
    assert LAYOUT.car_code.tolist()[0] == [-1, -1] and LAYOUT.car_code.tolist()[4] == [0, 0]
    assert LAYOUT.car_code.tolist()[8] == [1, 1]


def test_spaces_and_registration():
    env = gym.make("LayeredTraffic-v0")
    assert env.observation_space.shape == (720,) and env.observation_space.dtype == np.float32
    assert env.action_space.shape == (9,) and env.action_space.low.min() == -1 and env.action_space.high.max() == 1
    obs, _ = env.reset(seed=0)
    assert obs.shape == (720,) and obs.dtype == np.float32 and env.observation_space.contains(obs)


def test_observation_layout_on_a_hand_set_state():
    # cars 1 and 2 on n0_n1_2 (path P0 positions 6..12), car 7 on n4_n6 driven backwards (P2 30..60);
    # speeds 9/4, 9/8, 9/16 are 1, 1/2, 1/4 of max_speed = 9/4
    _, obs = env_at(c1=(6.0, 1.125), c2=(10.0, 2.25), c7=(35.0, 0.5625))
    front, back = slot(obs, "n0_n1_2", 0), slot(obs, "n0_n1_2", 1)
    np.testing.assert_allclose(front, [4 / 6, 1.0, -1, 0, 1], rtol=1e-6)  # car 2 (index 1) is ahead
    np.testing.assert_allclose(back, [0.0, 0.5, -1, -1, 1], rtol=1e-6)
    np.testing.assert_allclose(slot(obs, "n4_n6", 0), [5 / 30, 0.25, 1, -1, 1], rtol=1e-6)
    assert np.count_nonzero(obs) == 13  # car 1 has position 0 in its piece; everything else is zero


def test_dynamics_position_then_speed():
    env, _ = env_at(c1=(6.0, 1.0), c4=(20.0, 1.0), c9=(50.0, 2.0))
    action = np.zeros(9, np.float32)
    action[CARS["1"]], action[CARS["4"]], action[CARS["9"]] = 1.0, -0.5, 1.0
    action[CARS["5"]] = 1.0  # absent: ignored
    _, _, terminated, truncated, info = env.step(action)
    assert not terminated and not truncated
    k1, k4, k9, k5 = (CARS[c] for c in "1495")
    # time_step 1: position += speed (6 + 1, 20 + 1, 50 + 2); speed += a * 1/2, clipped to [0, 9/4]:
    # 1 + 1/2, 1 - 1/4, 2 + 1/2 -> 9/4 (clipped)
    assert info["position"][[k1, k4, k9, k5]].tolist() == [7.0, 21.0, 52.0, 0.0]
    assert info["speed"][[k1, k4, k9, k5]].tolist() == [1.5, 0.75, 2.25, 0.0]


def test_deceleration_stops_at_zero_and_finished_cars_leave_the_road():
    # car 7 (goal 138) at 137.875, speed 1/4, brakes fully: 1/4 - 1/2 is clipped to 0. It crosses
    # its goal 1/2 time unit into the step (137.875 + 0.5 / 4 = 138); car 8 (speed 9/4) is then
    # 3.125 behind it (133.75 + 9/8 = 134.875). Car 8 ends the step at 133.75 + 9/4 = 136, 1.875
    # behind where car 7 stood and 2.125 behind where it would be (138.125): only car 7 having
    # left the road keeps this step free of a collision
    env, _ = env_at(c7=(137.875, 0.25), c8=(133.75, 2.25))
    action = np.zeros(9, np.float32)
    action[CARS["7"]] = -1.0
    obs, _, terminated, _, info = env.step(action)
    assert not terminated and not info["collision"]
    assert info["on_road"][CARS["7"]] == np.False_ and info["speed"][CARS["7"]] == 0.0
    assert info["position"][CARS["8"]] == 136.0 and info["speed"][CARS["8"]] == 2.25
    assert np.count_nonzero(obs.reshape(24, 6, 5)[..., 4]) == 1


@pytest.mark.parametrize(
    "cars, mover",
    [
        # (time_step 1: a car drives its speed in one step)
        # rule 1, same directed piece: car 1 (speed 3/2) closes from 4 to 2.5 behind car 2 on n0_n1_2
        ({"c1": (6.0, 1.5), "c2": (10.0, 0.0)}, "1"),
        # rule 2, neighbouring pieces, same direction: car 7 on n5_n8 (shared with P1), car 4 on
        # n8_n10_1 right after it on P1: gap (30 - 27) + 1 = 4, then (30 - 29) + 1 = 2
        ({"c7": (117.0, 2.0), "c4": (133.4264, 0.0)}, "7"),
        # rule 2, neighbouring pieces, opposite directions: car 1 on n3_n4 and car 7 on n4_n6
        # backwards both head for n4: gap 1.4264 + 2, then 1.4264 + 1.5
        ({"c1": (101.0, 0.0), "c7": (58.0, 0.5)}, "7"),
        # rule 3, one piece in both directions: car 1 (speed 2) enters n4_n6 at 102.4264 0.7132 into
        # the step while car 7 stands on it 20 from n4
        ({"c1": (101.0, 2.0), "c7": (40.0, 0.0)}, "1"),
    ],
    ids=["same-directed-piece", "neighbours-same-direction", "neighbours-head-on", "opposite-directions"],
)
def test_each_rule_terminates_with_minus_100(cars, mover):
    env, _ = env_at(**cars)
    _, reward, terminated, truncated, info = env.step(np.zeros(9, np.float32))
    assert terminated and not truncated and info["collision"] and not info["success"]
    assert -100 <= reward <= -100 + 2  # -100 plus the shaping terms, each in [0, 1]
    assert info["on_road"][CARS[mover]]


def test_collision_table_knows_the_rule_of_each_case():
    def cars(**pos: float) -> Cars:
        s = state(**{k: (v, 0.0) for k, v in pos.items()})
        return InitialState(s["present"], s["position"], s["speed"]).cars()

    assert collides(LAYOUT, cars(c7=119.0, c4=133.4264))  # rule 2, diverging at n8
    assert not collides(LAYOUT, cars(c7=119.0, c1=133.4264))  # car 1 never drives n5_n8
    assert collides(LAYOUT, cars(c1=103.0, c7=58.0))  # rule 3 at any distance
    assert not collides(LAYOUT, cars(c1=6.0, c4=6.0))  # different paths, different pieces
    # merging into n1 from n0 and n2: 1 + 1.5 = 2.5 < e through the node (the validator's rule)
    assert collides(LAYOUT, cars(c1=29.0, c4=28.5))
    assert not collides(LAYOUT, cars(c1=28.0, c4=28.5))
    # diverging at n3 onto n3_n4 and n3_n5: 1 + 1 = 2 < e
    assert collides(LAYOUT, cars(c1=61.0, c4=61.0))
    assert not collides(LAYOUT, cars(c1=62.0, c4=61.0))


def test_success_gives_2000_and_terminates():
    env, _ = env_at(c9=(149.0, 1.0), c1=(140.0, 2.0))
    _, reward, terminated, _, info = env.step(np.zeros(9, np.float32))
    assert not terminated and info["on_road"][CARS["1"]] and not info["on_road"][CARS["9"]]
    for _ in range(10):
        _, reward, terminated, truncated, info = env.step(np.ones(9, np.float32))
        if terminated:
            break
    assert terminated and not truncated and info["success"]
    assert reward == 2000 + 1.0 + 1.0  # full speed, no pair left: both shaping terms are 1


def test_truncation_at_85_steps():
    env, _ = env_at(c1=(0.0, 0.0))
    stop = -np.ones(9, np.float32)
    for t in range(1, 86):
        _, reward, terminated, truncated, _ = env.step(stop)
        assert not terminated and truncated == (t == 85)
        assert reward == 1.0  # standing still, alone: speed term 0, distance term 1


def test_reward_bound():
    rewards = Rewards()
    rewards.check_bound(85)
    assert 85 * (rewards.speed_weight + rewards.distance_weight) < rewards.success
    with pytest.raises(ValueError):
        Rewards(speed_weight=20.0, distance_weight=4.0).check_bound(85)
    # on random episodes: no step but a success step earns more than the two shaping weights,
    # and a return reaches 2000 exactly when the episode succeeds
    env = LayeredTrafficEnv()
    rng = np.random.default_rng(0)
    for seed in range(60):
        env.reset(seed=seed)
        total, done = 0.0, False
        while not done:
            _, r, terminated, truncated, info = env.step(rng.uniform(-1, 1, 9).astype(np.float32))
            assert r <= 2 or info["success"]
            total, done = total + r, terminated or truncated
        assert (total >= 2000) == info["success"]


def test_reset_is_reproducible_and_accepts_explicit_states():
    env = LayeredTrafficEnv()
    a, info_a = env.reset(seed=7)
    env.step(env.action_space.sample())
    b, info_b = env.reset(seed=7)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(info_a["position"], info_b["position"])
    c, _ = env.reset(seed=8)
    assert not np.array_equal(a, c)
    with pytest.raises(ValueError, match="security distance"):
        env.reset(options={"state": state(c1=(6.0, 0.0), c2=(8.0, 0.0))})
    with pytest.raises(ValueError, match="at least one"):
        env.reset(options={"state": state()})
    with pytest.raises(ValueError, match="goal"):
        env.reset(options={"state": state(c9=(150.0, 0.0))})


@pytest.mark.slow
def test_initial_distribution_is_the_traffic_random_instances():
    rng = np.random.default_rng(1)
    draws = [sample_instance(LAYOUT, rng) for _ in range(1500)]
    present = np.array([d.present for d, _ in draws])
    # 0.8 per car, then conditioned on a safe draw (traffic redraws the presence flags too, and
    # crowded draws are rejected more often): a little under 0.8
    assert present.any(1).all() and 0.75 < present.mean() < 0.8
    two_thirds = np.array([2 / 3 * float(LAYOUT.scenario.path_length(c.path)) for c in LAYOUT.scenario.cars])
    for d, instance in draws:
        assert not collides(LAYOUT, d.cars())
        np.testing.assert_array_equal(InitialState.from_scenario(LAYOUT, instance).position, d.position)
        assert d.to_scenario(LAYOUT).cars == instance.cars  # exact decimals both ways
        p = d.present
        assert np.all(d.position[p] < two_thirds[p]) and np.all(d.position[p] >= 0)
        assert np.all((d.speed[p] >= 0) & (d.speed[p] <= 1))  # traffic draws in [0, nominal speed]
        for first in (0, 3, 6):  # the cars of one path keep the order of their goals
            on_path = d.position[first:first + 3][p[first:first + 3]]
            assert np.all(np.diff(on_path) > 0)
    speeds = np.concatenate([d.speed[d.present] for d, _ in draws])
    assert speeds.min() == 0 and speeds.max() == 1


def test_env_instance_is_the_scenario_of_its_initial_state():
    env = LayeredTrafficEnv()
    _, info = env.reset(seed=3)
    np.testing.assert_array_equal(InitialState.from_scenario(LAYOUT, env.instance).position, info["position"])
    env.reset(options={"state": state(c2=(7.5, 0.3))})
    assert [(c.id, c.start, c.speed) for c in env.instance.cars] == [("2", Fraction(15, 2), Fraction(3, 10))]


def test_check_env_passes_without_warnings():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(gym.make("LayeredTraffic-v0", render_mode="rgb_array").unwrapped)
        check_env(gym.make("LayeredTraffic-v0").unwrapped)


def test_render_returns_an_rgb_image():
    env = LayeredTrafficEnv(render_mode="rgb_array")
    env.reset(options={"state": state(c1=(6.0, 1.0), c7=(35.0, 0.5))})
    image = env.render()
    assert image.ndim == 3 and image.shape[2] == 3 and image.dtype == np.uint8
    assert image.shape[:2] == (440, 640)
    assert len(np.unique(image.reshape(-1, 3), axis=0)) > 3  # road, nodes, cars on white
    assert LayeredTrafficEnv().render() is None


def test_scenario_from_a_path_or_the_environment_variable(monkeypatch, tmp_path):
    from learn.mdp.distributions import SCENARIO_ENV, default_scenario_path

    path = default_scenario_path()
    env = gym.make("LayeredTraffic-v0", scenario=str(path))
    assert env.observation_space.shape == (720,)
    monkeypatch.setenv(SCENARIO_ENV, str(path))
    assert default_scenario_path() == path
    monkeypatch.setenv(SCENARIO_ENV, str(tmp_path / "missing.yaml"))
    monkeypatch.chdir(tmp_path)  # not the working directory's copy: the checkout's, found from the module
    checkout = Path(__file__).resolve().parent.parent / "models/traffic/paper.yaml"
    assert default_scenario_path().resolve() == checkout.resolve()
