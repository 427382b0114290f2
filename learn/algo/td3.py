"""TD3 (Fujimoto et al. 2018) and TD3BC (Fujimoto and Gu 2021) in one module, as in the paper's section 6.

TD3BC is TD3 with one change, in the actor loss: ``-lambda * Q(s, pi(s)) + (pi(s) - a)^2`` with
``lambda = alpha / mean|Q|`` computed on the batch and detached (a constant for the gradient). The
hyper-parameters are those of appendix E (:class:`learn.algo.config.Config`).

States enter the networks raw: each network starts with a fixed :class:`Normalizer` (the dataset's
mean and std, TD3BC), so the same standardisation is applied to buffered, online, evaluation and
exported states without any caller having to remember it. Actions are the env's: the actor ends in
tanh, i.e. in [-1, 1] = ``LayeredTraffic-v0``'s action space, and every noisy action is clipped to it.
"""

from __future__ import annotations

import copy

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from learn.algo.config import Config


class Normalizer(nn.Module):
    """``(s - mean) / std`` with constant (non-trained) mean and std."""

    def __init__(self, mean: np.ndarray, std: np.ndarray) -> None:
        super().__init__()
        self.register_buffer("mean", torch.as_tensor(mean, dtype=torch.float32).clone())
        self.register_buffer("std", torch.as_tensor(std, dtype=torch.float32).clone())

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return (obs - self.mean) / self.std


def mlp(sizes: list[int]) -> nn.Sequential:
    """Linear layers with ReLU between them (none after the last)."""
    layers: list[nn.Module] = []
    for k, (a, b) in enumerate(zip(sizes[:-1], sizes[1:], strict=True)):
        layers.append(nn.Linear(a, b))
        if k < len(sizes) - 2:
            layers.append(nn.ReLU())
    return nn.Sequential(*layers)


class Actor(nn.Module):
    """pi(s) = tanh(MLP(normalise(s))) in [-1, 1]^act_dim."""

    def __init__(self, obs_dim: int, act_dim: int, hidden: tuple[int, ...], normalizer: Normalizer) -> None:
        super().__init__()
        self.normalizer = normalizer
        self.net = mlp([obs_dim, *hidden, act_dim])

    def logits(self, obs: torch.Tensor) -> torch.Tensor:
        """The outputs before the tanh."""
        return self.net(self.normalizer(obs))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return torch.tanh(self.logits(obs))


class Critic(nn.Module):
    """Twin Q networks Q1(s, a), Q2(s, a) on (normalise(s), a)."""

    def __init__(self, obs_dim: int, act_dim: int, hidden: tuple[int, ...], normalizer: Normalizer) -> None:
        super().__init__()
        self.normalizer = normalizer
        self.q1 = mlp([obs_dim + act_dim, *hidden, 1])
        self.q2 = mlp([obs_dim + act_dim, *hidden, 1])

    def forward(self, obs: torch.Tensor, act: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        x = torch.cat([self.normalizer(obs), act], dim=-1)
        return self.q1(x).squeeze(-1), self.q2(x).squeeze(-1)

    def first(self, obs: torch.Tensor, act: torch.Tensor) -> torch.Tensor:
        return self.q1(torch.cat([self.normalizer(obs), act], dim=-1)).squeeze(-1)


def td_target(reward: torch.Tensor, terminated: torch.Tensor, next_q: torch.Tensor, discount: float) -> torch.Tensor:
    """r + discount * (1 - terminated) * Q'(s', a').

    Only a true end of the MDP (success or collision) stops bootstrapping; an episode cut by the
    85-step limit (truncated) bootstraps, because its last state is not terminal.
    """
    return reward + discount * (1.0 - terminated.float()) * next_q


def smoothed_target_action(actor_target: Actor, next_obs: torch.Tensor, policy_noise: float, noise_clip: float,
                           generator: torch.Generator) -> torch.Tensor:
    """Target policy smoothing: clip(pi'(s') + clip(N(0, policy_noise), +-noise_clip), -1, 1)."""
    mean = actor_target(next_obs)
    noise = torch.randn(mean.shape, generator=generator, device=mean.device) * policy_noise
    return (mean + noise.clamp(-noise_clip, noise_clip)).clamp(-1.0, 1.0)


def bc_actor_loss(q: torch.Tensor, pi: torch.Tensor, act: torch.Tensor, alpha: float,
                  components: torch.Tensor | None = None, samples: torch.Tensor | None = None) -> torch.Tensor:
    """TD3BC: -lambda * mean Q(s, pi(s)) + mean (pi(s) - a)^2, lambda = alpha / mean|Q| detached.

    Options (docs/learn.md, "TD3BC options"): ``components`` (B, act_dim) bool restricts the BC mean to
    those action components (``bc_mask``: the cars on the road at s); ``samples`` (B,) bool restricts the
    BC mean and the mean|Q| of lambda to those transitions (``bc_on="expert"``), the Q term staying over
    the whole batch. A batch without any such transition has no BC term and lambda over the whole batch.
    """
    if components is None and samples is None:
        lmbda = alpha / q.abs().mean().detach()
        return -lmbda * q.mean() + F.mse_loss(pi, act)
    weight = torch.ones_like(q) if samples is None else samples.to(q.dtype)
    mask = weight[:, None] * (torch.ones_like(pi) if components is None else components.to(pi.dtype))
    bc = ((pi - act) ** 2 * mask).sum() / mask.sum().clamp_min(1.0)
    n = weight.sum()
    mean_abs = torch.where(n > 0, (q.abs() * weight).sum() / n.clamp_min(1.0), q.abs().mean())
    return -(alpha / mean_abs.detach()) * q.mean() + bc


def soft_update(target: nn.Module, source: nn.Module, tau: float) -> None:
    """target <- tau * source + (1 - tau) * target, parameters only (the normaliser is constant)."""
    with torch.no_grad():
        for t, s in zip(target.parameters(), source.parameters(), strict=True):
            t.lerp_(s, tau)


class TD3:
    """Actor, twin critic, their targets and optimisers; ``update`` does one gradient step of TD3/TD3BC."""

    def __init__(self, obs_dim: int, act_dim: int, config: Config, mean: np.ndarray | None = None,
                 std: np.ndarray | None = None) -> None:
        self.config = config
        self.device = torch.device(config.device)
        mean = np.zeros(obs_dim, np.float32) if mean is None else mean
        std = np.ones(obs_dim, np.float32) if std is None else std
        norm = Normalizer(mean, std)
        self.actor = Actor(obs_dim, act_dim, config.hidden, norm).to(self.device)
        self.critic = Critic(obs_dim, act_dim, config.hidden, copy.deepcopy(norm)).to(self.device)
        self.actor_target = copy.deepcopy(self.actor).requires_grad_(False)
        self.critic_target = copy.deepcopy(self.critic).requires_grad_(False)
        self.actor_optimizer = torch.optim.Adam(self.actor.parameters(), lr=config.actor_lr)
        self.critic_optimizer = torch.optim.Adam(self.critic.parameters(), lr=config.critic_lr)
        self.generator = torch.Generator(device=self.device)
        self.generator.manual_seed(config.seed)
        self.updates = 0

    @torch.no_grad()
    def act(self, obs: np.ndarray) -> np.ndarray:
        """The deterministic policy pi(s) for one state (720,) or a batch (B, 720), as float32 numpy."""
        x = torch.as_tensor(np.asarray(obs, dtype=np.float32), device=self.device)
        return self.actor(x).cpu().numpy()

    def update(self, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        """One TD3 step on a batch (obs, act, reward, next_obs, terminated, and road with ``bc_mask``,
        expert with ``bc_on="expert"``); the actor every policy_delay.

        Returns detached scalar tensors (no device synchronisation until a caller reads them)."""
        c = self.config
        self.updates += 1
        target = self.target_q(batch)
        q1, q2 = self.critic(batch["obs"], batch["act"])
        critic_loss = F.mse_loss(q1, target) + F.mse_loss(q2, target)
        self.critic_optimizer.zero_grad(set_to_none=True)
        critic_loss.backward()
        self.critic_optimizer.step()
        metrics = {"critic_loss": critic_loss.detach(), "q": q1.detach().mean()}
        if self.updates % c.policy_delay == 0:
            pi = self.actor(batch["obs"])
            q = self.critic.first(batch["obs"], pi)
            if c.algo == "td3bc":
                actor_loss = bc_actor_loss(q, pi, batch["act"], c.alpha, batch["road"] if c.bc_mask else None,
                                           batch["expert"] if c.bc_on == "expert" else None)
            else:
                actor_loss = -q.mean()
            self.actor_optimizer.zero_grad(set_to_none=True)
            actor_loss.backward()
            self.actor_optimizer.step()
            soft_update(self.critic_target, self.critic, c.tau)
            soft_update(self.actor_target, self.actor, c.tau)
            metrics["actor_loss"] = actor_loss.detach()
        return metrics

    @torch.no_grad()
    def target_q(self, batch: dict[str, torch.Tensor]) -> torch.Tensor:
        """TD3's target: r + discount * (1 - terminated) * min(Q1', Q2')(s', smoothed pi'(s'))."""
        c = self.config
        next_act = smoothed_target_action(self.actor_target, batch["next_obs"], c.policy_noise, c.noise_clip,
                                          self.generator)
        next_q = torch.min(*self.critic_target(batch["next_obs"], next_act))
        return td_target(batch["reward"], batch["terminated"], next_q, c.discount)

    def state_dict(self) -> dict:
        return {"actor": self.actor.state_dict(), "critic": self.critic.state_dict(),
                "actor_target": self.actor_target.state_dict(), "critic_target": self.critic_target.state_dict(),
                "actor_optimizer": self.actor_optimizer.state_dict(),
                "critic_optimizer": self.critic_optimizer.state_dict(),
                "generator": self.generator.get_state(), "updates": self.updates}

    def load_state_dict(self, state: dict) -> None:
        for name in ("actor", "critic", "actor_target", "critic_target", "actor_optimizer", "critic_optimizer"):
            getattr(self, name).load_state_dict(state[name])
        self.generator.set_state(state["generator"])
        self.updates = int(state["updates"])
