"""``learn distil`` (learn.distil): the early-braking shielded expert, the loss, and a tiny resumable run."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from learn_data import learn, tiny_config

from learn.algo.bc import bc_loss
from learn.algo.train import Trainer
from learn.distil import DistilConfig, collect, expert_action
from learn.mdp.shield import Shield
from learn.mdp.shield_reference import recoverable
from learn.mdp.vector_env import LayeredTrafficVectorEnv

SEEDS = list(range(300, 312))


@pytest.mark.slow
def test_the_expert_keeps_the_shields_guarantee_and_margin_zero_is_the_shielded_rule():
    env = LayeredTrafficVectorEnv(len(SEEDS))
    env.reset(seed=SEEDS)
    start_ok = recoverable(env.layout, env.cars)
    shield, ones = Shield(env.layout), np.ones((len(SEEDS), env.layout.n_cars), np.float32)
    assert np.array_equal(expert_action(env.layout, shield, env.cars, ones, 0), shield.filter(env.cars, ones).action)
    states = collect(DistilConfig(margin=3), SEEDS, None)
    assert not (states["outcome"] == 1)[start_ok].any()  # no collision from a recoverable initial state
    road = states["present"] & ~states["finished"]
    assert set(np.unique(states["label"][road])) <= {-1.0, 1.0} and (states["label"][road] < 0).any()


def test_states_before_a_collision_count_down_to_it():
    full_throttle = lambda obs: torch.ones((len(obs), 9))  # noqa: E731  (bare: it collides)
    states = collect(DistilConfig(margin=0), SEEDS[:6], full_throttle)
    assert (states["outcome"] == 1).any()
    for e, outcome in enumerate(states["outcome"]):
        mine = states["episode"] == e
        steps = states["step"][mine]
        assert np.array_equal(steps, np.arange(mine.sum()))
        expected = steps[::-1] if outcome == 1 else np.full(mine.sum(), -1)
        assert np.array_equal(states["to_collision"][mine], expected)


def test_the_loss_is_least_where_the_action_is_the_label():
    label = torch.tensor([-0.8, -0.2, 0.0, 0.5, 0.9])
    z = torch.atanh(label).requires_grad_()
    bc_loss(z, label, torch.ones(5)).backward()
    assert torch.allclose(z.grad, torch.zeros(5), atol=1e-6)
    assert bc_loss(torch.atanh(label) + 0.3, label, torch.ones(5)) > bc_loss(torch.atanh(label), label, torch.ones(5))


def test_learn_train_refuses_a_distil_config(tmp_path):
    with pytest.raises(ValueError, match="not trained by learn train"):
        Trainer(tiny_config(algo="distil"), tmp_path / "run")


@pytest.mark.slow
def test_a_tiny_run_resumes_to_the_same_policy_and_exports(tmp_path, capsys):
    out = tmp_path / "d"
    argv = ("distil", "--out", str(out), "--rounds", "2", "--episodes", "4", "--updates", "12", "--eval-episodes",
            "3", "--no-progress")
    rc, stdout, _ = learn(capsys, *argv)
    assert rc == 0
    summary = json.loads(stdout)
    assert [row["round"] for row in summary["rounds"]] == [0, 1]
    assert sum(summary["rounds"][0]["outcomes"].values()) == 4
    first = torch.load(out / "round-001" / "policy.pt")["actor"]
    for name in ("train.pt", "policy.pt", "eval.json"):
        (out / "round-001" / name).unlink()
    rc, stdout, _ = learn(capsys, *argv)
    assert rc == 0 and json.loads(stdout)["rounds"][1]["bare"] == summary["rounds"][1]["bare"]
    again = torch.load(out / "round-001" / "policy.pt")["actor"]
    assert all(torch.equal(first[k], again[k]) for k in first)
    rc, _, err = learn(capsys, *argv[:-1], "--margin", "4", "--no-progress")
    assert rc == 2 and "margin" in err
    rc, _, _ = learn(capsys, "export", str(out), "-o", str(tmp_path / "p.npz"))
    assert rc == 0
    rc, stdout, _ = learn(capsys, "eval", str(tmp_path / "p.npz"), "--episodes", "2", "--json")
    assert rc == 0 and json.loads(stdout)["policy"]["episodes"] == 2
