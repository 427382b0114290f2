"""Behaviour cloning of a solver dataset (``Config.algo = "bc"``; issue 24, point 4; docs/dagger.md).

The paper's actor (appendix E: tanh of an MLP, 3 x 256; the TD3BC normaliser of the dataset's states)
learns the dataset's actions alone, without a critic and without playing the env: ``config.steps``
Adam steps (learning rate ``actor_lr``) on uniform batches of ``batch_size`` transitions, seeded by
``config.seed``. The loss of one action component a = tanh(z) against the label y is the Bernoulli
cross-entropy of p = (y + 1) / 2 against sigmoid(2 z) (:func:`bc_loss`): its minimum is tanh(z) = y for
any y in [-1, 1], without the vanishing gradient of a squared error behind a saturated tanh.

With ``config.free_throttle`` the label of every *free* car of a transition (no rule relates it to
another car at any future position, ``learn.mdp.free_cars``) becomes +1, full throttle: safe whatever
the others do, and what a time-optimal controller plays. With ``config.symmetric`` the dataset is
then extended by its images under the layout's car symmetries (``learn.mdp.symmetry``): on
``four_way.yaml`` every transition counts 24 times, each car in each role. ``learn dagger --config``
with ``{"algo": "bc"}`` trains every round this way.

The run directory gets ``policy.pt`` (``learn.algo.policy``: ``learn eval``, ``play`` and ``export`` read
it) and ``bc.json`` (what was trained), both written atomically at the end. Training is deterministic
for its seed, so a killed run simply trains again to the same policy (minutes: about 180 updates per CPU
second on the four-car network).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

from learn.algo.config import Config
from learn.algo.policy import POLICY_FILE, policy_state, save_torch_atomic
from learn.algo.td3 import Actor, Normalizer
from learn.data.dataset_format import atomic_write_json, load_dataset
from learn.mdp.features import augment as with_features
from learn.mdp.features import decode
from learn.mdp.free_cars import free_cars
from learn.mdp.layout import Layout, resolve_layout
from learn.mdp.symmetry import augment as with_symmetries
from learn.mdp.symmetry import car_symmetries

SUMMARY_FILE = "bc.json"


def bc_loss(z: torch.Tensor, label: torch.Tensor, weight: torch.Tensor) -> torch.Tensor:
    """The weighted mean over components of the Bernoulli cross-entropy of p = (label + 1) / 2
    against sigmoid(2 z): for the action tanh(z) = 2 sigmoid(2 z) - 1 its minimum is tanh(z) = label."""
    loss = torch.nn.functional.binary_cross_entropy_with_logits(2 * z, (label + 1) / 2, reduction="none")
    return (loss * weight).sum() / weight.sum().clamp(min=1)


def training_data(config: Config) -> tuple[np.ndarray, np.ndarray, int]:
    """The dataset's states (with the config's features) and actions (free cars at +1 with
    ``config.free_throttle``), extended by the car symmetries when ``config.symmetric``; and the
    number of symmetries used (1: the identity only)."""
    layout = resolve_layout(config.scenario)
    data = load_dataset(config.dataset)
    if (data.observations.shape[1], data.actions.shape[1]) != (layout.obs_size, layout.n_cars):
        raise ValueError(f"{config.dataset}: its states/actions have {data.observations.shape[1]}/"
                         f"{data.actions.shape[1]} numbers, the env's {layout.obs_size}/{layout.n_cars}")
    actions = data.actions
    if config.free_throttle:
        actions = np.where(free_labels(layout, data.observations), np.float32(1), actions)
    perms = car_symmetries(layout) if config.symmetric else (tuple(range(layout.n_cars)),)
    if len(perms) > 1:
        obs, actions = with_symmetries(layout, data.observations, actions, config.features, perms)
    else:
        obs = with_features(layout, data.observations) if config.features else data.observations
    return np.asarray(obs, np.float32), np.asarray(actions, np.float32), len(perms)


def free_labels(layout: Layout, observations: np.ndarray, chunk: int = 20_000) -> np.ndarray:
    """(transitions, n) bool: the free cars (``learn.mdp.free_cars``) of each 720-number observation."""
    parts = []
    for k in range(0, len(observations), chunk):
        cars = decode(layout, observations[k:k + chunk])
        parts.append(free_cars(layout, cars.position, cars.present))
    return np.concatenate(parts) if parts else np.zeros((0, layout.n_cars), bool)


def train_bc(run: Path, config: Config) -> dict[str, Any]:
    """Train the actor on ``config.dataset`` (module docstring) and write ``run/policy.pt`` and
    ``run/bc.json``; the summary."""
    began = time.process_time()
    torch.set_num_threads(config.torch_threads)
    obs, actions, symmetries = training_data(config)
    torch.manual_seed(config.seed)
    if config.normalize_states:
        mean, std = obs.mean(0, dtype=np.float64), np.maximum(obs.std(0, dtype=np.float64), config.norm_min_std)
    else:
        mean, std = np.zeros(obs.shape[1]), np.ones(obs.shape[1])
    normalizer = Normalizer(mean, std)
    actor = Actor(obs.shape[1], actions.shape[1], config.hidden, normalizer)
    optimizer = torch.optim.Adam(actor.parameters(), lr=config.actor_lr)
    states, labels = torch.as_tensor(obs), torch.as_tensor(actions)
    weight = torch.ones(config.batch_size, actions.shape[1])
    generator = torch.Generator().manual_seed(config.seed)
    loss = torch.zeros(())
    for _ in range(config.steps):
        batch = torch.randint(0, len(states), (config.batch_size,), generator=generator)
        loss = bc_loss(actor.net(actor.normalizer(states[batch])), labels[batch], weight)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    save_torch_atomic(policy_state(actor, config, config.steps), run / POLICY_FILE)
    summary = {"updates": config.steps, "transitions": len(states) // symmetries, "symmetries": symmetries,
               "last_loss": round(float(loss.detach()), 6), "train_cpu_seconds": round(time.process_time() - began, 3)}
    atomic_write_json(run / SUMMARY_FILE, summary)
    return summary
