"""``learn`` command line: the environment of docs/env.md.

* ``learn env [--json]``: the spaces, pieces and parameters of ``LayeredTraffic-v0``;
* ``learn render [--seed S] -o FILE.png``: a picture of an initial state;
* ``learn rollout [--episodes N] [--num-envs K] [--seed S]``: random-action episodes with the
  vector env: success and collision rates, mean return, steps per second.

Exit codes (DESIGN.md): 0 success, 2 bad input or usage.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np
from PIL import Image

from learn import dataset, evaluate, experiment, export, play, plot, train
from learn.dynamics import Rewards
from learn.env import LayeredTrafficEnv
from learn.layout import resolve_layout
from learn.vector_env import LayeredTrafficVectorEnv
from traffic.scenario import ScenarioError


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="learn", description="The traffic MDP of the paper's appendix D.")
    parser.add_argument("--scenario", help="scenario YAML (default: models/traffic/paper.yaml)")
    sub = parser.add_subparsers(dest="command", required=True)
    env = sub.add_parser("env", help="describe the environment")
    env.add_argument("--json", action="store_true")
    render = sub.add_parser("render", help="draw an initial state")
    render.add_argument("--seed", type=int, default=0)
    render.add_argument("-o", "--output", required=True)
    rollout = sub.add_parser("rollout", help="random-action episodes (vector env)")
    rollout.add_argument("--episodes", type=int, default=1000)
    rollout.add_argument("--num-envs", type=int, default=64)
    rollout.add_argument("--seed", type=int, default=0)
    dataset.add_parser(sub)
    for module in (train, evaluate, plot, play, export, experiment):  # the learning commands (section 6)
        module.add_parser(sub)
    return parser


def describe(scenario: str | None) -> dict:
    layout = resolve_layout(scenario)
    rewards = Rewards()
    return {
        "id": "LayeredTraffic-v0",
        "observation": {"size": layout.obs_size, "pieces": list(layout.piece_names), "slots": layout.slots,
                        "fields": ["position / piece length", "speed / max_speed", "id_a", "id_b", "present"]},
        "action": {"size": layout.n_cars, "cars": list(layout.car_ids),
                   "speed_change_per_step": [-layout.speed_step_down, layout.speed_step_up]},
        "params": {"time_step": layout.time_step, "max_speed": layout.max_speed,
                   "security_distance": layout.security_distance, "episode_steps": layout.episode_steps},
        "rewards": {"success": rewards.success, "collision": rewards.collision, "speed_weight": rewards.speed_weight,
                    "distance_weight": rewards.distance_weight,
                    "distance_clamp": rewards.distance_clamp_factor * layout.security_distance},
    }


def rollout(scenario: str | None, episodes: int, num_envs: int, seed: int) -> dict:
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


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    if args.command == "dataset":
        return dataset.run_command(args)
    if hasattr(args, "func"):  # train, eval, plot, play, export, experiment
        return args.func(args)
    try:
        if args.command == "env":
            info = describe(args.scenario)
            print(json.dumps(info, indent=2) if args.json else "\n".join(f"{k}: {v}" for k, v in info.items()))
        elif args.command == "render":
            env = LayeredTrafficEnv(args.scenario, render_mode="rgb_array")
            env.reset(seed=args.seed)
            Image.fromarray(env.render()).save(args.output)
        else:
            if args.episodes < 1 or args.num_envs < 1:
                raise ValueError("--episodes and --num-envs must be at least 1")
            print(json.dumps(rollout(args.scenario, args.episodes, args.num_envs, args.seed)))
    except (OSError, ValueError, ScenarioError) as error:
        print(f"learn: {error}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
