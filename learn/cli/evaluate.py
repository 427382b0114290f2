"""``learn eval RUN/|POLICY.npz``: a policy and the solver on the same initial states (section 6).

``learn eval RUN/|POLICY.npz --episodes N [--json] [--solver] [--shield]`` plays the deterministic policy
of a run directory (``learn train``) or of an exported file (``learn export``) from the initial states
``reset(seed=S + i)``, i < N, through the runtime shield (``learn.mdp.shield``) with ``--shield``
(``learn.algo.evaluate``: success rate with a Wilson interval, collisions, return, length). With
``--solver`` the SWA-SMT solver solves the same states (``learn.solver_baseline``: one fresh process
per instance, ``--solver-timeout`` seconds each): its success rate with the same interval, and the
return and length of its solved episodes (the solver never plays an unsafe episode: an unsolved
instance has no episode, so no collision either).
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import asdict
from pathlib import Path

from learn.algo.evaluate import TEST_SEED, run_episodes, summarize
from learn.algo.policy import PolicyError
from learn.algo.policy_loader import load_policy
from learn.solver_baseline import solver_report
from swa.cli_arguments import positive_int, positive_seconds, seed_number

SOLVER_NOT_RUN = "not run (pass --solver; the solver takes seconds to minutes per instance)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("run", help="a run directory written by `learn train` or a policy .npz of `learn export`")
    p.add_argument("--shield", action="store_true", help="play through the runtime safety shield (docs/shield.md)")
    p.add_argument("--episodes", type=positive_int, default=200, help="initial states")
    p.add_argument("--seed", type=seed_number, default=TEST_SEED, help="first reset seed")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--solver", action="store_true", help="also run the SWA-SMT solver on the same initial states")
    p.add_argument("--solver-timeout", type=positive_seconds, default=60.0, help="seconds per instance")
    p.add_argument("--workers", type=positive_int, default=1, help="solver processes at once")
    p.add_argument("--no-progress", action="store_true", help="no progress line for the solver")


def run(args: argparse.Namespace) -> int:
    """``learn eval``: 0 done, 2 bad input."""
    try:
        act, info = load_policy(Path(args.run), args.scenario)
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
