"""The policy -> (shield) -> env step loop, once, over one env or a batch (docs/env.md, "Rollouts").

:func:`rollout` plays a policy from an observation the caller got from ``reset`` (or from a
mid-episode step) and yields one :class:`Transition` per step until the episode ends; over a vector
env (:class:`learn.mdp.vector_env.LayeredTrafficVectorEnv`, same-step autoreset) until every row's
episode has ended once, ``running`` marking the rows whose step belongs to it. The shield and the
observation features are the env's wrappers (:mod:`learn.mdp.wrappers`): behind
:class:`learn.mdp.wrappers.Shielded` the transition's action is the one the env played, the
shield's. Its users: ``learn.algo.evaluate.run_episodes`` (``learn eval``, the evaluations of
training), the Trainer's environment steps, ``learn play``, DAgger's rollouts, the scripted
datasets and bench/shield_bench.py.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Any, NamedTuple

import gymnasium as gym
import numpy as np
from gymnasium.vector import VectorEnv


class Transition(NamedTuple):
    """One step of a rollout (arrays with a leading batch axis over a vector env)."""

    obs: np.ndarray
    info: dict[str, Any]
    """The info that came with ``obs`` (reset's or the previous step's)."""
    action: np.ndarray
    """The action the env played: the policy's, or the shield's decision behind the shield."""
    reward: Any
    next_obs: np.ndarray
    terminated: Any
    truncated: Any
    next_info: dict[str, Any]
    running: Any
    """The step belongs to the episode the rollout plays (always true on one env; per row over a
    vector env, false for the rows that have finished it and play a next one)."""


def rollout(env: gym.Env | VectorEnv, policy: Callable[[np.ndarray], np.ndarray], obs: np.ndarray,
            info: dict[str, Any]) -> Iterator[Transition]:
    """Play ``policy`` (observation -> action; a batch of each over a vector env) in ``env`` from
    ``obs``, ``info``, one :class:`Transition` per step, until the episode (each row's) ends."""
    running = np.ones(env.num_envs, dtype=bool) if isinstance(env, VectorEnv) else np.True_
    while running.any():
        action = policy(obs)
        next_obs, reward, terminated, truncated, next_info = env.step(action)
        played = next_info["shield"].action if "shield" in next_info else action
        yield Transition(obs, info, played, reward, next_obs, terminated, truncated, next_info, running)
        running = running & ~(np.asarray(terminated) | np.asarray(truncated))
        obs, info = next_obs, next_info
