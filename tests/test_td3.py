"""TD3/TD3BC pitfalls (learn.algo.td3): lambda detached, truncation vs termination, action scaling, normalisation."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest
import torch
from learn_data import tiny_config

import learn  # noqa: F401
from learn.algo.buffer import ReplayBuffer
from learn.algo.td3 import TD3, bc_actor_loss, smoothed_target_action, td_target
from learn.algo.train import Trainer
from learn.data.dataset_format import load_dataset
from learn.mdp.wrappers import wrapped

OBS, ACT = 720, 9


def test_lambda_is_detached():
    """d loss / d q = -lambda / N exactly: no gradient flows through lambda = alpha / mean|Q|."""
    q = torch.tensor([1.0, -3.0, 2.0, 6.0], requires_grad=True)
    pi = torch.zeros(4, 2, requires_grad=True)
    act = torch.ones(4, 2)
    bc_actor_loss(q, pi, act, alpha=2.5).backward()
    lmbda = 2.5 / 3.0  # mean |q| = 12 / 4
    assert torch.allclose(q.grad, torch.full((4,), -lmbda / 4))
    assert torch.allclose(pi.grad, 2 * (pi - act).detach() / pi.numel())


def test_td3bc_loss_value():
    q = torch.tensor([2.0, 4.0])
    pi, act = torch.tensor([[0.5], [0.0]]), torch.tensor([[0.0], [0.0]])
    assert bc_actor_loss(q, pi, act, 2.5).item() == pytest.approx(-2.5 / 3 * 3 + 0.125)


def test_td_target_bootstraps_through_truncation_not_termination():
    reward, next_q = torch.tensor([1.0, 1.0]), torch.tensor([10.0, 10.0])
    terminated = torch.tensor([True, False])  # the second transition was truncated (or is a mid-episode one)
    assert td_target(reward, terminated, next_q, 0.99).tolist() == pytest.approx([1.0, 1.0 + 0.99 * 10.0])


def _episode(env, action, options=None, seed=0):
    """Play a constant action to the end; the transitions as buffer inputs."""
    obs, _ = env.reset(seed=seed, options=options)
    out = []
    while True:
        nxt, r, term, trunc, info = env.step(action)
        out.append((obs, action, r, nxt, term, trunc))
        obs = nxt
        if term or trunc:
            return out, info


def test_agent_target_truncated_vs_terminated_from_real_env():
    env = gym.make("LayeredTraffic-v0")
    layout = env.unwrapped.layout
    stopped = {"present": np.ones(9, bool), "position": np.zeros(9), "speed": np.zeros(9)}
    # Nine cars at rest at their path starts must be safe for this test: use only the first car.
    stopped["present"][1:] = False
    truncated, _ = _episode(env, -np.ones(9, np.float32), {"state": stopped})
    assert len(truncated) == layout.episode_steps and truncated[-1][5] and not truncated[-1][4]
    seed = next(s for s in range(100) if _episode(env, np.ones(9, np.float32), seed=s)[1]["success"])
    terminated, _ = _episode(env, np.ones(9, np.float32), seed=seed)
    assert terminated[-1][4] and not terminated[-1][5]
    buffer = ReplayBuffer(OBS, ACT, 1000)
    for t in (truncated[-1], terminated[-1]):
        buffer.add(*t)
    agent = TD3(OBS, ACT, tiny_config(algo="td3", policy_noise=0.0))
    batch = {k: torch.as_tensor(v[:2]) for k, v in buffer.data.items()}
    target = agent.target_q(batch)
    with torch.no_grad():
        next_q = torch.min(*agent.critic_target(batch["next_obs"], agent.actor_target(batch["next_obs"])))
    assert target[0].item() == pytest.approx(batch["reward"][0].item() + 0.99 * next_q[0].item(), rel=1e-5)
    assert target[1].item() == pytest.approx(batch["reward"][1].item())


def test_actor_output_is_the_env_action_space():
    env = gym.make("LayeredTraffic-v0")
    agent = TD3(OBS, ACT, tiny_config())
    actions = agent.act(np.random.default_rng(0).normal(0, 1e4, (64, OBS)).astype(np.float32))
    assert actions.shape == (64, ACT) and actions.dtype == np.float32
    assert np.all(actions >= env.action_space.low) and np.all(actions <= env.action_space.high)


def test_target_policy_noise_is_clipped():
    agent = TD3(OBS, ACT, tiny_config())
    obs = torch.randn(512, OBS)
    smoothed = smoothed_target_action(agent.actor_target, obs, policy_noise=100.0, noise_clip=0.5,
                                      generator=agent.generator)
    mean = agent.actor_target(obs).detach()
    assert smoothed.abs().max() <= 1.0
    assert (smoothed - mean).abs().max() <= 0.5 + 1e-6
    assert (smoothed - mean).abs().max() >= 0.49  # the noise is large, so the clip is reached


def test_exploration_actions_are_clipped(tmp_path):
    trainer = Trainer(tiny_config(algo="td3", exploration_noise=50.0, start_steps=0), tmp_path)
    actions = np.array([trainer._action(trainer.obs) for _ in range(50)])
    assert actions.dtype == np.float32 and np.abs(actions).max() <= 1.0 and np.abs(actions).max() == 1.0


def test_random_start_actions_only_without_dataset(tmp_path, scripted_data):
    scratch = Trainer(tiny_config(algo="td3", start_steps=100), tmp_path / "a")
    first = scratch._action(scratch.obs)
    expected = np.random.default_rng(0)
    expected.integers(2**31)  # the first episode's seed
    assert np.array_equal(first, expected.uniform(-1, 1, ACT).astype(np.float32))
    data = scripted_data(30)
    seeded = Trainer(tiny_config(dataset=str(data), start_steps=100, exploration_noise=0.0), tmp_path / "b")
    assert np.allclose(seeded._action(seeded.obs), seeded.agent.act(seeded.obs))


def test_normalisation_from_dataset_is_inside_actor_and_critic(tmp_path, scripted_data):
    data = scripted_data(30)
    trainer = Trainer(tiny_config(dataset=str(data)), tmp_path / "run")
    mean, std = trainer.buffer.state_stats(trainer.config.norm_min_std)
    for net in (trainer.agent.actor, trainer.agent.critic, trainer.agent.actor_target, trainer.agent.critic_target):
        assert np.array_equal(net.normalizer.mean.numpy(), mean) and np.array_equal(net.normalizer.std.numpy(), std)
    assert std.min() >= trainer.config.norm_min_std
    obs = trainer.obs  # an online state, raw from the env
    with torch.no_grad():
        manual = torch.tanh(trainer.agent.actor.net(torch.as_tensor((obs - mean) / std)))
    assert np.allclose(trainer.agent.act(obs), manual.numpy(), atol=1e-6)


@pytest.mark.slow
def test_td3bc_imitates_the_dataset(tmp_path, scripted_data):
    """Full-throttle data: TD3BC's actor moves towards action +1 on the dataset's states."""
    data = scripted_data(30)
    trainer = Trainer(tiny_config(dataset=str(data)), tmp_path / "run")
    states = trainer.buffer.data["obs"][: trainer.buffer.n_expert]
    before = trainer.agent.act(states).mean()
    rng = np.random.default_rng(0)
    for _ in range(300):
        batch = trainer.buffer.sample(64, rng)
        trainer.agent.update({k: torch.as_tensor(batch[k]) for k in ("obs", "act", "reward", "next_obs",
                                                                      "terminated")})
    assert trainer.agent.act(states).mean() > max(before, 0.0) + 0.3


def test_bc_options_off_give_the_paper_loss_bit_for_bit():
    q, pi, act = torch.randn(8), torch.rand(8, 3), torch.rand(8, 3)
    assert torch.equal(bc_actor_loss(q, pi, act, 2.5), -(2.5 / q.abs().mean()) * q.mean() + ((pi - act) ** 2).mean())


def test_bc_mask_averages_over_the_cars_on_the_road_only():
    q = torch.tensor([2.0, 4.0])
    pi = torch.tensor([[0.5, 0.9], [0.0, -1.0]], requires_grad=True)
    act = torch.zeros(2, 2)
    road = torch.tensor([[True, False], [True, False]])  # the second car is off the road in both states
    loss = bc_actor_loss(q, pi, act, 2.5, components=road)
    assert loss.item() == pytest.approx(-2.5 / 3 * 3 + (0.25 + 0.0) / 2)
    loss.backward()
    assert pi.grad[:, 1].abs().max() == 0  # no pull on an action component that has no effect


def test_bc_on_expert_takes_bc_and_lambda_from_the_expert_samples():
    q = torch.tensor([1.0, 3.0, 8.0], requires_grad=True)
    pi, act = torch.tensor([[0.5], [0.2], [-1.0]]), torch.zeros(3, 1)
    expert = torch.tensor([True, True, False])
    loss = bc_actor_loss(q, pi, act, 2.0, samples=expert)
    lmbda = 2.0 / 2.0  # mean |Q| over the two expert samples
    assert loss.item() == pytest.approx(-lmbda * 4.0 + (0.25 + 0.04) / 2)  # Q term over all three
    loss.backward()
    assert torch.allclose(q.grad, torch.full((3,), -lmbda / 3))
    none = bc_actor_loss(q.detach(), pi, act, 2.0, samples=torch.zeros(3, dtype=torch.bool))
    assert none.item() == pytest.approx(-2.0 / 4.0 * 4.0)  # no expert sample: no BC, lambda over the batch


@pytest.mark.parametrize("changes, message", [
    ({"bc_on": "online"}, "bc_on must be one of"),
    ({"expert_share": 1.0}, "expert_share must be None or a fraction"),
    ({"expert_share": 0.3, "keep_expert": False}, "needs keep_expert"),
    ({"algo": "td3", "bc_mask": True}, "algo td3bc"),
])
def test_bad_bc_options_are_refused(changes, message):
    with pytest.raises(ValueError, match=message):
        tiny_config(**changes)


def test_bc_options_are_saved_in_config_json(tmp_path):
    from learn.algo.config import Config

    config = tiny_config(bc_mask=True, bc_on="expert", expert_share=0.25, features=True)
    (tmp_path / "config.json").write_text(config.to_json())
    assert Config.from_json(tmp_path / "config.json") == config
    assert Config.from_dict({k: v for k, v in config.to_dict().items()
                             if k not in ("bc_mask", "bc_on", "expert_share", "features")}) == tiny_config()


def test_trainer_with_bc_mask_stores_the_env_road_masks(tmp_path, scripted_data):
    """Expert masks come from the observations (learn.mdp.features), online ones from info["on_road"]."""
    data = scripted_data(30)
    trainer = Trainer(tiny_config(dataset=str(data), bc_mask=True, steps=40), tmp_path / "run")
    trainer.train(progress=False)
    buffer, env = trainer.buffer, gym.make("LayeredTraffic-v0")
    assert not buffer.data["road"][: buffer.n_expert].all()  # scripted episodes: absent and finished cars
    expert = load_dataset(data)
    records = [json.loads(line) for line in (data / "records.jsonl").read_text().splitlines()]
    first = next(r for r in records if r["status"] == "solved")  # the dataset's first episode
    obs, info = env.reset(seed=first["seed"])
    masks = []
    for action in expert.actions[: first["steps"]]:
        masks.append(info["on_road"])
        obs, *_, info = env.step(action)
    assert np.array_equal(buffer.data["road"][: first["steps"]], np.array(masks))  # replayed: the same masks
    online = slice(buffer.n_expert, buffer.size)
    assert buffer.online_added == 40 and not buffer.data["expert"][online].any()
    assert buffer.data["road"][online].any() and not buffer.data["road"][online].all()


def test_features_reach_the_networks_and_the_exported_policy(tmp_path, scripted_data):
    from learn.algo.export import NumpyPolicy, export_policy
    from learn.algo.policy import load_torch_policy

    data = scripted_data(10)
    trainer = Trainer(tiny_config(dataset=str(data), features=True, steps=20, eval_interval=20, eval_episodes=2),
                      tmp_path / "run")
    assert trainer.buffer.data["obs"].shape[1] == OBS + 45 and trainer.obs.shape == (OBS + 45,)
    trainer.train(progress=False)
    policy, config = load_torch_policy(tmp_path / "run")
    assert config.features
    export_policy(tmp_path / "run", tmp_path / "policy.npz")
    runner = NumpyPolicy(tmp_path / "policy.npz")
    assert runner.features and runner.obs_dim == OBS + 45
    obs, _ = wrapped(gym.make("LayeredTraffic-v0"), features=runner.features).reset(seed=3)
    assert np.allclose(runner.act(obs), policy.act(obs), atol=1e-5)
