"""``learn render [--seed S] -o FILE.png``: a picture of the initial state of ``reset(seed=S)`` (docs/env.md)."""

from __future__ import annotations

import argparse

from PIL import Image

from learn.cli.bad_input import BAD_INPUT, bad_input
from learn.data.dataset_format import check_output
from learn.mdp.env import LayeredTrafficEnv
from swa.cli_arguments import seed_number


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seed", type=seed_number, default=0, help="reset seed of the state")
    parser.add_argument("-o", "--output", required=True, help="image file (.png)")


def run(args: argparse.Namespace) -> int:
    try:
        check_output(args.output)
        env = LayeredTrafficEnv(args.scenario, render_mode="rgb_array")
        env.reset(seed=args.seed)
        Image.fromarray(env.render()).save(args.output)
    except BAD_INPUT as error:
        return bad_input("render", error)
    return 0
