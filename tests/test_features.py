"""Optional per-car observation features (learn.mdp.features, issue 13 point 4; the wrappers of
learn.mdp.wrappers): decoded from the 720 numbers, checked against the env's own state and dynamics."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import learn  # noqa: F401
from learn.mdp import features as F
from learn.mdp.dynamics import Cars, min_gap
from learn.mdp.vector_env import LayeredTrafficVectorEnv
from learn.mdp.wrappers import CarFeatures, VectorCarFeatures

N_FEATURES = F.PER_CAR * 9


def _rollout(env, seed, rng):
    """(obs, info) of every state of one episode under random actions."""
    obs, info = env.reset(seed=seed)
    states = [(obs, info)]
    while True:
        obs, _, terminated, truncated, info = env.step(rng.uniform(-1, 1, 9).astype(np.float32))
        if terminated or truncated:
            return states
        states.append((obs, info))


def test_check_env_passes_in_both_modes():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(gym.make("LayeredTraffic-v0").unwrapped)
        warnings.filterwarnings("ignore", ".*The environment .* is different from the unwrapped version")  # wrapped
        check_env(CarFeatures(gym.make("LayeredTraffic-v0").unwrapped))
    assert gym.make("LayeredTraffic-v0").observation_space.shape == (720,)
    assert CarFeatures(gym.make("LayeredTraffic-v0")).observation_space.shape == (720 + N_FEATURES,)


def test_road_mask_and_decoded_cars_match_the_env_state():
    env = CarFeatures(gym.make("LayeredTraffic-v0"))
    layout, rng = env.unwrapped.layout, np.random.default_rng(0)
    seen_off_road = 0
    for seed in range(12):
        for obs, info in _rollout(env, seed, rng):
            road = info["on_road"]
            assert np.array_equal(F.road_mask(layout, obs), road)  # exact
            cars = F.decode(layout, obs)
            assert np.allclose(cars.position[road], info["position"][road], atol=1e-4)
            assert np.allclose(cars.speed[road], info["speed"][road], atol=1e-5)
            extra = obs[720:].reshape(9, F.PER_CAR)
            assert np.array_equal(extra[:, 0], road.astype(np.float32)) and not extra[~road].any()
            # the smallest gap feature over the cars is the env's own smallest gap (from the true state)
            true = Cars(info["position"], info["speed"], road, np.zeros(9, bool))
            scale = F.GAP_SCALE * layout.security_distance
            if road.sum() >= 2:
                expected = np.clip(min_gap(layout, true), -scale, scale) / scale
                assert extra[road, 2].min() == pytest.approx(expected, abs=1e-4)
            seen_off_road += (~road).sum()
    assert seen_off_road > 0


def test_lookahead_gap_is_the_gap_after_a_step_at_constant_speed():
    """Action 0 keeps every speed: the next state's gap-now feature is this state's one-step-ahead feature."""
    env = CarFeatures(gym.make("LayeredTraffic-v0"))
    compared = 0
    for seed in range(10):
        obs, info = env.reset(seed=seed)
        for _ in range(6):
            nxt, _, terminated, truncated, next_info = env.step(np.zeros(9, np.float32))
            if terminated or truncated:
                break
            both = info["on_road"] & next_info["on_road"]
            now, after = obs[720:].reshape(9, -1), nxt[720:].reshape(9, -1)
            assert np.allclose(now[both, 3], after[both, 2], atol=1e-4)
            assert np.allclose(now[both, 4], after[both, 3], atol=1e-4)
            compared += both.sum()
            obs, info = nxt, next_info
    assert compared > 50


def test_vector_env_gives_the_scalar_env_features():
    vec = VectorCarFeatures(LayeredTrafficVectorEnv(3))
    assert vec.single_observation_space.shape == (720 + N_FEATURES,) and vec.observation_space.shape == (3, 765)
    obs, _ = vec.reset(seed=40)
    env = CarFeatures(gym.make("LayeredTraffic-v0"))
    for i in range(3):
        assert np.array_equal(env.reset(seed=40 + i)[0], obs[i])
    actions = np.ones((3, 9), np.float32)
    for _ in range(3):
        obs, *_ = vec.step(actions)
    env.reset(seed=40)
    for _ in range(3):
        single, *_ = env.step(actions[0])
    assert np.array_equal(single, obs[0])
    assert np.array_equal(F.augment(vec.unwrapped.layout, obs[:, :720]), obs)  # a function of the 720 numbers
    while True:  # the last observation of a finished episode has them too
        _, _, terminated, truncated, infos = vec.step(actions)
        if (terminated | truncated).any():
            final = infos["final_obs"][infos["_final_obs"]]
            assert np.array_equal(F.augment(vec.unwrapped.layout, final[:, :720]), final)
            break


def test_a_short_observation_is_refused():
    layout = gym.make("LayeredTraffic-v0").unwrapped.layout
    with pytest.raises(ValueError, match="expected at least 720"):
        F.road_mask(layout, np.zeros(700, np.float32))
