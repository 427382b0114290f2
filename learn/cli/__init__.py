"""``learn``: the command line of the learning layer (docs/learn.md; the env: docs/env.md).

One module of this package per command, each with the same two functions: ``add_arguments(parser)``
(its options) and ``run(args) -> int`` (its exit code). :data:`COMMANDS` names them with their help
lines; :func:`main` finds the command in the arguments and imports that command's module alone, so
``learn env`` loads no torch and ``learn --help`` lists every command without importing any.

Exit codes (docs/design.md): 0 success, 1 a proven negative answer only (``dataset --verify``: an
episode fails its replay), 2 bad input or usage (a file that cannot be read or written included),
3 a limit, 70 an internal error (a bug), 130 interrupted (a checkpoint was written).
"""

from __future__ import annotations

import argparse
import importlib
import sys
from types import ModuleType

from learn.mdp.distributions import DISTRIBUTIONS, is_distribution_name
from swa.cli_arguments import HelpFormatter
from swa.console import run_main

COMMANDS: dict[str, tuple[str, str]] = {
    "env": ("env", "describe the environment"),
    "render": ("render", "draw an initial state"),
    "rollout": ("rollout", "random-action episodes (vector env)"),
    "dataset": ("dataset", "solver episodes on random instances (docs/dataset.md)"),
    "train": ("train", "train TD3 or TD3BC (section 6, appendix E)"),
    "eval": ("evaluate", "evaluate a trained policy (and the solver) on fresh initial states"),
    "plot": ("plot", "success rate against steps for several runs and seeds"),
    "play": ("play", "draw one episode of a trained policy (.gif or .html)"),
    "export": ("export", "write a run's policy as numpy weights (.npz) for NumpyPolicy"),
    "experiment": ("experiment", "TD3 from scratch vs TD3BC + dataset, several seeds (section 6)"),
    "dagger": ("dagger", "DAgger: roll the policy out, label visited states with the solver, aggregate, retrain"
                         " (docs/dagger.md)"),
    "distil": ("distil", "DAgger with the shielded rule as the expert and behaviour cloning: a network safe without"
                         " the shield (docs/dagger.md)"),
}
"""Command name -> (its module in this package, its line in ``learn --help``), in the order listed."""


def command_module(command: str) -> ModuleType:
    """The module of ``command`` (imported now if it was not)."""
    return importlib.import_module(f"{__name__}.{COMMANDS[command][0]}")


def _global_options(parser: argparse.ArgumentParser) -> None:
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--scenario", help="scenario YAML (default: models/traffic/paper.yaml); a run's own"
                                          " scenario for eval, play and export")
    where.add_argument("--distribution", choices=tuple(DISTRIBUTIONS),
                       help="a named initial-state distribution (a scenario and how its initial states are drawn,"
                            " docs/env.md \"Distributions\"; default: a run's own, else paper)")


def command_of(argv: list[str]) -> str | None:
    """The command that ``argv`` names, read the way :func:`build_parser`'s parser reads it (None
    when there is none or the global options are malformed: the full parser then says why)."""
    scan = argparse.ArgumentParser(add_help=False, exit_on_error=False)
    _global_options(scan)
    scan.add_argument("command", nargs="?")
    try:
        command = scan.parse_known_args(argv)[0].command
    except argparse.ArgumentError:
        return None
    return command if command in COMMANDS else None


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The ``learn`` parser: every command with its help line, and the options of ``command`` alone."""
    parser = argparse.ArgumentParser(prog="learn", description="The traffic MDP of the paper's appendix D.",
                                     formatter_class=HelpFormatter)
    _global_options(parser)
    sub = parser.add_subparsers(dest="command", required=True)
    for name, (_, text) in COMMANDS.items():
        command_parser = sub.add_parser(name, help=text, formatter_class=HelpFormatter)
        if name == command:
            command_module(name).add_arguments(command_parser)
    return parser


def main(argv: list[str] | None = None) -> int:
    return run_main("learn", lambda: _main(sys.argv[1:] if argv is None else list(argv)))


def _main(argv: list[str]) -> int:
    args = build_parser(command_of(argv)).parse_args(argv)
    if args.distribution is not None:  # every command's scenario argument takes a distribution's name
        args.scenario = args.distribution
    elif is_distribution_name(args.scenario):  # --scenario is a file, whatever its name
        args.scenario = f"./{args.scenario}"
    return command_module(args.command).run(args)
