"""``learn experiment``: TD3 from scratch against TD3BC with the dataset, several seeds, one command
(section 6, figure "rl"; the runs, the test and the results: ``learn.experiment``)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from learn.algo.config import Config
from learn.algo.train import check_device
from learn.data.dataset_format import DatasetError, check_output, load_dataset
from learn.experiment import RunFailed, markdown, run_experiment
from learn.mdp.distributions import absolute
from swa.cli_arguments import nonnegative_int, positive_int, positive_number


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", required=True, metavar="EXP", help="experiment directory (rerun to resume)")
    p.add_argument("--dataset", metavar="DIR", help="solver dataset (default: a scripted stand-in, see --help)")
    p.add_argument("--steps", type=positive_int, default=20_000, help="steps per run (paper 3000000)")
    p.add_argument("--seeds", type=positive_int, default=2, help="seeds per algorithm (paper 5)")
    p.add_argument("--jobs", type=positive_int, default=2, help="runs trained at once, one CPU thread each")
    p.add_argument("--device", default="cpu", help="cpu or cuda")
    p.add_argument("--alpha", type=positive_number, default=Config.alpha,
                   help="TD3BC's alpha (appendix E; 1.0 did better at the reduced budget, README)")
    p.add_argument("--start-steps", type=nonnegative_int, default=2_000, help="TD3's random steps")
    p.add_argument("--eval-interval", type=positive_int, default=2_000, help="steps between evaluations")
    p.add_argument("--eval-episodes", type=positive_int, default=50, help="episodes per evaluation")
    p.add_argument("--test-episodes", type=positive_int, default=200, help="held-out states for the final test")
    p.add_argument("--scripted-instances", type=positive_int, default=5_000,
                   help="instances of the stand-in dataset (without --dataset)")
    p.add_argument("--no-progress", action="store_true", help="no progress lines")


def run(args: argparse.Namespace) -> int:
    try:
        check_device(args.device)
        check_output(args.out, directory=True)
        base = Config(device=args.device, alpha=args.alpha, start_steps=args.start_steps,
                      eval_interval=args.eval_interval, eval_episodes=args.eval_episodes,
                      checkpoint_interval=max(args.eval_interval, args.steps // 10),
                      scenario=absolute(args.scenario))
        dataset = Path(args.dataset) if args.dataset else None
        if dataset is not None:
            load_dataset(dataset)  # fail early on a bad dataset
    except (ValueError, OSError) as e:  # DatasetError is a ValueError
        print(f"learn experiment: error: {e}", file=sys.stderr)
        return 2
    try:
        results = run_experiment(Path(args.out), dataset, args.steps, args.seeds, args.jobs, base,
                                 args.test_episodes, args.scripted_instances, not args.no_progress)
    except KeyboardInterrupt as e:
        print(f"learn experiment: {e or 'interrupted'}; run the same command again to resume", file=sys.stderr)
        return 130
    except DatasetError as e:
        print(f"learn experiment: error: {e}", file=sys.stderr)
        return 2
    except RunFailed as e:  # bad input stays 2; anything else of a run is an internal error
        print(f"learn experiment: error: {e}", file=sys.stderr)
        return 2 if e.code == 2 else 70
    print(markdown(results), end="")
    print(f"curves: {Path(args.out) / 'curve.png'}; numbers: {Path(args.out) / 'results.json'}")
    return 0
