"""The features and shield wrappers (learn.mdp.wrappers) and the one rollout loop (learn.mdp.rollout):
the shield wrapper plays the shield's decision and reports it, the vector wrappers and a rollout
over a batch give, row by row, the scalar ones' episodes."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
from gymnasium.utils.env_checker import check_env

import learn  # noqa: F401  (registers LayeredTraffic-v0)
from learn.mdp.rollout import rollout
from learn.mdp.shield import Shield
from learn.mdp.vector_env import LayeredTrafficVectorEnv
from learn.mdp.wrappers import CarFeatures, Shielded, VectorCarFeatures, VectorShielded, wrapped


def full_throttle(obs: np.ndarray) -> np.ndarray:
    return np.ones(np.shape(obs)[:-1] + (9,), np.float32)


def test_the_shielded_env_plays_the_shields_decision_and_reports_it():
    """Full throttle from reset(seed=1), where it collides bare: behind the wrapper each step plays
    Shield.filter's action on the state before it (as a bare env stepped with it), info["shield"]
    is that decision, and the episode does not collide."""
    env, bare = Shielded(gym.make("LayeredTraffic-v0")), gym.make("LayeredTraffic-v0")
    shield = Shield(env.unwrapped.layout)
    obs, _ = env.reset(seed=1)
    bare.reset(seed=1)
    replaced = 0
    while True:
        expected = shield.filter(env.unwrapped.cars, full_throttle(obs))
        obs, reward, terminated, truncated, info = env.step(full_throttle(obs))
        assert all(np.array_equal(a, b) for a, b in zip(info["shield"], expected, strict=True))
        assert bool(info["shield"].live) and not info["collision"]
        same = bare.step(expected.action)
        assert np.array_equal(same[0], obs) and same[1] == reward
        replaced += int(info["shield"].overridden)
        if terminated or truncated:
            break
    assert replaced > 0
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warnings.filterwarnings("ignore", ".*The environment .* is different from the unwrapped version")  # wrapped
        check_env(Shielded(CarFeatures(gym.make("LayeredTraffic-v0").unwrapped)))


def test_a_rollout_of_one_env_chains_its_transitions():
    env = wrapped(gym.make("LayeredTraffic-v0"), features=True, shield=True)
    obs, info = env.reset(seed=4)
    episode = list(rollout(env, full_throttle, obs, info))
    assert np.array_equal(episode[0].obs, obs) and episode[0].info is info and obs.shape == (765,)
    for t, after in zip(episode[:-1], episode[1:], strict=True):
        assert np.array_equal(t.next_obs, after.obs) and t.next_info is after.info
        assert not (t.terminated or t.truncated) and t.running
    last = episode[-1]
    assert last.terminated or last.truncated
    assert all(t.action is t.next_info["shield"].action for t in episode)  # the action the env played
    assert any(not np.array_equal(t.action, full_throttle(t.obs)) for t in episode)
    bare, throttle = gym.make("LayeredTraffic-v0"), np.ones(9, np.float32)
    assert all(t.action is throttle for t in rollout(bare, lambda _: throttle, *bare.reset(seed=4)))  # no shield


def test_a_rollout_of_the_vector_env_plays_the_scalar_episodes_row_by_row():
    """Rows while ``running`` are the scalar env's episodes from reset(seed=S + i), features and
    shield included; the rollout ends when each row has finished one."""
    seeds = [7, 8, 9, 10]
    vec = wrapped(LayeredTrafficVectorEnv(len(seeds)), features=True, shield=True)
    assert isinstance(vec, VectorShielded) and isinstance(vec.env, VectorCarFeatures)
    steps = list(rollout(vec, full_throttle, *vec.reset(seed=seeds)))
    env = wrapped(gym.make("LayeredTraffic-v0"), features=True, shield=True)
    lengths = []
    for i, seed in enumerate(seeds):
        episode = list(rollout(env, full_throttle, *env.reset(seed=seed)))
        rows = [t for t in steps if t.running[i]]
        assert len(rows) == len(episode)
        for batch, one in zip(rows, episode, strict=True):
            assert np.array_equal(batch.obs[i], one.obs) and np.array_equal(batch.action[i], one.action)
            assert batch.reward[i] == one.reward and batch.next_info["shield"].overridden[i] == \
                one.next_info["shield"].overridden
            assert (batch.terminated[i], batch.truncated[i]) == (one.terminated, one.truncated)
        lengths.append(len(episode))
    assert len(steps) == max(lengths) and len(set(lengths)) > 1
