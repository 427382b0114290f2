"""Steps per second of the environment (issue 10: the continuous collision test must stay fast).

    python bench/env_steps.py [--steps 10000] [--envs 1 16 64]

Random actions (seeded), same-step autoreset; counts environment steps (a vector step of N
environments is N steps), so the numbers compare across batch sizes. Timings on a shared
machine are noisy: take the best of ``--repeat`` runs.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from learn.mdp.dynamics import step
from learn.mdp.env import LayeredTrafficEnv
from learn.mdp.vector_env import LayeredTrafficVectorEnv


def scalar(steps: int) -> float:
    env, rng = LayeredTrafficEnv(), np.random.default_rng(0)
    env.reset(seed=0)
    began = time.perf_counter()
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(rng.uniform(-1, 1, 9).astype(np.float32))
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - began)


def vector(steps: int, envs: int) -> float:
    env, rng = LayeredTrafficVectorEnv(envs), np.random.default_rng(0)
    env.reset(seed=0)
    calls = max(1, steps // envs)
    began = time.perf_counter()
    for _ in range(calls):
        env.step(rng.uniform(-1, 1, (envs, 9)).astype(np.float32))
    return calls * envs / (time.perf_counter() - began)


def kernel(steps: int, envs: int) -> float:
    """``learn.mdp.dynamics.step`` alone on ``envs`` initial states (no resets, no observation)."""
    env = LayeredTrafficVectorEnv(envs)
    env.reset(seed=0)
    cars, rng = env.cars, np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (envs, 9))
    calls = max(1, steps // envs)
    began = time.perf_counter()
    for _ in range(calls):
        step(env.layout, env.rewards, cars, actions)
    return calls * envs / (time.perf_counter() - began)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=10_000)
    parser.add_argument("--envs", type=int, nargs="+", default=[16, 64])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    print(f"scalar env: {max(scalar(args.steps) for _ in range(args.repeat)):,.0f} steps/s")
    for n in args.envs:
        print(f"vector env x{n}: {max(vector(args.steps, n) for _ in range(args.repeat)):,.0f} steps/s")
        print(f"dynamics.step x{n}: {max(kernel(args.steps, n) for _ in range(args.repeat)):,.0f} steps/s")


if __name__ == "__main__":
    main()
