"""``learn dagger``: DAgger with the solver as the expert (section 6; docs/dagger.md; the rounds:
``learn.dagger``). Rerun the same command to continue a killed run."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from learn.algo.config import Config
from learn.algo.evaluate import TEST_SEED
from learn.algo.train import check_device
from learn.cli.arguments import RAY_HELP, ray_address
from learn.cli.train import read_config_file
from learn.dagger import Interrupted, Settings, run_rounds
from learn.data.dataset_format import DatasetError, check_output
from learn.data.solver import EPISODES, MARGIN
from learn.mdp.distributions import absolute
from swa.cli_arguments import exact_margin, nonnegative_int, positive_int, positive_seconds, seed_number
from traffic.scenario import ScenarioError


def _steps_list(text: str) -> tuple[int, ...]:
    try:
        values = tuple(sorted({int(v) for v in text.split(",")}))
    except ValueError:
        values = ()
    if not values or min(values) < 1:
        raise argparse.ArgumentTypeError(f"expected whole numbers >= 1 separated by commas (e.g. 2,5), not {text!r}")
    return values


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.description = "DAgger with the solver as the expert; rerun the same command to continue a killed run."
    p.add_argument("--dataset", metavar="DIR", required=True, help="solver dataset to start from (copied, not changed)")
    p.add_argument("--out", metavar="OUT", required=True, help="run directory (created, or continued)")
    p.add_argument("--rounds", type=positive_int, default=3, help="rounds, round 0 included (a rerun may raise it)")
    p.add_argument("--steps", type=positive_int, required=True, help="training steps of every round")
    p.add_argument("--states", type=positive_int, default=50, help="rollouts (fresh initial states) per round")
    p.add_argument("--before", type=_steps_list, default=(5, 10),
                   help="label the states this many steps before each failure (comma-separated)")
    p.add_argument("--sample", type=nonnegative_int, default=10,
                   help="also label this many visited states drawn uniformly")
    p.add_argument("--timeout", type=positive_seconds, default=20.0,
                   help="CPU seconds of the solver per state (its worker's solving thread; load-independent)")
    p.add_argument("--workers", type=positive_int, default=1, help="local solver processes")
    p.add_argument("--ray", metavar="ADDRESS", type=ray_address, help=f"solve as Ray tasks on ADDRESS: {RAY_HELP}")
    p.add_argument("--margin", type=exact_margin, default=MARGIN, help="added to the security distance of the labels")
    p.add_argument("--episodes", choices=EPISODES, default="first",
                   help="which solver solution becomes a label's episode, as in learn dataset --episodes")
    p.add_argument("--greedy", dest="episodes", action="store_const", const="greedy",
                   help="the same as --episodes greedy")
    p.add_argument("--seed", type=seed_number, default=0, help="seed of the rollouts, the sample and the training")
    p.add_argument("--eval-episodes", type=positive_int, default=100, help="held-out states after each round")
    p.add_argument("--eval-seed", type=seed_number, default=TEST_SEED, help="first reset seed of the held-out states")
    p.add_argument("--config", metavar="FILE", help="JSON object of learn.algo.config.Config fields for training")
    p.add_argument("--threads", type=positive_int, help="torch threads (default: the config's)")
    p.add_argument("--device", help="cpu or cuda (default: the config's)")
    p.add_argument("--no-progress", action="store_true", help="no progress lines")


def settings_of(args: argparse.Namespace) -> Settings:
    """The run's settings from the command line; ValueError on bad input."""
    out, source = Path(args.out).resolve(), Path(args.dataset).resolve()
    if not source.is_dir():
        raise DatasetError(f"--dataset {args.dataset}: not a directory")
    if args.sample < 0:
        raise ValueError(f"--sample {args.sample}: expected a whole number >= 0")
    if args.margin < MARGIN:
        raise ValueError(f"--margin must be at least {MARGIN} (the float-safety margin, docs/dataset.md)")
    if out == source or source in out.parents:
        raise ValueError(f"--out {args.out}: inside --dataset {args.dataset}; the source dataset is only read")
    scenario = absolute(args.scenario)
    base = read_config_file(args.config) if args.config else {}
    flags = {"dataset": str(out / "data"), "steps": args.steps, "seed": args.seed, "scenario": scenario}
    flags |= {k: v for k, v in (("torch_threads", args.threads), ("device", args.device)) if v is not None}
    config = Config.from_dict(base).replace(**flags)
    check_device(config.device)
    return Settings(str(source), args.rounds, args.states, tuple(args.before), args.sample, args.timeout,
                    str(args.margin), args.episodes, args.seed, args.eval_episodes, args.eval_seed, scenario,
                    config.to_dict())


def run(args: argparse.Namespace) -> int:
    """``learn dagger``: 0 done, 2 bad input, 130 interrupted (rerun to continue)."""
    try:
        check_output(args.out, directory=True)
        summary = run_rounds(Path(args.out), settings_of(args), args.workers, args.ray, not args.no_progress)
    except Interrupted as e:
        print(f"learn dagger: {e}; rerun the same command to continue", file=sys.stderr)
        return 130
    except (OSError, ValueError, ScenarioError) as e:  # DatasetError and CheckpointError are ValueErrors
        print(f"learn dagger: error: {e}", file=sys.stderr)
        return 2
    print(json.dumps(summary))
    return 0

