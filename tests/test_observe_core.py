"""The compiled observation (learn.mdp._observe_core, through learn.mdp.features.observation) against
the numpy definitions it restates: ``learn.mdp.dynamics.observe`` then ``learn.mdp.features.augment``
(the cars decoded from the float32 observation, then their features), bit for bit, on the states of
random-action episodes and on random states (cars anywhere on their routes, some at a node, some
absent or finished), for both distributions, one state and batches."""

from __future__ import annotations

import numpy as np
import pytest
from learn.mdp._observe_core import Core

from learn.mdp import features as F
from learn.mdp.dynamics import Cars, observe
from learn.mdp.env import LayeredTrafficEnv


def reference(layout, cars: Cars, features: bool) -> np.ndarray:
    obs = observe(layout, cars)
    return F.augment(layout, obs) if features else obs


def episode_states(env: LayeredTrafficEnv, episodes: int, rng: np.random.Generator) -> Cars:
    states = []
    for _ in range(episodes):
        env.reset(seed=int(rng.integers(1 << 30)))
        while True:
            states.append(env.cars)
            _, _, terminated, truncated, _ = env.step(rng.uniform(-1, 1, env.layout.n_cars).astype(np.float32))
            if terminated or truncated:
                break
    return Cars(*(np.stack(field) for field in zip(*states, strict=True)))


def random_states(layout, count: int, rng: np.random.Generator) -> Cars:
    """Cars anywhere on their routes, a third of them exactly at a piece or section start."""
    n = layout.n_cars
    position = rng.uniform(0, 1, (count, n)) * layout.goal
    nodes = np.concatenate([layout.leg_offset, layout.section_offset], 1)
    node = nodes[np.arange(n), rng.integers(nodes.shape[1], size=(count, n))]
    at_node = (rng.uniform(size=(count, n)) < 0.33) & np.isfinite(node)
    position = np.where(at_node, np.where(np.isfinite(node), node, 0.0), position)
    speed = rng.choice([0.0, layout.max_speed, 1.0], (count, n)) * rng.uniform(0, 1, (count, n)) ** 0.5
    present = rng.uniform(size=(count, n)) < 0.9
    finished = present & (rng.uniform(size=(count, n)) < 0.1)
    return Cars(position, speed, present, finished)


@pytest.mark.parametrize("scenario", [None, "coordination"])
@pytest.mark.parametrize("features", [False, True])
def test_compiled_observation_is_the_numpy_one_bit_for_bit(scenario, features):
    env = LayeredTrafficEnv(scenario)
    layout, rng = env.layout, np.random.default_rng(11)
    for cars in (episode_states(env, 30, rng), random_states(layout, 2000, rng)):
        got, expected = F.observation(layout, cars, features), reference(layout, cars, features)
        assert got.dtype == expected.dtype == np.float32 and got.shape == expected.shape
        assert np.array_equal(got.view(np.uint32), expected.view(np.uint32))
        assert F.observation(layout, Cars(*(f[0] for f in cars)), features).shape == expected.shape[1:]
        assert np.array_equal(F.observation(layout, Cars(*(f[7] for f in cars)), features), expected[7])
        square = Cars(*(f[:12].reshape((3, 4) + f.shape[1:]) for f in cars))
        assert np.array_equal(F.observation(layout, square, features), expected[:12].reshape(3, 4, -1))
    assert F._compiled_core(layout) is not None  # the compiled path was the one compared


def test_wrong_shapes_are_refused():
    layout = LayeredTrafficEnv().layout
    core = F._compiled_core(layout)
    assert isinstance(core, Core)
    n = layout.n_cars
    ok = (np.zeros((2, n)), np.zeros((2, n)), np.ones((2, n), np.uint8), np.zeros((2, n), np.uint8))
    with pytest.raises(ValueError, match="wrong shape"):
        core.observe(*ok, True, np.zeros((2, layout.obs_size), np.float32))  # no room for the features
    with pytest.raises(ValueError, match="wrong shape"):
        core.observe(*ok, False, np.zeros((3, layout.obs_size), np.float32))
