"""episode_from_speeds: hand-made speed trajectories become MDP episodes that replay in the env."""

from __future__ import annotations

import numpy as np
import pytest

from learn.mdp.env import LayeredTrafficEnv
from learn.mdp.episode import actions_from_speeds, episode_from_speeds
from learn.mdp.layout import default_layout

LAYOUT = default_layout()


def replay(initial, episode):
    env = LayeredTrafficEnv()
    obs, _ = env.reset(options={"state": initial})
    for t, action in enumerate(episode.actions):
        np.testing.assert_allclose(obs, episode.observations[t], atol=1e-6)
        obs, reward, terminated, truncated, info = env.step(action)
        np.testing.assert_allclose(obs, episode.next_observations[t], atol=1e-6)
        assert (reward, terminated, truncated) == (episode.rewards[t], episode.terminated[t], episode.truncated[t])
    return info


def single(car: int, position: float, speed: float):
    present, pos, v = np.zeros(9, bool), np.zeros(9), np.zeros(9)
    present[car], pos[car], v[car] = True, position, speed
    return {"present": present, "position": pos, "speed": v}


def test_one_car_at_constant_speed_reaches_its_goal():
    # car 9 on P2, goal 150: 138 to drive at max_speed 9/4 per step (time_step 1); 61 steps reach
    # 12 + 61 * 9/4 = 149.25, the 62nd crosses 150 (to 151.5) inside the step
    initial = single(8, 12.0, 2.25)
    speeds = np.full((80, 9), 2.25)
    episode = episode_from_speeds(initial, speeds)
    assert len(episode) == 62 and episode.success
    assert episode.terminated.tolist() == [False] * 61 + [True] and not episode.truncated.any()
    assert np.all(episode.actions == 0)
    # speed term 9/4 / max_speed = 1, distance term 1 (alone)
    assert episode.rewards[-1] == 2000 + 1.0 + 1.0 and np.all(episode.rewards[:-1] == 2.0)
    assert episode.observations.shape == (62, 720) and episode.observations.dtype == np.float32
    info = replay(initial, episode)
    assert info["success"]


def test_accelerating_followers_replay_exactly():
    present, pos, v = np.zeros(9, bool), np.zeros(9), np.zeros(9)
    present[[6, 7, 8]], pos[[6, 7, 8]] = True, [0.0, 10.0, 20.0]
    k = np.arange(80)[:, None]
    # cars 7, 8, 9 from rest at 0, 10, 20 (P2), the ones ahead accelerating harder, up to
    # max_speed 9/4: within +1/2 per step (time_step 1); car 7 reaches 9/4 at step 9 and its goal
    # 138 at step 67 (0.25 * 36 = 9 driven in steps 0-8, then 129 / 2.25 = 57.3 more), within 80
    speeds = np.minimum(k * np.array([0.25, 0.375, 0.5]), 2.25)
    speeds = np.broadcast_to(np.pad(speeds, ((0, 0), (6, 0))), (80, 9))
    initial = {"present": present, "position": pos, "speed": v}
    episode = episode_from_speeds(initial, speeds)
    assert episode.success and len(episode) == 67
    replay(initial, episode)


def test_speed_changes_become_scaled_actions():
    speeds = np.zeros((4, 9))
    # a speed change of at most 1/2 per step either way (time_step 1): +1/2, -1/4, 0 are 1, -1/2, 0
    speeds[:, 0] = [0.0, 0.5, 0.25, 0.25]
    actions = actions_from_speeds(LAYOUT, speeds)
    assert actions[:, 0].tolist() == [1.0, -0.5, 0.0, 0.0] and actions.dtype == np.float32
    speeds[1, 0] = 0.6
    with pytest.raises(ValueError, match="step 0"):
        actions_from_speeds(LAYOUT, speeds)


def test_truncated_and_bad_inputs():
    initial = single(0, 0.0, 0.0)
    episode = episode_from_speeds(initial, np.zeros((100, 9)))
    assert len(episode) == 85 and episode.truncated[-1] and not episode.terminated.any() and not episode.success
    with pytest.raises(ValueError, match="initial speeds"):
        episode_from_speeds(initial, np.ones((10, 9)))
    with pytest.raises(ValueError, match="shape"):
        episode_from_speeds(initial, np.zeros((10, 8)))
