"""Can a network imitate the solver's episodes at all? Pure behaviour cloning as a check (README).

    python bench/bc_check.py DATASET_DIR [--updates 16000] [--episodes 50]

Trains the paper's actor shape (3 x 256 ReLU, tanh) by mean squared error on the dataset's
actions, states standardised by the dataset (std floored at 0.1, as in learn.algo.td3), then plays
the deterministic policy from the initial states of solved instances (the states it was trained
on) and from new ones, and prints success and collision counts.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import gymnasium as gym
import torch

import learn  # noqa: F401  (registers LayeredTraffic-v0)
from learn.data.dataset_format import load_dataset
from learn.mdp.rollout import rollout


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("data", type=Path)
    parser.add_argument("--updates", type=int, default=16_000)
    parser.add_argument("--episodes", type=int, default=50)
    args = parser.parse_args()
    torch.set_num_threads(1)
    torch.manual_seed(0)
    data = load_dataset(args.data)
    obs, act = torch.tensor(data.observations), torch.tensor(data.actions)
    mean, std = obs.mean(0), obs.std(0).clamp_min(0.1)
    layers, width = [], 720
    for _ in range(3):
        layers += [torch.nn.Linear(width, 256), torch.nn.ReLU()]
        width = 256
    actor = torch.nn.Sequential(*layers, torch.nn.Linear(256, 9), torch.nn.Tanh())
    optimiser = torch.optim.Adam(actor.parameters(), 1e-3)
    for _ in range(args.updates):
        batch = torch.randint(len(obs), (256,))
        loss = ((actor((obs[batch] - mean) / std) - act[batch]) ** 2).mean()
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
    records = [json.loads(line) for line in (args.data / "records.jsonl").read_text().splitlines()]
    trained = [r["seed"] for r in records if r["status"] == "solved"][: args.episodes]
    env = gym.make("LayeredTraffic-v0")
    report = {"updates": args.updates, "final_mse": round(loss.item(), 5)}

    @torch.no_grad()
    def policy(state):
        return actor((torch.tensor(state) - mean) / std).numpy()

    for name, seeds in (("trained_states", trained), ("new_states", range(5000, 5000 + args.episodes))):
        success = collision = steps = 0
        for seed in seeds:
            episode = list(rollout(env, policy, *env.reset(seed=seed)))
            steps += len(episode)
            info = episode[-1].next_info
            success += bool(info["success"])
            collision += bool(info["collision"])
        report[name] = {"episodes": len(seeds), "success": success, "collision": collision,
                        "mean_length": round(steps / len(seeds), 1)}
    print(json.dumps(report))


if __name__ == "__main__":
    main()
