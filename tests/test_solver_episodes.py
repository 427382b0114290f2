"""Solver solutions as MDP episodes (section 6): replaying their actions in the env reproduces them."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest

from learn.data.solver import MARGIN, boundaries, robust_resolve, solve_state
from learn.mdp.dynamics import min_gap
from learn.mdp.env import LayeredTrafficEnv
from learn.mdp.initial import sample_instance
from learn.mdp.layout import default_layout
from traffic.solve import solve
from traffic.validate import validate

LAYOUT = default_layout()
QUICK_SEEDS = (0, 2, 3, 4, 5, 7, 8, 9, 13, 15, 20, 28)
"""Env seeds whose instances the layered solver solves in about a second (0.8-2.7 s each in
``make test``; seeds 6, 10, 14, 16, 17, 18, 24 and 25, 3-6 s each, were dropped to keep the suite
under 5 minutes: the dataset and DAgger tests replay more solver episodes)."""


@pytest.mark.parametrize("seed", [s if s in (5, 20) else pytest.param(s, marks=pytest.mark.slow) for s in QUICK_SEEDS])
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


@pytest.mark.slow
def test_greedy_episode_is_valid_and_drives_at_least_as_far_as_the_first_model():
    """The greedy re-solve keeps every constraint (validator) and the horizon, and its sum of
    positions is at least that of z3's first model (strictly more on some instance)."""
    gains = []
    for seed in (0, 5):  # the two quickest of QUICK_SEEDS with greedy (6 CPU-s together; seeds 2, 3, 4 took 4-12 each)
        state, _ = sample_instance(LAYOUT, np.random.default_rng(seed))
        scenario = state.to_scenario(LAYOUT)
        solution = solve(scenario, timeout=60.0, margin=MARGIN)
        first, _ = robust_resolve(scenario, solution, LAYOUT, MARGIN, 60.0, episodes="first")
        greedy, _ = robust_resolve(scenario, solution, LAYOUT, MARGIN, 60.0, episodes="greedy")
        assert validate(scenario, first) == [] and validate(scenario, greedy) == []
        assert greedy.steps == first.steps

        def total(trajectory):
            return sum(sum(ps[1:]) for ps in trajectory.positions.values())

        assert total(greedy) >= total(first)
        gains.append(total(greedy) - total(first))
    assert max(gains) > 0


@pytest.mark.slow
def test_margin_is_kept_in_the_env_episode():
    state, _ = sample_instance(LAYOUT, np.random.default_rng(QUICK_SEEDS[0]))
    outcome = solve_state(state, timeout=60.0, layout=LAYOUT, margin=Fraction(1))
    assert outcome.status == "solved", outcome
    env = LayeredTrafficEnv()
    env.reset(seed=QUICK_SEEDS[0])
    gaps = [float(min_gap(LAYOUT, env.cars))]
    for action in outcome.episode.actions:
        _, _, terminated, _, info = env.step(action)
        gaps.append(float(min_gap(LAYOUT, env.cars)))
    assert info["success"]
    # from step 2 on (steps 0 and 1 are fixed by the initial state) every gap is at least e + 1
    assert min(gaps[2:]) >= LAYOUT.security_distance + 1 - 1e-3
    with pytest.raises(ValueError, match="float-safety margin"):
        solve_state(state, timeout=60.0, layout=LAYOUT, margin=MARGIN / 2)


@pytest.mark.parametrize("name", ["crossing", "opposite", "single_lane", "opposite_start", "four_way"])
def test_shipped_scenarios_replay_in_their_env_without_collision(name):
    """Issue 10: the solver's trajectory of every small shipped scenario is safe at every instant
    by the exact validator (solve_state checks it) and by the env's float rule on that network.
    (merge.yaml starts two cars exactly e apart, which the episodes' float-safety margin refuses.)"""
    from learn.mdp.initial import InitialState
    from learn.mdp.layout import build_layout
    from traffic.scenario_yaml import load

    scenario = load(f"models/traffic/{name}.yaml")
    layout = build_layout(scenario)
    state = InitialState(np.ones(len(scenario.cars), bool), np.array([float(c.start) for c in scenario.cars]),
                         np.array([float(c.speed or 0) for c in scenario.cars]))
    outcome = solve_state(state, timeout=60.0, layout=layout)
    assert outcome.status == "solved", outcome
    assert outcome.episode.success and not any(r < 0 for r in outcome.episode.rewards)
