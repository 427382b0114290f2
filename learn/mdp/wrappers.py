"""Gymnasium wrappers of ``LayeredTraffic-v0`` and of its vector env: the optional per-car
observation features (docs/env.md) and the runtime shield (docs/shield.md).

    env = CarFeatures(gym.make("LayeredTraffic-v0"))      # 765 numbers: the 720, then 5 per car
    env = Shielded(env)                                   # every action through learn.mdp.shield.Shield
    obs, reward, terminated, truncated, info = env.step(action)
    info["shield"]                                        # its Decision: action, overridden, safe, live

:class:`VectorCarFeatures` and :class:`VectorShielded` do the same for a
:class:`learn.mdp.vector_env.LayeredTrafficVectorEnv` (batched, every row shielded);
:func:`wrapped` applies whichever of the two an option asks for, to either kind of env. Both
read the base env's own state (``env.unwrapped``), so they stack in either order.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import VectorEnv, VectorWrapper
from gymnasium.vector.utils import batch_space

from learn.mdp.features import augment, obs_size
from learn.mdp.layout import Layout
from learn.mdp.shield import Decision, Shield


def feature_space(layout: Layout) -> gym.spaces.Box:
    """The observation space of one env with the features: ``Box(-1, 1, (765,), float32)``."""
    return gym.spaces.Box(-1.0, 1.0, (obs_size(layout, True),), np.float32)


class CarFeatures(gym.ObservationWrapper, gym.utils.RecordConstructorArgs):
    """The 720-number observation followed by its per-car features (:func:`learn.mdp.features.augment`)."""

    def __init__(self, env: gym.Env) -> None:
        gym.utils.RecordConstructorArgs.__init__(self)
        gym.ObservationWrapper.__init__(self, env)
        self.layout: Layout = env.unwrapped.layout
        self.observation_space = feature_space(self.layout)

    def observation(self, observation: np.ndarray) -> np.ndarray:
        return augment(self.layout, observation)


class Shielded(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """Each action through :class:`learn.mdp.shield.Shield` on the state it is played in; the env
    plays the shield's action and ``info["shield"]`` is the :class:`learn.mdp.shield.Decision`."""

    def __init__(self, env: gym.Env, liveness: bool = True) -> None:
        gym.utils.RecordConstructorArgs.__init__(self, liveness=liveness)
        gym.Wrapper.__init__(self, env)
        self.shield = Shield(env.unwrapped.layout, liveness)

    def step(self, action):
        decision = _decide(self.shield, self.env.unwrapped, action)
        obs, reward, terminated, truncated, info = self.env.step(decision.action)
        return obs, reward, terminated, truncated, info | {"shield": decision}


class VectorCarFeatures(VectorWrapper):
    """:class:`CarFeatures` on every row of a vector env, ``infos["final_obs"]`` included."""

    def __init__(self, env: VectorEnv) -> None:
        super().__init__(env)
        self.layout: Layout = env.unwrapped.layout
        self.single_observation_space = feature_space(self.layout)
        self.observation_space = batch_space(self.single_observation_space, env.num_envs)

    def reset(self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None):
        obs, infos = self.env.reset(seed=seed, options=options)
        return augment(self.layout, obs), infos

    def step(self, actions):
        obs, rewards, terminated, truncated, infos = self.env.step(actions)
        if "final_obs" in infos:
            infos = infos | {"final_obs": augment(self.layout, infos["final_obs"])}
        return augment(self.layout, obs), rewards, terminated, truncated, infos


class VectorShielded(VectorWrapper):
    """:class:`Shielded` on every row of a vector env: ``infos["shield"]`` is the batch's Decision."""

    def __init__(self, env: VectorEnv, liveness: bool = True) -> None:
        super().__init__(env)
        self.shield = Shield(env.unwrapped.layout, liveness)

    def step(self, actions):
        decision = _decide(self.shield, self.env.unwrapped, actions)
        obs, rewards, terminated, truncated, infos = self.env.step(decision.action)
        return obs, rewards, terminated, truncated, infos | {"shield": decision}


def _decide(shield: Shield, base: Any, action: np.ndarray) -> Decision:
    """The shield's decision on ``action`` in the base env's current state."""
    if base.cars is None:
        raise RuntimeError("call reset() before step()")
    return shield.filter(base.cars, action)


def wrapped(env: gym.Env | VectorEnv, features: bool = False, shield: bool = False,
            liveness: bool = True) -> gym.Env | VectorEnv:
    """``env`` with the per-car features if ``features`` and behind the shield (its ``liveness``)
    if ``shield``: the scalar or the vector wrappers, as ``env`` is."""
    vector = isinstance(env, VectorEnv)
    if features:
        env = VectorCarFeatures(env) if vector else CarFeatures(env)
    if shield:
        env = VectorShielded(env, liveness) if vector else Shielded(env, liveness)
    return env
