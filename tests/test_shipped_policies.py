"""The policies shipped in models/policies (README there): they load without torch, read the
observations they were trained on, and run through `learn eval --shield` from a fresh clone."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
from learn_data import learn

import learn as _learn  # noqa: F401  (registers LayeredTraffic-v0)
from learn.algo.export import NumpyPolicy
from learn.mdp.wrappers import wrapped

POLICIES = Path(__file__).resolve().parent.parent / "models" / "policies"


def test_shipped_policies_load_and_act():
    for name, features in (("best.npz", False), ("td3bc-paper.npz", False), ("distilled.npz", True)):
        policy = NumpyPolicy(POLICIES / name)
        assert (policy.features, policy.obs_dim, policy.act_dim) == (features, 765 if features else 720, 9)
        env = wrapped(gym.make("LayeredTraffic-v0"), features=policy.features)
        obs, _ = env.reset(seed=2_000_000)
        action = policy.act(obs)
        assert action.shape == (9,) and np.all(np.abs(action) <= 1)


def test_best_policy_runs_shielded_in_learn_eval(capsys):
    rc, out, _ = learn(capsys, "eval", str(POLICIES / "best.npz"), "--shield", "--episodes", "4", "--json")
    assert rc == 0
    report = json.loads(out)["policy"]
    assert report["shield"] is True and report["episodes"] == 4
    assert report["collisions_from_recoverable"] == 0  # the shield's guarantee (docs/shield.md)
