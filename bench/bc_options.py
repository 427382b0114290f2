"""Behaviour cloning with TD3BC's options: does ``bc_mask`` or ``features`` help an imitator? (docs/learn.md)

    python bench/bc_options.py DATASET_DIR [--updates 4000] [--episodes 100] [--seeds 0 1] [--mask] [--features]

Trains the actor of learn.algo.td3 (Config's network, normaliser from the dataset, std floored at
Config.norm_min_std) on the dataset's actions by the BC term of learn.algo.td3.bc_actor_loss alone
(no critic: alpha -> 0), with ``--mask`` over the cars on the road only and with ``--features`` on
the 765-number observations; then plays the deterministic policy from the ``learn eval`` states
(``reset(seed=TEST_SEED + i)``) and prints one JSON line per seed.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
import torch

from learn.algo.buffer import ReplayBuffer
from learn.algo.config import Config
from learn.algo.evaluate import TEST_SEED, run_episodes, summarize
from learn.algo.policy import TorchPolicy
from learn.algo.td3 import Actor, Normalizer
from learn.algo.train import with_features
from learn.data.dataset_format import load_dataset
from learn.mdp import features as car_features
from learn.mdp.layout import default_layout


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("data")
    parser.add_argument("--updates", type=int, default=4000)
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--mask", action="store_true")
    parser.add_argument("--features", action="store_true")
    args = parser.parse_args()
    torch.set_num_threads(1)
    layout, config = default_layout(), Config()
    expert = load_dataset(args.data)
    road = car_features.road_mask(layout, expert.observations)
    if args.features:
        expert = with_features(layout, expert)
    obs_dim = expert.observations.shape[1]
    buffer = ReplayBuffer(obs_dim, 9, 1, expert, expert_road=road)
    mean, std = buffer.state_stats(config.norm_min_std)
    obs, act = torch.as_tensor(expert.observations), torch.as_tensor(expert.actions)
    mask = torch.as_tensor(road if args.mask else np.ones_like(road)).float()
    for seed in args.seeds:
        torch.manual_seed(seed)
        actor = Actor(obs_dim, 9, config.hidden, Normalizer(mean, std))
        optimiser = torch.optim.Adam(actor.parameters(), config.actor_lr)
        generator = torch.Generator().manual_seed(seed)
        start = time.perf_counter()
        for _ in range(args.updates):
            batch = torch.randint(len(obs), (config.batch_size,), generator=generator)
            m = mask[batch]
            loss = (((actor(obs[batch]) - act[batch]) ** 2) * m).sum() / m.sum()
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
        seconds = time.perf_counter() - start
        with torch.no_grad():
            s = summarize(run_episodes(TorchPolicy(actor).act, TEST_SEED, args.episodes, features=args.features))
        print(json.dumps({"seed": seed, "mask": args.mask, "features": args.features, "updates": args.updates,
                          "transitions": len(expert), "episodes": s.episodes, "success": s.success_rate,
                          "success_ci": [s.success_low, s.success_high], "collision": s.collision_rate,
                          "mean_length": s.mean_length, "final_bc_loss": round(loss.item(), 5),
                          "train_seconds": round(seconds, 1)}), flush=True)


if __name__ == "__main__":
    main()
