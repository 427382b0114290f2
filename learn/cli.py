"""``learn`` command line: the environment of docs/env.md.

* ``learn env [--json]``: the spaces, pieces and parameters of ``LayeredTraffic-v0``;
* ``learn render [--seed S] -o FILE.png``: a picture of an initial state;
* ``learn rollout [--episodes N] [--num-envs K] [--seed S]``: random-action episodes with the
  vector env: success and collision rates, mean return, steps per second.

Exit codes (docs/design.md): 0 success, 1 a proven negative answer only (``dataset --verify``: an
episode fails its replay), 2 bad input or usage (a file that cannot be read or written included),
3 a limit, 70 an internal error (a bug), 130 interrupted (a checkpoint was written).
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np
from PIL import Image

from learn import compare, dagger, experiment, play
from learn.algo import export, plot, train
from learn.data import dataset
from learn.data.dataset_format import check_output
from learn.mdp.dynamics import Rewards
from learn.mdp.env import LayeredTrafficEnv
from learn.mdp.layout import resolve_layout
from learn.mdp.vector_env import LayeredTrafficVectorEnv
from swa.console import HelpFormatter, positive_int, run_main, seed_number
from traffic.scenario import ScenarioError


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="learn", description="The traffic MDP of the paper's appendix D.",
                                     formatter_class=HelpFormatter)
    parser.add_argument("--scenario", help="scenario YAML (default: models/traffic/paper.yaml); a run's own"
                                           " scenario for eval, play and export")
    sub = parser.add_subparsers(dest="command", required=True)
    env = sub.add_parser("env", help="describe the environment")
    env.add_argument("--json", action="store_true", help="print one JSON object")
    render = sub.add_parser("render", help="draw an initial state")
    render.add_argument("--seed", type=seed_number, default=0, help="reset seed of the state")
    render.add_argument("-o", "--output", required=True, help="image file (.png)")
    rollout = sub.add_parser("rollout", help="random-action episodes (vector env)")
    rollout.add_argument("--episodes", type=positive_int, default=1000, help="episodes to play")
    rollout.add_argument("--num-envs", type=positive_int, default=64, help="environments side by side")
    rollout.add_argument("--seed", type=seed_number, default=0, help="first reset seed")
    dataset.add_parser(sub)
    for module in (train, compare, plot, play, export, experiment, dagger):  # the learning commands (section 6)
        module.add_parser(sub)
    for command in sub.choices.values():
        command.formatter_class = HelpFormatter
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
    return run_main("learn", lambda: _main(argv))


def _main(argv: list[str] | None) -> int:
    args = _parser().parse_args(argv)
    try:
        if args.command == "dataset":
            return dataset.run_command(args)
        if hasattr(args, "func"):  # train, eval, plot, play, export, experiment
            return args.func(args)
        if args.command == "env":
            info = describe(args.scenario)
            print(json.dumps(info, indent=2) if args.json else "\n".join(f"{k}: {v}" for k, v in info.items()))
        elif args.command == "render":
            check_output(args.output)
            env = LayeredTrafficEnv(args.scenario, render_mode="rgb_array")
            env.reset(seed=args.seed)
            Image.fromarray(env.render()).save(args.output)
        else:
            print(json.dumps(rollout(args.scenario, args.episodes, args.num_envs, args.seed)))
    except (OSError, ValueError, ScenarioError) as error:  # files that cannot be read or written, bad input
        print(f"learn {args.command}: error: {_diagnostics(error)}", file=sys.stderr)
        return 2
    return 0


def _diagnostics(error: Exception) -> str:
    if isinstance(error, ScenarioError):
        return "\n".join(map(str, error.diagnostics))
    if isinstance(error, OSError) and error.filename is not None and error.strerror:
        return f"{error.filename}: {error.strerror}"
    return str(error)


if __name__ == "__main__":
    sys.exit(main())
