"""Many ``LayeredTraffic-v0`` environments stepped at once in numpy (a Gymnasium VectorEnv).

The dynamics, rules and rewards are the same functions as the scalar env's
(:mod:`learn.mdp.dynamics`), applied to arrays of shape (num_envs, n_cars). Sub-environment i seeded
with ``seed + i`` behaves exactly like ``LayeredTrafficEnv`` reset with that seed.

Autoreset is same-step (``AutoresetMode.SAME_STEP``): when sub-environment i terminates or
truncates, ``step`` returns the first observation of its next episode in row i, and
``infos["final_obs"][i]`` holds the last observation of the finished one (``infos["_final_obs"]``
marks those rows). The per-car features and the shield are the wrappers
:class:`learn.mdp.wrappers.VectorCarFeatures` and :class:`learn.mdp.wrappers.VectorShielded`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from learn.mdp.dynamics import Cars, Rewards, observe, step
from learn.mdp.initial import sample_initial_state
from learn.mdp.layout import Layout, resolve_layout
from traffic.scenario import Scenario


class LayeredTrafficVectorEnv(VectorEnv):
    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP}

    def __init__(self, num_envs: int, scenario: Scenario | str | Path | Layout | None = None,
                 rewards: Rewards | None = None) -> None:
        self.layout = resolve_layout(scenario)
        self.rewards = rewards or Rewards()
        self.rewards.check_bound(self.layout.episode_steps)
        self.num_envs = num_envs
        n = self.layout.n_cars
        self.single_observation_space = gym.spaces.Box(-1.0, 1.0, (self.layout.obs_size,), np.float32)
        self.single_action_space = gym.spaces.Box(-1.0, 1.0, (n,), np.float32)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.rngs = [seeding.np_random()[0] for _ in range(num_envs)]
        zeros = np.zeros((num_envs, n))
        self.cars = Cars(zeros, zeros.copy(), zeros.astype(bool), zeros.astype(bool))
        self.steps = np.zeros(num_envs, dtype=np.int64)

    def reset(self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None):
        if options:
            raise ValueError(f"unsupported reset options {sorted(options)}")
        seeds = seed if isinstance(seed, list) else [None if seed is None else seed + i for i in range(self.num_envs)]
        self.rngs = [seeding.np_random(s)[0] for s in seeds]
        self._restart(np.ones(self.num_envs, dtype=bool))
        return observe(self.layout, self.cars), {}

    def step(self, actions):
        self.cars, rewards, terminated, success, collision = step(self.layout, self.rewards, self.cars,
                                                                  np.asarray(actions))
        self.steps += 1
        truncated = ~terminated & (self.steps >= self.layout.episode_steps)
        obs = observe(self.layout, self.cars)
        infos: dict[str, Any] = {"success": success, "collision": collision}
        done = terminated | truncated
        if done.any():
            infos["final_obs"], infos["_final_obs"] = obs.copy(), done
            self._restart(done)
            obs[done] = observe(self.layout, Cars(*(a[done] for a in self.cars)))
        return obs, rewards, terminated, truncated, infos

    def _restart(self, which: np.ndarray) -> None:
        """Draw new initial states for the sub-environments in ``which``."""
        for i in np.flatnonzero(which):
            state = sample_initial_state(self.layout, self.rngs[i])
            self.cars.position[i], self.cars.speed[i] = state.position, state.speed
            self.cars.present[i], self.cars.finished[i] = state.present, False
        self.steps[which] = 0
