"""Solver solutions as MDP episodes (section 6): replaying their actions in the env reproduces them."""

from __future__ import annotations

import numpy as np
import pytest

from learn.env import LayeredTrafficEnv
from learn.initial import sample_instance
from learn.layout import default_layout
from learn.solver import MARGIN, boundaries, solve_state

LAYOUT = default_layout()
QUICK_SEEDS = (0, 2, 3, 4, 5, 6, 7, 8, 9, 10, 13, 14, 15, 16, 17, 18, 20, 24, 25, 28)
"""Env seeds whose instances the layered solver solves in about a second."""


@pytest.mark.parametrize("seed", QUICK_SEEDS)
def test_solved_episode_replays_in_env_with_success(seed):
    state, _ = sample_instance(LAYOUT, np.random.default_rng(seed))
    outcome = solve_state(state, timeout=60.0, layout=LAYOUT)
    assert outcome.status == "solved", outcome
    episode = outcome.episode
    env = LayeredTrafficEnv()
    obs, _ = env.reset(seed=seed)  # the dataset replays from the seed: the same initial state
    assert np.array_equal(env.cars.position, state.position) and np.array_equal(env.cars.speed, state.speed)
    for t, action in enumerate(episode.actions):
        assert np.abs(obs - episode.observations[t]).max() <= 1e-6
        obs, reward, terminated, truncated, info = env.step(action)
        assert np.abs(obs - episode.next_observations[t]).max() <= 1e-6
        assert (reward, terminated, truncated) == (episode.rewards[t], episode.terminated[t], episode.truncated[t])
        assert not info["collision"]
    assert terminated and info["success"] and episode.rewards[-1] >= env.rewards.success
    assert np.abs(episode.actions).max() <= 1


def test_boundaries_are_piece_starts_after_the_start_and_the_goal():
    state, scenario = sample_instance(LAYOUT, np.random.default_rng(0))
    cuts = boundaries(LAYOUT, scenario)
    for car in scenario.cars:
        k = LAYOUT.car_ids.index(car.id)
        offsets = [o for o in LAYOUT.leg_offset[k] if np.isfinite(o) and o > float(car.start)]
        assert [float(b) for b in cuts[car.id]] == pytest.approx(offsets + [float(car.goal)])
        assert all(b > car.start for b in cuts[car.id])
    assert MARGIN > 0
