"""``learn rollout [--episodes N] [--num-envs K] [--seed S]``: random-action episodes with the vector
env: success and collision rates, mean return, steps per second (docs/env.md)."""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from learn.cli.bad_input import BAD_INPUT, bad_input
from learn.mdp.vector_env import LayeredTrafficVectorEnv
from swa.cli_arguments import positive_int, seed_number


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--episodes", type=positive_int, default=1000, help="episodes to play")
    parser.add_argument("--num-envs", type=positive_int, default=64, help="environments side by side")
    parser.add_argument("--seed", type=seed_number, default=0, help="first reset seed")


def run(args: argparse.Namespace) -> int:
    try:
        print(json.dumps(random_episodes(args.scenario, args.episodes, args.num_envs, args.seed)))
    except BAD_INPUT as error:
        return bad_input("rollout", error)
    return 0


def random_episodes(scenario: str | None, episodes: int, num_envs: int, seed: int) -> dict:
    """At least ``episodes`` episodes of uniformly random actions, ``num_envs`` side by side."""
    vec = LayeredTrafficVectorEnv(num_envs, scenario)
    rng = np.random.default_rng(seed)
    vec.reset(seed=seed)
    returns, successes, collisions = [], 0, 0
    running = np.zeros(num_envs)
    steps, start = 0, time.perf_counter()
    while len(returns) < episodes:
        _, rewards, terminated, truncated, infos = vec.step(rng.uniform(-1, 1, (num_envs, vec.layout.n_cars)))
        running += rewards
        steps += num_envs
        for i in np.flatnonzero(terminated | truncated):
            returns.append(float(running[i]))
            successes += bool(infos["success"][i])
            collisions += bool(infos["collision"][i])
            running[i] = 0.0
    n = len(returns)
    return {"episodes": n, "success_rate": successes / n, "collision_rate": collisions / n,
            "mean_return": float(np.mean(returns)), "steps_per_second": steps / (time.perf_counter() - start)}
