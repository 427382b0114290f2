"""``learn distil``: DAgger with the shielded rule as the expert, trained by behaviour cloning, for a
network that is safe without the shield (issue 24; the rounds: ``learn.distil``; docs/dagger.md).
Rerun the same command to continue a killed run."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from learn.distil import NETWORKS, RULES, DistilConfig, run_rounds
from learn.mdp.distributions import absolute
from swa.cli_arguments import nonnegative_int, nonnegative_number, positive_int, positive_number, seed_number
from traffic.scenario import ScenarioError

_DEFAULT = DistilConfig()


def _policy_file(text: str) -> str:
    """A policy file's path made absolute (a rerun from elsewhere finds it)."""
    if not text.endswith(".npz"):
        raise argparse.ArgumentTypeError(f"expected a policy file ending in .npz (learn export), got {text!r}")
    return str(Path(text).resolve())


def _rule(text: str) -> str:
    """A rule's name as is, or a policy file."""
    if text in RULES:
        return text
    try:
        return _policy_file(text)
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(f"expected {' or '.join(RULES)} or a policy file ending in .npz, "
                                         f"got {text!r}") from None


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.description = ("DAgger with the shielded rule as the expert and behaviour cloning; rerun the same command to "
                     "continue a killed run. `learn export OUT` writes the last round's policy as .npz.")
    p.add_argument("--out", metavar="OUT", required=True, help="run directory (created, or continued)")
    p.add_argument("--rounds", type=positive_int, default=_DEFAULT.rounds,
                   help="rounds, round 0 (the expert's rollouts) included (a rerun may raise it)")
    p.add_argument("--episodes", type=positive_int, default=_DEFAULT.episodes, help="rollouts per round")
    p.add_argument("--updates", type=positive_int, default=_DEFAULT.updates, help="Adam steps per round")
    p.add_argument("--rule", metavar="RULE", type=_rule, default=_DEFAULT.rule,
                   help=f"what the expert shields: {' or '.join(RULES)}, or a policy file (.npz) whose network proposes"
                        f" (default {_DEFAULT.rule})")
    p.add_argument("--margin", type=nonnegative_int, default=_DEFAULT.margin,
                   help="steps of look-ahead of the expert's early braking (0: the shielded rule itself)")
    p.add_argument("--buffer", type=nonnegative_number, default=_DEFAULT.buffer,
                   help="extra security distance of the expert's shield, where that shield keeps its decision "
                        "(the env's shield elsewhere; default 0)")
    p.add_argument("--learning-rate", type=positive_number, default=_DEFAULT.learning_rate,
                   help=f"Adam's learning rate (default {_DEFAULT.learning_rate:g}; lower it to fine-tune --start)")
    p.add_argument("--brake-weight", type=positive_number, default=_DEFAULT.brake_weight,
                   help="weight of a braking label in the loss (the others weigh 1)")
    p.add_argument("--failure-weight", type=positive_number, default=_DEFAULT.failure_weight,
                   help="weight of the states just before a collision of the network's rollouts (1: none)")
    p.add_argument("--failure-steps", type=positive_int, default=_DEFAULT.failure_steps,
                   help="how many steps before a collision --failure-weight covers")
    p.add_argument("--start", metavar="POLICY.npz", type=_policy_file,
                   help="continue the network of this policy file (learn export) in round 0, instead of a fresh one")
    p.add_argument("--reuse", metavar="RUN", type=lambda text: str(Path(text).resolve()),
                   help="another learn distil run: each of its rounds' visited states replaces this run's rollouts of "
                        "that round, relabelled by this run's expert where the two experts differ")
    p.add_argument("--symmetric", action="store_true",
                   help="extend the labelled states by the layout's car symmetries (as `learn train`'s BC)")
    p.add_argument("--no-features", dest="features", action="store_false",
                   help="the paper's 720-number observation, without the per-car features")
    p.add_argument("--network", choices=NETWORKS, default=_DEFAULT.network,
                   help="mlp: the paper's actor; pairwise: one network with shared weights decides each car from its "
                        "own numbers and those of its pairs (reads the 720 numbers; default mlp)")
    p.add_argument("--seed", type=seed_number, default=_DEFAULT.seed, help="seed of the rollouts and the training")
    p.add_argument("--eval-episodes", type=positive_int, default=_DEFAULT.eval_episodes,
                   help="evaluation states after each round")
    p.add_argument("--eval-seed", type=seed_number, default=_DEFAULT.eval_seed,
                   help="first reset seed of the evaluation states")
    p.add_argument("--threads", type=positive_int, default=_DEFAULT.torch_threads, help="torch threads")
    p.add_argument("--no-progress", action="store_true", help="no progress lines")


def run(args: argparse.Namespace) -> int:
    """``learn distil``: 0 done, 2 bad input."""
    try:
        config = DistilConfig(rounds=args.rounds, episodes=args.episodes, updates=args.updates, rule=args.rule,
                              margin=args.margin, learning_rate=args.learning_rate, brake_weight=args.brake_weight,
                              failure_weight=args.failure_weight, failure_steps=args.failure_steps,
                              symmetric=args.symmetric, start=args.start, buffer=args.buffer, reuse=args.reuse,
                              features=args.features, network=args.network,
                              seed=args.seed, eval_episodes=args.eval_episodes, eval_seed=args.eval_seed,
                              scenario=absolute(args.scenario), torch_threads=args.threads)
        summary = run_rounds(Path(args.out), config, not args.no_progress)
    except (OSError, ValueError, ScenarioError) as e:
        print(f"learn distil: error: {e}", file=sys.stderr)
        return 2
    print(json.dumps(summary))
    return 0
