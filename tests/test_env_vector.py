"""The numpy vector env steps exactly like the scalar env (same seeds, same random actions)."""

from __future__ import annotations

import numpy as np
import pytest

from learn.mdp.env import LayeredTrafficEnv
from learn.mdp.vector_env import LayeredTrafficVectorEnv

NUM_ENVS = 16


@pytest.mark.slow
def test_vector_env_equals_scalar_envs_on_random_actions():
    vec = LayeredTrafficVectorEnv(NUM_ENVS)
    scalars = [LayeredTrafficEnv() for _ in range(NUM_ENVS)]
    rng = np.random.default_rng(0)
    for seed in (0, 100, 2000):
        obs, _ = vec.reset(seed=seed)
        for i, env in enumerate(scalars):
            np.testing.assert_array_equal(obs[i], env.reset(seed=seed + i)[0])
        episodes = 0
        for _ in range(150):
            actions = rng.uniform(-1.2, 1.2, size=(NUM_ENVS, 9)).astype(np.float32)
            obs, rewards, terminated, truncated, infos = vec.step(actions)
            for i, env in enumerate(scalars):
                o, r, te, tr, info = env.step(actions[i])
                assert (r, te, tr, info["success"]) == (rewards[i], terminated[i], truncated[i], infos["success"][i])
                if te or tr:
                    episodes += 1
                    np.testing.assert_array_equal(infos["final_obs"][i], o)
                    o, _ = env.reset()  # same-step autoreset: row i is the next episode's start
                np.testing.assert_array_equal(obs[i], o)
        assert episodes > NUM_ENVS  # autoresets happened and were compared too


def test_vector_env_spaces():
    vec = LayeredTrafficVectorEnv(4)
    obs, _ = vec.reset(seed=1)
    assert obs.shape == (4, 720) and obs.dtype == np.float32 and vec.observation_space.contains(obs)
    assert vec.action_space.shape == (4, 9)
    again, _ = vec.reset(seed=1)
    np.testing.assert_array_equal(obs, again)
