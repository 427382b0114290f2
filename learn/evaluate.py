"""Evaluation of a policy (section 6): success rate with a Wilson interval, collisions, return, length.

``learn eval RUN/ --episodes N [--json]`` plays the run's deterministic policy from the initial
states ``reset(seed=S + i)``, i < N. The SWA-SMT solver's numbers on the same states are pending:
the solver entry point (``traffic.solve`` / ``learn dataset``) does not exist yet, so the report
says so (``"solver": null``) instead of inventing them.
A successful episode has return >= 2000 (appendix D), i.e. the env's ``success`` flag.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from learn.vector_env import LayeredTrafficVectorEnv

TEST_SEED = 2_000_000
"""Default first seed of ``learn eval``: states apart from training (random seeds < 2^31 are drawn for
training episodes) and from the evaluations during training (``Config.eval_seed`` = 1e6 onwards)."""


SOLVER_PENDING = "pending: no SWA-SMT solver entry point (traffic.solve) exists yet"


@dataclass(frozen=True)
class Outcomes:
    """Per episode: success, collision, return, length (arrays of the same length)."""

    success: np.ndarray
    collision: np.ndarray
    returns: np.ndarray
    lengths: np.ndarray


@dataclass(frozen=True)
class Summary:
    episodes: int
    success_rate: float
    success_low: float
    success_high: float
    """95% Wilson score interval of the success rate."""
    collision_rate: float
    mean_return: float
    mean_length: float


def wilson_interval(successes: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (95% for the default z)."""
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return max(0.0, centre - half), min(1.0, centre + half)


def summarize(outcomes: Outcomes) -> Summary:
    n = len(outcomes.success)
    wins = int(outcomes.success.sum())
    low, high = wilson_interval(wins, n)
    return Summary(n, wins / n, low, high, float(outcomes.collision.mean()), float(outcomes.returns.mean()),
                   float(outcomes.lengths.mean()))


def run_episodes(policy: Callable[[np.ndarray], np.ndarray], first_seed: int, episodes: int,
                 scenario: str | None = None) -> Outcomes:
    """Play ``policy`` (a batch of observations -> a batch of actions) once from each ``reset(seed=first_seed + i)``.

    The episodes run side by side in :class:`LayeredTrafficVectorEnv`, whose sub-environment i is
    ``LayeredTraffic-v0`` reset with seed ``first_seed + i``.
    """
    env = LayeredTrafficVectorEnv(episodes, scenario=scenario)
    obs, _ = env.reset(seed=[first_seed + i for i in range(episodes)])
    running = np.ones(episodes, dtype=bool)
    success, collision = np.zeros(episodes, dtype=bool), np.zeros(episodes, dtype=bool)
    returns, lengths = np.zeros(episodes), np.zeros(episodes, dtype=np.int64)
    while running.any():
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        returns[running] += reward[running]
        lengths[running] += 1
        success |= running & info["success"]
        collision |= running & info["collision"]
        running &= ~(terminated | truncated)
    return Outcomes(success, collision, returns, lengths)


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("eval", help="evaluate a trained policy (and the solver) on fresh initial states")
    p.add_argument("run", help="a run directory written by `learn train`")
    p.add_argument("--episodes", type=int, default=200)
    p.add_argument("--seed", type=int, default=TEST_SEED, help="first reset seed (default %(default)s)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    from learn.policy import PolicyError, load_torch_policy

    if args.episodes <= 0:
        print("learn eval: error: --episodes must be positive", file=sys.stderr)
        return 2
    try:
        policy, config = load_torch_policy(Path(args.run))
    except PolicyError as e:
        print(f"learn eval: error: {e}", file=sys.stderr)
        return 2
    summary = summarize(run_episodes(policy.act, args.seed, args.episodes, config.scenario))
    report = {"run": str(args.run), "algo": config.algo, "seed": config.seed, "first_reset_seed": args.seed,
              "policy": asdict(summary),
              "solver": None, "solver_note": SOLVER_PENDING}
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        print(_text(report))
    return 0


def _text(report: dict) -> str:
    lines = [f"{report['run']}: {report['algo']} seed {report['seed']}, initial states "
             f"reset(seed={report['first_reset_seed']} + i)"]
    for name in ("policy", "solver"):
        s = report[name]
        if s is None:
            lines.append(f"  {name:7s} {report['solver_note']}")
            continue
        lines.append(f"  {name:7s} success {100 * s['success_rate']:.1f}% (95% CI {100 * s['success_low']:.1f}-"
                     f"{100 * s['success_high']:.1f}) over {s['episodes']} episodes, collisions "
                     f"{100 * s['collision_rate']:.1f}%, mean return {s['mean_return']:.1f}, mean length "
                     f"{s['mean_length']:.1f}")
    return "\n".join(lines)
