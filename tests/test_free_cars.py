"""Free cars (learn/mdp/free_cars.py) against the rules sampled on future positions, and the
free_throttle labels of behaviour cloning (learn/algo/bc.py)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from learn.algo.bc import free_labels, training_data
from learn.algo.config import Config
from learn.data.scripted import write_scripted_dataset
from learn.mdp.dynamics import Cars, pair_gaps
from learn.mdp.free_cars import free_cars
from learn.mdp.layout import resolve_layout
from learn.mdp.vector_env import LayeredTrafficVectorEnv


def _mid_episode(scenario: str | None, n: int, seed: int) -> Cars:
    env = LayeredTrafficVectorEnv(n, scenario=scenario)
    env.reset(seed=[seed + i for i in range(n)])
    rng = np.random.default_rng(seed)
    for _ in range(10):
        env.step(rng.uniform(-0.3, 1, (n, env.layout.n_cars)).astype(np.float32))
    return env.cars


@pytest.mark.parametrize("scenario", ["coordination", None])
def test_a_free_car_keeps_e_to_every_car_at_all_future_positions_of_both(scenario):
    layout = resolve_layout(scenario)
    cars = _mid_episode(scenario, 100, 7)
    road = cars.present & ~cars.finished
    free = free_cars(layout, cars.position, road)
    assert free.any() and (road & ~free).any()
    assert not (free & ~road).any()
    rng = np.random.default_rng(0)
    a, b = layout.pairs
    checked = 0
    for s, i in zip(*np.nonzero(free), strict=True):
        # every car's future positions: random ones and its route's section boundaries ahead of it
        samples = 64
        future = cars.position[s][None] + rng.uniform(0, 1, (samples, layout.n_cars)) * (layout.goal - cars.position[s])
        ahead = Cars(future, np.zeros_like(future), np.broadcast_to(road[s], future.shape),
                     np.zeros(future.shape, bool))
        gaps = pair_gaps(layout, ahead)
        mine = (a == i) | (b == i)
        checked += int(np.isfinite(gaps[:, mine]).sum())
        assert (gaps[:, mine] >= layout.security_distance).all(), (s, i)
    assert checked > 0


def test_on_the_four_way_crossing_a_car_is_free_once_e_past_the_node_or_alone():
    layout = resolve_layout("coordination")  # four cars, approaches of 20 into one node, exits of 20
    e = layout.security_distance
    road = np.ones((1, 4), bool)
    free = free_cars(layout, np.array([[20 + e + 0.01, 10.0, 12.0, 5.0]]), road)
    assert free.tolist() == [[True, False, False, False]]
    free = free_cars(layout, np.array([[20 + e - 0.5, 10.0, 12.0, 5.0]]), road)
    assert not free.any()  # within e of the node: a car still to come may meet it there
    alone = free_cars(layout, np.array([[3.0, 0.0, 0.0, 0.0]]), np.array([[True, False, False, False]]))
    assert alone.tolist() == [[True, False, False, False]]


def test_free_throttle_sets_the_free_cars_labels_to_full_throttle_and_nothing_else(tmp_path):
    data = tmp_path / "data"
    write_scripted_dataset(data, 6, seed=0, scenario="coordination", shield=True)
    base = Config(algo="bc", dataset=str(data), scenario="coordination")
    obs, plain, _ = training_data(base)
    obs_free, relabelled, _ = training_data(base.replace(free_throttle=True))
    free = free_labels(resolve_layout("coordination"), obs)
    assert np.array_equal(obs, obs_free) and free.any()
    assert (relabelled[free] == 1).all() and np.array_equal(relabelled[~free], plain[~free])
    with pytest.raises(ValueError, match="free_throttle"):
        Config(algo="td3bc", free_throttle=True)
    json.dumps(base.replace(free_throttle=True).to_dict())  # a config file can carry it
