"""``learn env [--json]``: the spaces, pieces and parameters of ``LayeredTraffic-v0`` (docs/env.md)."""

from __future__ import annotations

import argparse
import json

from learn.cli.bad_input import BAD_INPUT, bad_input
from learn.mdp.dynamics import Rewards
from learn.mdp.layout import resolve_layout


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true", help="print one JSON object")


def run(args: argparse.Namespace) -> int:
    try:
        info = describe(args.scenario)
        print(json.dumps(info, indent=2) if args.json else "\n".join(f"{k}: {v}" for k, v in info.items()))
    except BAD_INPUT as error:
        return bad_input("env", error)
    return 0


def describe(scenario: str | None) -> dict:
    """The environment of ``scenario`` (None: the paper's): id, observation, action, parameters, rewards."""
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
