"""The torch-free policy (learn.algo.export): same actions as the torch actor, normalisation included."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from learn_data import tiny_config

from learn.algo.export import NumpyPolicy, export_policy
from learn.algo.policy import load_torch_policy
from learn.algo.train import Trainer
from learn.cli import main
from learn.data.dataset_format import load_dataset


@pytest.fixture(scope="module")
def run(tmp_path_factory, scripted_data):
    root = tmp_path_factory.mktemp("export")
    data = scripted_data(30)
    config = tiny_config(dataset=str(data), steps=70, hidden=(64, 48, 32))
    Trainer(config, root / "run").train(progress=False)
    return root / "run", data


def test_numpy_policy_matches_the_torch_actor(run):
    path, data = run
    export_policy(path, path / "policy.npz")
    numpy_policy = NumpyPolicy(path / "policy.npz")
    torch_policy, _ = load_torch_policy(path)
    states = np.concatenate([load_dataset(data).observations[:200],
                             np.random.default_rng(0).uniform(-1, 1, (200, 720)).astype(np.float32)])
    expected = torch_policy.act(states)
    got = numpy_policy.act(states)
    assert got.dtype == np.float32 and got.shape == (400, 9)
    assert np.abs(got - expected).max() < 1e-5
    assert np.abs(numpy_policy.act(states[0]) - expected[0]).max() < 1e-5  # one state, shape (720,)


def test_export_carries_the_dataset_normalisation(run):
    path, data = run
    export_policy(path, path / "p.npz")
    with np.load(path / "p.npz") as npz:
        mean, std = npz["mean"], npz["std"]
    obs = load_dataset(data).observations.astype(np.float64)
    assert np.allclose(mean, obs.mean(0), atol=1e-6) and np.allclose(std, np.maximum(obs.std(0), 0.1), atol=1e-6)
    actor = load_torch_policy(path)[0].actor
    assert torch.equal(actor.normalizer.std, torch.as_tensor(std))


def test_export_cli(run, tmp_path, capsys):
    assert main(["export", str(run[0]), "-o", str(tmp_path / "x.npz")]) == 0 and (tmp_path / "x.npz").is_file()
    assert main(["export", str(tmp_path / "missing")]) == 2 and "no such file" in capsys.readouterr().err
