"""``learn distil`` (learn.distil): the early-braking shielded expert, the loss, and a tiny resumable run."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
import torch
from learn_data import learn, tiny_config

from learn.algo.bc import bc_loss
from learn.algo.export import NumpyPolicy, torch_actor
from learn.algo.train import Trainer
from learn.distil import (
    ADDED,
    DistilConfig,
    _labelled,
    _save_states,
    buffered_expert,
    collect,
    expert_action,
    proposer,
    relabelled,
)
from learn.mdp.dynamics import Cars
from learn.mdp.features import observation
from learn.mdp.layout import resolve_layout
from learn.mdp.shield import Shield
from learn.mdp.shield_reference import live, recoverable
from learn.mdp.symmetry import car_symmetries, permute_actions, permute_cars
from learn.mdp.vector_env import LayeredTrafficVectorEnv

SEEDS = list(range(300, 312))


@pytest.mark.slow
def test_the_expert_keeps_the_shields_guarantee_and_margin_zero_is_the_shielded_rule():
    env = LayeredTrafficVectorEnv(len(SEEDS))
    env.reset(seed=SEEDS)
    start_ok = recoverable(env.layout, env.cars)
    shield, ones = Shield(env.layout), np.ones((len(SEEDS), env.layout.n_cars), np.float32)
    assert np.array_equal(expert_action(env.layout, shield, env.cars, lambda cars: ones, 0),
                          shield.filter(env.cars, ones).action)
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
    written = json.loads((out / "config.json").read_text())  # a run from before --network continues
    (out / "config.json").write_text(json.dumps({k: v for k, v in written.items() if k not in ADDED}))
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


COORDINATION = "models/policies/coordination.npz"


def test_a_policy_file_as_the_rule_proposes_its_networks_actions():
    env = LayeredTrafficVectorEnv(5, scenario="coordination")
    env.reset(seed=list(range(40, 45)))
    policy = NumpyPolicy(COORDINATION)
    propose = proposer(COORDINATION, env.layout)
    assert np.array_equal(propose(env.cars), policy.act(observation(env.layout, env.cars, policy.features)))
    shield = Shield(env.layout)
    assert np.array_equal(expert_action(env.layout, shield, env.cars, propose, 0),
                          shield.filter(env.cars, propose(env.cars)).action)
    asked = []
    expert_action(env.layout, shield, env.cars, lambda cars: asked.append(cars) or propose(cars), 2)
    assert len(asked) >= 3 and not np.array_equal(asked[1].position, env.cars.position)  # the look-ahead's states
    with pytest.raises(ValueError, match="observations"):
        proposer(COORDINATION, resolve_layout(None))  # a four-car policy on the paper's nine cars
    with pytest.raises(ValueError, match="rule must be"):
        DistilConfig(rule="models/policies/coordination.txt")


def test_symmetric_labels_are_every_image_of_the_states(tmp_path):
    config = DistilConfig(margin=0, scenario="coordination", features=False, rule=COORDINATION)
    layout = resolve_layout("coordination")
    states = collect(config, [7, 8], None)
    _save_states(tmp_path / "s.npz", states)
    plain = _labelled(tmp_path / "s.npz", layout, config)
    images = _labelled(tmp_path / "s.npz", layout, dataclasses.replace(config, symmetric=True))
    perms = car_symmetries(layout)
    n = len(plain[0])
    assert len(perms) > 1 and len(images[0]) == n * len(perms)
    for a, b in zip(plain, images, strict=True):
        assert np.array_equal(a, b[:n])  # the originals first
    k = len(perms) - 1
    cars = permute_cars(Cars(*(states[f] for f in ("position", "speed", "present", "finished"))), perms[k])
    for got, expected in zip(images[:4], cars, strict=True):
        assert np.array_equal(got[k * n:], expected)
    assert np.array_equal(images[4][k * n:], permute_actions(states["label"], perms[k]).astype(np.float32))


def test_an_exported_network_comes_back_as_the_same_actor():
    policy = NumpyPolicy(COORDINATION)
    obs = np.random.default_rng(0).uniform(-1, 1, (50, policy.obs_dim)).astype(np.float32)
    with torch.no_grad():
        again = torch_actor(policy)(torch.as_tensor(obs)).numpy()
    assert np.allclose(again, policy.act(obs), atol=1e-5)


@pytest.mark.slow
def test_a_run_can_shield_and_continue_a_shipped_policy(tmp_path, capsys):
    base = ("--distribution", "coordination", "distil", "--rule", COORDINATION, "--start", COORDINATION,
            "--margin", "0", "--rounds", "1", "--episodes", "3", "--updates", "2", "--eval-episodes", "2",
            "--no-progress")
    rc, _, err = learn(capsys, *base, "--out", str(tmp_path / "features"))
    assert rc == 2 and "40 inputs" in err and "60 inputs (features on)" in err  # the shipped one reads none
    rc, stdout, _ = learn(capsys, *base, "--no-features", "--symmetric", "--out", str(tmp_path / "d"))
    assert rc == 0 and json.loads(stdout)["rounds"][0]["outcomes"]["success"] >= 0
    config = json.loads((tmp_path / "d" / "config.json").read_text())
    assert config["start"] == config["rule"] and config["rule"].endswith("coordination.npz") and config["symmetric"]
    rc, _, err = learn(capsys, *base[:4], "fast", "--out", str(tmp_path / "x"))
    assert rc == 2 and "policy file ending in .npz" in err
    rc, _, err = learn(capsys, *base, "--buffer=-0.5", "--out", str(tmp_path / "y"))
    assert rc == 2 and "at least 0" in err


@pytest.mark.slow
def test_the_buffered_expert_is_a_decision_the_envs_shield_keeps():
    env = LayeredTrafficVectorEnv(len(SEEDS))
    env.reset(seed=SEEDS)
    layout, shield = env.layout, Shield(env.layout)
    wide = Shield(dataclasses.replace(layout, security_distance=layout.security_distance + 1.0))
    propose, start_live, roomy = proposer("full-throttle", layout), live(layout, env.cars), 0
    start_ok = recoverable(layout, env.cars)
    assert np.array_equal(buffered_expert(layout, None, shield, env.cars, propose, 2),
                          expert_action(layout, shield, env.cars, propose, 2))
    for _ in range(40):
        label = buffered_expert(layout, wide, shield, env.cars, propose, 2)
        kept = ~shield.filter(env.cars, label).overridden
        assert kept[start_live].all()  # from a live state every label is live at the env's distance
        roomy += (~wide.filter(env.cars, label).overridden).sum()
        env.step(label)
    assert roomy > 0 and start_live.sum() >= 8
    states = collect(DistilConfig(margin=2, buffer=1.0), SEEDS, None)
    assert not (states["outcome"] == 1)[start_ok].any()  # the expert's episodes: no collision from those
    with pytest.raises(ValueError, match="buffer"):
        DistilConfig(buffer=-1.0)


@pytest.mark.slow
def test_a_run_reuses_another_runs_states_relabelled_by_its_own_expert(tmp_path, capsys):
    """``--reuse``: the source's states as this run's rounds, labels from this run's expert (with the
    source's own expert, its labels kept: relabelling gives them back bit for bit, each state's
    label depending on that state alone, not on the batch it was labelled in); later rounds roll out."""
    small = ("distil", "--episodes", "3", "--updates", "4", "--eval-episodes", "2", "--no-progress")
    rc, _, _ = learn(capsys, *small, "--rounds", "2", "--buffer", "1", "--out", str(tmp_path / "src"))
    assert rc == 0
    rc, _, _ = learn(capsys, *small, "--rounds", "2", "--buffer", "1", "--reuse", str(tmp_path / "src"),
                     "--out", str(tmp_path / "same"))
    assert rc == 0
    for r in ("round-000", "round-001"):
        src, same = (np.load(tmp_path / run / r / "states.npz") for run in ("src", "same"))
        assert all(np.array_equal(src[k], same[k]) for k in src.files)
        again = relabelled(dict(src), DistilConfig(buffer=1.0), resolve_layout(None), chunk=37)
        assert np.array_equal(again["label"], src["label"])
    rc, _, _ = learn(capsys, *small, "--rounds", "3", "--buffer", "3", "--reuse", str(tmp_path / "src"),
                     "--out", str(tmp_path / "wide"))
    assert rc == 0
    src, wide = (np.load(tmp_path / run / "round-000" / "states.npz") for run in ("src", "wide"))
    assert all(np.array_equal(src[k], wide[k]) for k in src.files if k != "label")
    assert not np.array_equal(src["label"], wide["label"])  # another expert's labels on the same states
    assert json.loads((tmp_path / "wide" / "config.json").read_text())["reuse"] == str(tmp_path / "src")
    rolled = np.load(tmp_path / "wide" / "round-002" / "states.npz")  # past the source's rounds: rolled out
    assert len(np.unique(rolled["episode"])) == 3
    rc, _, err = learn(capsys, *small, "--rounds", "1", "--reuse", str(tmp_path / "none"), "--out", str(tmp_path / "x"))
    assert rc == 2 and "no round-000/states.npz" in err
    rc, _, err = learn(capsys, "--distribution", "coordination", *small, "--rounds", "1", "--reuse",
                       str(tmp_path / "src"), "--out", str(tmp_path / "y"))
    assert rc == 2 and "scenario" in err
