"""``learn dataset``: solver episodes on random instances, ``--verify``, ``--pack``/``--unpack`` (docs/dataset.md)."""

from __future__ import annotations

import argparse
import json
import sys

from learn.cli.arguments import RAY_HELP, ray_address
from learn.data.dataset import generate, verify
from learn.data.dataset_format import check_output
from learn.data.pack import pack, unpack
from learn.data.solver import EPISODES, MARGIN
from swa.cli_arguments import exact_margin, positive_int, positive_seconds, seed_number
from traffic.scenario import ScenarioError


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--instances", type=positive_int, help="number of random instances")
    p.add_argument("--out", help="dataset directory (created, or continued when it exists)")
    p.add_argument("--workers", type=positive_int, default=1, help="local worker processes")
    p.add_argument("--ray", metavar="ADDRESS", type=ray_address, help=f"run as Ray tasks on ADDRESS: {RAY_HELP}")
    p.add_argument("--timeout", type=positive_seconds, default=60.0,
                   help="CPU seconds of the solver per instance (its worker's solving thread; load-independent)")
    p.add_argument("--seed", type=seed_number, default=0, help="dataset seed (instance seeds derive from it)")
    p.add_argument("--margin", type=exact_margin, default=MARGIN,
                   help="added to the security distance of the episodes, e.g. 1 or 3/2")
    p.add_argument("--episodes", choices=EPISODES, default="first",
                   help="which solution becomes the episode: z3's first model; greedy, every car as far as the "
                        "rules allow (z3 Optimize; slow); slack, the largest smallest gap at the same horizon "
                        "(docs/dataset.md)")
    p.add_argument("--greedy", dest="episodes", action="store_const", const="greedy",
                   help="the same as --episodes greedy")
    p.add_argument("--verify", metavar="DIR", help="replay every episode of DIR in the env instead")
    p.add_argument("--pack", metavar="DIR", help="write DIR as one small file (--out FILE): config, records, "
                                                  "actions (docs/dataset.md, Packs)")
    p.add_argument("--unpack", metavar="FILE", help="rebuild the dataset directory --out DIR of a pack by replay")
    p.add_argument("--no-progress", action="store_true", help="no progress line")


def run(args: argparse.Namespace) -> int:
    """``learn dataset``: 0 done (or verified), 1 an episode failed its replay, 2 bad input."""
    try:
        if args.verify:
            report = verify(args.verify, args.scenario)
            print(json.dumps({k: v for k, v in report.items() if k != "problems"}))
            for problem in report["problems"]:
                print(f"learn dataset --verify: {problem}", file=sys.stderr)
            return 1 if report["problems"] else 0
        if args.pack or args.unpack:
            if args.out is None:
                raise ValueError("--pack DIR and --unpack FILE need --out (the pack file, the dataset directory)")
            print(json.dumps(pack(args.pack, args.out) if args.pack else unpack(args.unpack, args.out)))
            return 0
        if args.instances is None or args.out is None:
            raise ValueError("--instances and --out are required (or --verify DIR)")
        check_output(args.out, directory=True)
        summary = generate(args.out, args.instances, seed=args.seed, timeout=args.timeout, workers=args.workers,
                           ray_address=args.ray, scenario=args.scenario, margin=args.margin, episodes=args.episodes,
                           progress=not args.no_progress)
        print(json.dumps(summary))
    except (OSError, ValueError, ScenarioError) as error:  # DatasetError is a ValueError
        print(f"learn dataset: {error}", file=sys.stderr)
        return 2
    return 0
