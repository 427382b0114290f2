"""Car symmetries (learn/mdp/symmetry.py) against the dynamics, and behaviour cloning (learn/algo/bc.py)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import torch
from learn_data import TINY

from learn.algo.bc import train_bc
from learn.algo.config import Config
from learn.algo.policy import load_torch_policy
from learn.data.scripted import write_scripted_dataset
from learn.mdp.dynamics import Cars, Rewards, step
from learn.mdp.features import decode
from learn.mdp.layout import resolve_layout
from learn.mdp.symmetry import augment, car_symmetries, permute_actions, permute_cars
from learn.mdp.vector_env import LayeredTrafficVectorEnv


def _states(scenario: str, n: int, seed: int) -> tuple[Cars, np.ndarray]:
    env = LayeredTrafficVectorEnv(n, scenario=scenario)
    env.reset(seed=[seed + i for i in range(n)])
    rng = np.random.default_rng(seed)
    for _ in range(3):  # a few random steps, so that states mid-episode (some cars past o) come in too
        env.step(rng.uniform(-1, 1, (n, env.layout.n_cars)).astype(np.float32))
    return env.cars, rng.uniform(-1, 1, (n, env.layout.n_cars)).astype(np.float32)


def test_four_way_has_every_permutation_and_the_paper_network_only_the_identity():
    four = resolve_layout("coordination")
    assert sorted(car_symmetries(four)) == sorted(itertools.permutations(range(4)))
    assert car_symmetries(four)[0] == (0, 1, 2, 3)
    paper = resolve_layout(None)
    assert car_symmetries(paper) == (tuple(range(9)),)


@pytest.mark.parametrize("perm", [(1, 0, 2, 3), (3, 2, 0, 1), (1, 2, 3, 0)])
def test_a_symmetry_commutes_with_a_step_of_the_dynamics(perm):
    layout = resolve_layout("coordination")
    cars, action = _states("coordination", 64, 11)
    nxt, reward, done, success, collision = step(layout, Rewards(), cars, action)
    p_nxt, p_reward, p_done, p_success, p_collision = step(layout, Rewards(), permute_cars(cars, perm),
                                                            permute_actions(action, perm))
    for a, b in zip(permute_cars(nxt, perm), p_nxt, strict=True):
        assert np.array_equal(a, b)
    assert np.array_equal(done, p_done) and np.array_equal(success, p_success)
    assert np.array_equal(collision, p_collision) and collision.any() and (~collision).any()
    assert np.allclose(reward, p_reward, rtol=0, atol=1e-9)


def test_a_permutation_that_is_no_symmetry_changes_the_dynamics():
    """The paper's cars 0 and 3 have other routes: swapping them is refused, and the tables would be wrong."""
    layout = resolve_layout(None)
    perm = (3, 1, 2, 0, 4, 5, 6, 7, 8)
    assert perm not in car_symmetries(layout)
    cars, action = _states(None, 64, 5)
    nxt = step(layout, Rewards(), cars, action)
    p_nxt = step(layout, Rewards(), permute_cars(cars, perm), permute_actions(action, perm))
    assert not (np.array_equal(nxt[4], p_nxt[4]) and np.allclose(permute_cars(nxt[0], perm).position,
                                                                 p_nxt[0].position))


def test_augment_keeps_the_originals_first_and_observes_each_image():
    layout = resolve_layout("coordination")
    cars, action = _states("coordination", 16, 3)
    from learn.mdp.dynamics import observe
    obs = observe(layout, cars)
    perms = car_symmetries(layout)
    big_obs, big_act = augment(layout, obs, action)
    assert big_obs.shape == (16 * 24, layout.obs_size) and big_act.shape == (16 * 24, 4)
    assert np.allclose(big_obs[:16], obs, atol=1e-6) and np.array_equal(big_act[:16], action)
    k = 5
    image = decode(layout, big_obs[16 * k:16 * (k + 1)])
    road = cars.present & ~cars.finished
    expected = permute_cars(Cars(np.where(road, cars.position, 0), np.where(road, cars.speed, 0), road, road & False),
                            perms[k])
    assert np.allclose(image.position, expected.position, atol=1e-4)
    assert np.array_equal(image.present, expected.present)
    assert np.array_equal(big_act[16 * k:16 * (k + 1)], permute_actions(action, perms[k]))


@pytest.mark.slow
def test_behaviour_cloning_learns_the_dataset_deterministically(tmp_path):
    data = tmp_path / "data"
    write_scripted_dataset(data, 12, seed=0, scenario="coordination", shield=True)
    config = Config(**(TINY | dict(algo="bc", steps=60, symmetric=True, dataset=str(data),
                                   scenario="coordination", actor_lr=3e-3)))
    first = train_bc(tmp_path / "a", config)
    assert first["symmetries"] == 24 and first["updates"] == 60 and first["transitions"] > 0
    again = train_bc(tmp_path / "b", config)
    policy_a, config_a = load_torch_policy(tmp_path / "a")
    policy_b, _ = load_torch_policy(tmp_path / "b")
    assert config_a.algo == "bc" and config_a.symmetric
    for x, y in zip(policy_a.actor.state_dict().values(), policy_b.actor.state_dict().values(), strict=True):
        assert torch.equal(x, y)
    assert again["last_loss"] == first["last_loss"]
    short = train_bc(tmp_path / "c", config.replace(steps=1))
    assert first["last_loss"] < short["last_loss"]  # it learned something of the labels


def test_symmetric_is_an_option_of_bc_only():
    with pytest.raises(ValueError, match="symmetric"):
        Config(algo="td3bc", symmetric=True)


@pytest.mark.slow
def test_learn_dagger_trains_by_behaviour_cloning_and_learn_train_refuses_it(tmp_path, capsys):
    import json

    from learn_data import learn

    data = tmp_path / "data"
    write_scripted_dataset(data, 8, seed=0, scenario="coordination", shield=True)
    config = tmp_path / "bc.json"
    config.write_text(json.dumps(TINY | {"algo": "bc", "symmetric": True, "shield": True}))
    rc, out, err = learn(capsys, "--distribution", "coordination", "dagger", "--dataset", str(data), "--out",
                         str(tmp_path / "bc"), "--rounds", "1", "--steps", "40", "--config", str(config),
                         "--eval-episodes", "4", "--no-progress")
    assert rc == 0, err
    row = json.loads(out)["rounds"][0]
    assert (row["updates"], row["symmetries"], row["eval"]["episodes"], row["eval"]["shield"]) == (40, 24, 4, True)
    rc, out, err = learn(capsys, "eval", str(tmp_path / "bc" / "round-000" / "train"), "--episodes", "3", "--json")
    assert rc == 0 and json.loads(out)["algo"] == "bc", err
    rc, _, err = learn(capsys, "train", "--config", str(config), "--dataset", str(data), "--steps", "10",
                       "--out", str(tmp_path / "t"))
    assert rc == 2 and "learn train" in err
