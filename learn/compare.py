"""``learn eval`` (section 6): a policy and the solver on the same initial states (success rate with a
Wilson interval, collisions, return, length).

``learn eval RUN/|POLICY.npz --episodes N [--json] [--solver] [--shield]`` plays the deterministic policy
of a run directory (``learn train``) or of an exported file (``learn export``) from the initial states
``reset(seed=S + i)``, i < N, through the runtime shield (``learn.mdp.shield``) with ``--shield``. With
``--solver`` the SWA-SMT solver solves the same states (``learn.data.dataset``'s per-instance task: plan,
refinement, validation, replay in the env; one fresh process per instance, ``--solver-timeout`` seconds
each): its success rate with the same interval, and the return and length of its solved episodes (the
solver never plays an unsafe episode: an unsolved instance has no episode, so no collision either).
The policy's rollout and statistics are ``learn.algo.evaluate``; this module ties them to the solver
(``learn.data``), which is why it sits above both.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path

import numpy as np

from learn.algo.evaluate import TEST_SEED, run_episodes, summarize, wilson_interval
from swa.console import Progress, positive_int, positive_seconds, seed_number

SOLVER_NOT_RUN = "not run (pass --solver; the solver takes seconds to minutes per instance)"


def solver_report(first_seed: int, episodes: int, timeout: float, workers: int, scenario: str | None,
                  progress: bool = True) -> dict:
    """The SWA-SMT solver on the initial states ``reset(seed=first_seed + i)``, i < episodes."""
    from learn.data.dataset import solve_task
    from learn.data.solver import MARGIN
    from learn.data.workers import run_local

    tasks = [(i, first_seed + i, timeout, str(MARGIN), scenario) for i in range(episodes)]
    results = []
    with Progress("learn eval --solver", total=episodes, unit="instances", enabled=progress) as line:
        for result in run_local(tasks, workers, timeout, solve_task):
            results.append(result)
            line.update(len(results), f"{sum(r['arrays'] is not None for r in results)} solved")
    results.sort(key=lambda r: r["record"]["index"])
    solved = [r for r in results if r["arrays"] is not None]
    low, high = wilson_interval(len(solved), episodes)
    statuses: dict[str, int] = {}
    for r in results:
        statuses[r["record"]["status"]] = statuses.get(r["record"]["status"], 0) + 1
    return {"episodes": episodes, "success_rate": len(solved) / episodes, "success_low": low, "success_high": high,
            "statuses": statuses, "timeout_seconds": timeout,
            "seconds_median": float(np.median([r["record"]["seconds"] for r in results])),
            "mean_return_solved": float(np.mean([r["arrays"]["rewards"].sum() for r in solved])) if solved else None,
            "mean_length_solved": float(np.mean([len(r["arrays"]["rewards"]) for r in solved])) if solved else None}


def load_policy(path: Path, scenario: str | None) -> tuple[Callable[[np.ndarray], np.ndarray], dict]:
    """A run directory's policy or an exported .npz: (batch of observations -> actions, {algo, seed,
    scenario}); a scenario other than the policy's own is refused. Raises ``PolicyError``."""
    from learn.algo.export import NumpyPolicy, NumpyPolicyError
    from learn.algo.policy import PolicyError, load_run_policy
    from learn.mdp.features import obs_size
    from learn.mdp.layout import default_scenario_path, resolve_layout

    if path.is_dir() or path.suffix != ".npz":
        policy, config = load_run_policy(path, scenario)
        return policy.act, {"algo": config.algo, "seed": config.seed, "scenario": config.scenario,
                            "features": config.features}
    try:
        exported = NumpyPolicy(path)
    except NumpyPolicyError as e:
        raise PolicyError(str(e)) from None
    config = exported.meta.get("config", {})
    own = config.get("scenario", scenario)
    if scenario is not None and Path(scenario).resolve() != Path(own or default_scenario_path()).resolve():
        raise PolicyError(f"--scenario {scenario}: {path} was trained on {own or default_scenario_path()}; a policy "
                          "runs on its own scenario (leave out --scenario)")
    try:
        layout = resolve_layout(own)
    except (OSError, ValueError) as e:
        raise PolicyError(f"{path}: its scenario {own}: {e}") from None
    size = obs_size(layout, exported.features)
    if (exported.obs_dim, exported.act_dim) != (size, layout.n_cars):
        raise PolicyError(f"{path}: a policy of {exported.obs_dim} observations and {exported.act_dim} actions, the "
                          f"scenario has {size} and {layout.n_cars}")
    return exported.act, {"algo": config.get("algo"), "seed": config.get("seed"), "scenario": own,
                          "features": exported.features}


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("eval", help="evaluate a trained policy (and the solver) on fresh initial states")
    p.add_argument("run", help="a run directory written by `learn train` or a policy .npz of `learn export`")
    p.add_argument("--shield", action="store_true", help="play through the runtime safety shield (docs/shield.md)")
    p.add_argument("--episodes", type=positive_int, default=200, help="initial states")
    p.add_argument("--seed", type=seed_number, default=TEST_SEED, help="first reset seed")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--solver", action="store_true", help="also run the SWA-SMT solver on the same initial states")
    p.add_argument("--solver-timeout", type=positive_seconds, default=60.0, help="seconds per instance")
    p.add_argument("--workers", type=positive_int, default=1, help="solver processes at once")
    p.add_argument("--no-progress", action="store_true", help="no progress line for the solver")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    from learn.algo.policy import PolicyError

    try:
        act, info = load_policy(Path(args.run), getattr(args, "scenario", None))
    except PolicyError as e:
        print(f"learn eval: error: {e}", file=sys.stderr)
        return 2
    summary = summarize(run_episodes(act, args.seed, args.episodes, info["scenario"], shield=args.shield,
                                     features=info["features"]))
    report = {"run": str(args.run), "algo": info["algo"], "seed": info["seed"], "first_reset_seed": args.seed,
              "shield": args.shield, "policy": asdict(summary),
              "solver": solver_report(args.seed, args.episodes, args.solver_timeout, args.workers, info["scenario"],
                                      not args.no_progress)
              if args.solver else None}
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        print(_text(report))
    return 0


def _text(report: dict) -> str:
    lines = [f"{report['run']}: {report['algo'] or 'policy'} seed {report['seed']}, initial states "
             f"reset(seed={report['first_reset_seed']} + i)"]
    s = report["policy"]
    shielded = (f", shield replaced {100 * s['override_rate']:.1f}% of decisions, collisions from recoverable "
                f"initial states {s['collisions_from_recoverable']}" if s["shield"] else "")
    lines.append(f"  policy{' + shield' if s['shield'] else ''}  success {_rate(s)} over {s['episodes']} episodes, "
                 f"collisions {100 * s['collision_rate']:.1f}%, stalls {100 * s['stall_rate']:.1f}%, mean return "
                 f"{s['mean_return']:.1f}, mean length {s['mean_length']:.1f}; {100 * s['recoverable_rate']:.1f}% "
                 f"of the initial states recoverable, {100 * s['live_rate']:.1f}% live{shielded}")
    s = report["solver"]
    if s is None:
        lines.append(f"  solver  {SOLVER_NOT_RUN}")
    else:
        solved = (f", solved episodes: mean return {s['mean_return_solved']:.1f}, mean length "
                  f"{s['mean_length_solved']:.1f}" if s["mean_return_solved"] is not None else "")
        lines.append(f"  solver  success {_rate(s)}, statuses {s['statuses']}, median {s['seconds_median']:.1f} s "
                     f"per instance (limit {s['timeout_seconds']:g} s){solved}")
    return "\n".join(lines)


def _rate(s: dict) -> str:
    return (f"{100 * s['success_rate']:.1f}% (95% CI {100 * s['success_low']:.1f}-{100 * s['success_high']:.1f})")
