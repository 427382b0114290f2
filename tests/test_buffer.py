"""Replay buffer (learn.algo.buffer) and the dataset format reader (learn.data.dataset_format)."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest

import learn  # noqa: F401
from learn.algo.buffer import ReplayBuffer
from learn.data.dataset_format import DatasetError, episode_path, load_dataset
from learn.data.scripted import write_scripted_dataset
from learn.mdp.shield import Shield

OBS, ACT = 720, 9


@pytest.fixture(scope="module")
def data(scripted_data):
    return scripted_data(30)


def _online(n, seed=1):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield (rng.random(OBS).astype(np.float32), rng.uniform(-1, 1, ACT).astype(np.float32), float(rng.random()),
               rng.random(OBS).astype(np.float32), False, False)


def test_dataset_loads_and_replays_in_the_env(data):
    expert = load_dataset(data)
    summary = json.loads((data / "summary.json").read_text())
    assert len(expert) == summary["transitions"] > 0 and expert.episodes == summary["solved"]
    assert expert.terminated.sum() == expert.episodes and not expert.truncated.any()
    record = next(json.loads(line) for line in (data / "records.jsonl").read_text().splitlines()
                  if json.loads(line)["status"] == "solved")
    with np.load(episode_path(data, record["index"])) as episode:
        env = gym.make("LayeredTraffic-v0")
        obs, _ = env.reset(seed=record["seed"])
        for t, action in enumerate(episode["actions"]):
            assert np.array_equal(obs, episode["observations"][t])
            obs, reward, *_ = env.step(action)
            assert np.array_equal(obs, episode["next_observations"][t]) and reward == episode["rewards"][t]


def test_expert_transitions_are_kept_when_the_ring_fills(data):
    expert = load_dataset(data)
    buffer = ReplayBuffer(OBS, ACT, buffer_size=50, expert=expert)
    for t in _online(175):
        buffer.add(*t)
    n = len(expert)
    assert len(buffer) == n + 50 and buffer.online_added == 175
    assert np.array_equal(buffer.data["obs"][:n], expert.observations)
    assert np.array_equal(buffer.data["act"][:n], expert.actions)
    last = list(_online(175))[-50:]  # the ring holds the 50 newest online transitions
    stored = {buffer.data["obs"][n + k].tobytes() for k in range(50)}
    assert stored == {t[0].tobytes() for t in last}


def test_expert_transitions_overwritten_only_when_configured(data):
    expert = load_dataset(data)
    n = len(expert)
    buffer = ReplayBuffer(OBS, ACT, buffer_size=n, expert=expert, keep_expert=False)
    assert buffer.capacity == n and len(buffer) == n
    online = list(_online(10))
    for t in online:
        buffer.add(*t)
    assert len(buffer) == n
    assert np.array_equal(buffer.data["obs"][:10], np.array([t[0] for t in online]))  # oldest (expert) first
    assert np.array_equal(buffer.data["obs"][10:], expert.observations[10:])


def test_state_stats_come_from_the_dataset_only(data):
    expert = load_dataset(data)
    buffer = ReplayBuffer(OBS, ACT, 100, expert)
    mean, std = buffer.state_stats(0.1)
    for t in _online(100):
        buffer.add(*t)
    mean2, std2 = buffer.state_stats(0.1)
    assert np.array_equal(mean, mean2) and np.array_equal(std, std2)
    assert np.allclose(mean, expert.observations.mean(0), atol=1e-6)
    assert np.allclose(std, np.maximum(expert.observations.std(0), 0.1), atol=1e-6)
    assert ReplayBuffer(OBS, ACT, 100).state_stats(0.1) is None


def test_sample_is_uniform_over_stored_transitions(data):
    buffer = ReplayBuffer(OBS, ACT, 1000, load_dataset(data))
    batch = buffer.sample(4096, np.random.default_rng(0))
    assert set(batch) == {"obs", "act", "reward", "next_obs", "terminated", "truncated", "road", "expert"}
    assert batch["obs"].shape == (4096, OBS) and batch["terminated"].dtype == bool
    with pytest.raises(ValueError):
        ReplayBuffer(OBS, ACT, 10).sample(1, np.random.default_rng(0))


def test_state_dict_round_trip_and_expert_check(data):
    expert = load_dataset(data)
    buffer = ReplayBuffer(OBS, ACT, 30, expert)
    for t in _online(45):
        buffer.add(*t)
    copy = ReplayBuffer(OBS, ACT, 30, expert)
    copy.load_state_dict(buffer.state_dict())
    assert (copy.ptr, copy.size) == (buffer.ptr, buffer.size)
    assert all(np.array_equal(copy.data[k], buffer.data[k]) for k in buffer.data)
    with pytest.raises(ValueError, match="other expert data"):
        ReplayBuffer(OBS, ACT, 30).load_state_dict(buffer.state_dict())


def test_expert_share_draws_that_share_from_the_dataset(data):
    expert = load_dataset(data)
    buffer = ReplayBuffer(OBS, ACT, 1000, expert)
    rng = np.random.default_rng(0)
    assert buffer.sample(64, rng, expert_share=0.25)["expert"].all()  # no online transition yet: all expert
    for t in _online(20):
        buffer.add(*t)
    for _ in range(5):
        batch = buffer.sample(64, rng, expert_share=0.25)
        assert batch["expert"].sum() == 16  # round(0.25 * 64), every batch
    uniform = buffer.sample(4096, rng)["expert"].mean()
    assert uniform == pytest.approx(len(expert) / (len(expert) + 20), abs=0.03)
    assert not ReplayBuffer(OBS, ACT, 30, expert, keep_expert=False).data["expert"][len(expert):].any()
    with pytest.raises(ValueError, match="expert_share"):
        shared = ReplayBuffer(OBS, ACT, 10)
        shared.add(*next(_online(1)))
        shared.sample(8, rng, expert_share=0.5)


def test_road_masks_are_stored_per_transition(data):
    from learn.mdp.features import road_mask
    from learn.mdp.layout import default_layout

    expert = load_dataset(data)
    road = road_mask(default_layout(), expert.observations)
    assert 0 < road.mean() < 1  # the scripted episodes have absent and finishing cars
    buffer = ReplayBuffer(OBS, ACT, 30, expert, expert_road=road)
    assert np.array_equal(buffer.data["road"][: len(expert)], road) and buffer.data["expert"][: len(expert)].all()
    mask = np.arange(ACT) % 2 == 0
    buffer.add(*next(_online(1)), road=mask)
    assert np.array_equal(buffer.data["road"][len(expert)], mask) and not buffer.data["expert"][len(expert)]
    copy = ReplayBuffer(OBS, ACT, 30, expert, expert_road=road)
    copy.load_state_dict(buffer.state_dict())
    assert np.array_equal(copy.data["road"], buffer.data["road"])


def _copy_dataset(src, dst):
    dst.mkdir()
    for name in ("config.json", "records.jsonl", "summary.json"):
        (dst / name).write_bytes((src / name).read_bytes())
    (dst / "episodes").mkdir()
    for f in (src / "episodes").iterdir():
        (dst / "episodes" / f.name).write_bytes(f.read_bytes())
    return dst


def test_bad_datasets_are_rejected_with_the_file_named(data, tmp_path):
    with pytest.raises(DatasetError, match="not a directory"):
        load_dataset(tmp_path / "nothing")
    broken = _copy_dataset(data, tmp_path / "a")
    (broken / "records.jsonl").unlink()
    with pytest.raises(DatasetError, match="records.jsonl: no such file"):
        load_dataset(broken)
    broken = _copy_dataset(data, tmp_path / "b")
    first = sorted((broken / "episodes").iterdir())[0]
    with np.load(first) as npz:
        arrays = {k: npz[k] for k in npz.files}
    np.savez(first, **(arrays | {"actions": arrays["actions"] * 2}))
    with pytest.raises(DatasetError, match=f"{first.name}: actions must lie in"):
        load_dataset(broken)
    np.savez(first, **(arrays | {"observations": arrays["observations"][:, :10]}))
    with pytest.raises(DatasetError, match="observations is float32"):
        load_dataset(broken)
    np.savez(first, **arrays)
    (broken / "episodes" / "999999.npz").write_bytes(first.read_bytes())
    with pytest.raises(DatasetError, match="no record with index 999999"):
        load_dataset(broken)
    (broken / "episodes" / "999999.npz").unlink()
    (broken / "episodes" / "x.npz").write_bytes(b"junk")
    with pytest.raises(DatasetError, match="six digits"):
        load_dataset(broken)


@pytest.mark.slow
def test_a_scripted_dataset_behind_the_shield_holds_its_decisions(tmp_path):
    """Full throttle behind the shield: each stored action is the shield's decision on full
    throttle in the replayed state, and more states succeed than at bare full throttle."""
    bare = write_scripted_dataset(tmp_path / "bare", 12, seed=0)
    summary = write_scripted_dataset(tmp_path / "shielded", 12, seed=0, shield=True)
    assert summary["solved"] > bare["solved"] and json.loads((tmp_path / "shielded/config.json").read_text())["shield"]
    env = gym.make("LayeredTraffic-v0")
    guard = Shield(env.unwrapped.layout)
    replaced = 0
    for line in (tmp_path / "shielded/records.jsonl").read_text().splitlines():
        record = json.loads(line)
        if record["status"] != "solved":
            continue
        with np.load(episode_path(tmp_path / "shielded", record["index"])) as episode:
            env.reset(seed=record["seed"])
            for action in episode["actions"]:
                decision = guard.filter(env.unwrapped.cars, np.ones(9, np.float32))
                assert np.array_equal(action, decision.action)
                replaced += bool(decision.overridden)
                env.step(action)
    assert replaced > 0
