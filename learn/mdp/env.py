"""``LayeredTraffic-v0``: the traffic MDP of the paper's appendix D as a Gymnasium environment.

Observation: 720 float32 (24 pieces x 6 slots x 5, see :func:`learn.mdp.dynamics.observe`; the wrapper
:class:`learn.mdp.wrappers.CarFeatures` appends 5 per-car features, 765 in all); action: 9 accelerations
in [-1, 1] (see :func:`learn.mdp.dynamics.scale_action`); rewards and their bound:
:class:`learn.mdp.dynamics.Rewards`; initial states: :mod:`learn.mdp.initial`. docs/env.md has it all.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from learn.mdp.dynamics import Cars, Rewards, observe, on_road, step
from learn.mdp.initial import InitialState, sample_instance
from learn.mdp.layout import Layout, resolve_layout
from learn.mdp.render import draw
from traffic.scenario import Scenario


class LayeredTrafficEnv(gym.Env):
    """The running example's traffic: 9 cars on 3 fixed paths, 85 steps at most."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(self, scenario: Scenario | str | Path | Layout | None = None, rewards: Rewards | None = None,
                 render_mode: str | None = None) -> None:
        self.layout = resolve_layout(scenario)
        self.rewards = rewards or Rewards()
        self.rewards.check_bound(self.layout.episode_steps)
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode {render_mode!r} (expected None or 'rgb_array')")
        self.render_mode = render_mode
        n = self.layout.n_cars
        self.observation_space = gym.spaces.Box(-1.0, 1.0, (self.layout.obs_size,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (n,), np.float32)
        self.cars: Cars | None = None
        self.instance: Scenario | None = None
        """The traffic scenario of the current episode's initial state (for the solver)."""
        self.steps = 0
        self.collided = False

    def reset(self, *, seed: int | None = None, options: Mapping[str, Any] | None = None):
        """A draw of the initial distribution, or ``options["state"]`` (an :class:`InitialState` or a
        mapping with ``present``, ``position``, ``speed``, one value per car)."""
        super().reset(seed=seed)
        if options and "state" in options:
            state = InitialState.coerce(self.layout, options["state"])
            self.instance = state.to_scenario(self.layout)
        else:
            state, self.instance = sample_instance(self.layout, self.np_random)
        self.cars = state.cars()
        self.steps = 0
        self.collided = False
        return observe(self.layout, self.cars), self._info()

    def step(self, action):
        if self.cars is None:
            raise RuntimeError("call reset() before step()")
        self.cars, reward, terminated, success, collision = step(self.layout, self.rewards, self.cars,
                                                                 np.asarray(action))
        self.steps += 1
        self.collided = bool(collision)
        truncated = not terminated and self.steps >= self.layout.episode_steps
        info = self._info() | {"success": bool(success), "collision": bool(collision)}
        return observe(self.layout, self.cars), float(reward), bool(terminated), bool(truncated), info

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array" or self.cars is None:
            return None
        return draw(self.layout, self.cars, self.steps, self.collided)

    def _info(self) -> dict[str, Any]:
        assert self.cars is not None
        return {"position": self.cars.position.copy(), "speed": self.cars.speed.copy(),
                "on_road": on_road(self.cars)}
