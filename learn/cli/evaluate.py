"""``learn eval [RUN/|POLICY.npz]``: a policy, rule-based baselines and the solver on the same initial states
(section 6; docs/learn.md, "Baselines and paired comparisons").

``learn eval [RUN/|POLICY.npz] --episodes N [--json] [--solver] [--shield] [--baseline RULE ...]`` plays the
deterministic policy of a run directory (``learn train``) or of an exported file (``learn export``), and
each ``--baseline`` rule (``learn.algo.rules``: full-throttle, half, zero, random), from the initial states
``reset(seed=S + i)``, i < N, through the runtime shield (``learn.mdp.shield``) with ``--shield``
(``learn.algo.evaluate``: success rate with a Wilson interval, collisions, stalls, shield
interventions, return, length). With ``--solver`` the SWA-SMT solver solves the same states
(``learn.solver_baseline``: one fresh process per instance, ``--solver-timeout`` CPU seconds each):
its success rate with the same interval, at each CPU budget up to its limit, and the return and
length of its solved episodes (the solver never plays an unsafe episode: an unsolved instance has
no episode, so no collision either). Every controller is compared pairwise (``learn.algo.paired``:
discordant counts, exact McNemar p) with full throttle behind the shield, and with the solver at
its limit.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import asdict
from pathlib import Path

from learn.algo.evaluate import TEST_SEED, Outcomes, run_episodes, summarize
from learn.algo.paired import paired
from learn.algo.policy import PolicyError
from learn.algo.policy_loader import load_policy
from learn.algo.rules import RULES, rule_policy
from learn.mdp.layout import resolve_layout
from learn.solver_baseline import SolverOutcomes, solve_states, solver_report
from swa.cli_arguments import positive_int, positive_seconds, seed_number

SOLVER_NOT_RUN = "not run (pass --solver; the solver takes seconds to minutes per instance)"
REFERENCE = "full-throttle behind the shield"
"""The rule every controller is compared with (issue 24: it sits at the shield's ceiling on the
paper's distribution)."""


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("run", nargs="?", help="a run directory written by `learn train` or a policy .npz of "
                                          "`learn export` (optional with --baseline)")
    p.add_argument("--baseline", action="append", choices=RULES, default=[], metavar="RULE",
                   help=f"also evaluate a rule-based controller on the same states (repeatable): {', '.join(RULES)}")
    p.add_argument("--shield", action="store_true",
                   help="play the policy and the baselines through the runtime safety shield (docs/shield.md)")
    p.add_argument("--episodes", type=positive_int, default=200, help="initial states")
    p.add_argument("--seed", type=seed_number, default=TEST_SEED, help="first reset seed")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--solver", action="store_true", help="also run the SWA-SMT solver on the same initial states")
    p.add_argument("--solver-timeout", type=positive_seconds, default=60.0,
                   help="CPU seconds per instance (of the worker's solving thread: load-independent)")
    p.add_argument("--workers", type=positive_int, default=1, help="solver processes at once")
    p.add_argument("--no-progress", action="store_true", help="no progress line for the solver")


def run(args: argparse.Namespace) -> int:
    """``learn eval``: 0 done, 2 bad input."""
    if args.run is None and not args.baseline:
        print("learn eval: error: give a policy (RUN/ or POLICY.npz), a --baseline, or both", file=sys.stderr)
        return 2
    info = {"algo": None, "seed": None, "scenario": args.scenario}
    if args.run is not None:
        try:
            act, info = load_policy(Path(args.run), args.scenario)
        except PolicyError as e:
            print(f"learn eval: error: {e}", file=sys.stderr)
            return 2
    scenario, n_cars = info["scenario"], resolve_layout(info["scenario"]).n_cars

    def play(policy, shield: bool, features: bool = False) -> Outcomes:
        return run_episodes(policy, args.seed, args.episodes, scenario, shield=shield, features=features)

    played = {} if args.run is None else {"policy": play(act, args.shield, info["features"])}
    for name in dict.fromkeys(args.baseline):
        played[name] = play(rule_policy(name, n_cars, args.seed), args.shield)
    reference = (played["full-throttle"] if "full-throttle" in played and args.shield
                 else play(rule_policy("full-throttle", n_cars, args.seed), True))
    solver = (solve_states(args.seed, args.episodes, args.solver_timeout, args.workers, scenario,
                           not args.no_progress) if args.solver else None)
    rows = {name: _row(outcomes, reference, solver) for name, outcomes in played.items()}
    report = {"run": None if args.run is None else str(args.run), "algo": info["algo"], "seed": info["seed"],
              "scenario": scenario, "first_reset_seed": args.seed, "shield": args.shield,
              "policy": rows.pop("policy", None),
              "baselines": rows, "solver": None if solver is None else solver_report(solver)}
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        print(_text(report))
    return 0


def _row(outcomes: Outcomes, reference: Outcomes, solver: SolverOutcomes | None) -> dict:
    """One controller's summary and its paired comparisons (docs/learn.md, "learn eval --json")."""
    against = {"full_throttle_shield": paired(outcomes.success, reference.success, outcomes.lengths,
                                              reference.lengths, REFERENCE),
               "solver": None if solver is None else
               paired(outcomes.success, solver.solved, outcomes.lengths, solver.steps,
                      f"the solver within {solver.timeout:g} CPU seconds") | {"cpu_budget": solver.timeout}}
    return asdict(summarize(outcomes)) | {"paired": against}


def _text(report: dict) -> str:
    first = f"initial states reset(seed={report['first_reset_seed']} + i)"
    lines = [f"{report['run']}: {report['algo'] or 'policy'} seed {report['seed']}, {first}" if report["run"]
             else f"baselines, {first}"]
    controllers = ([("policy", report["policy"])] if report["policy"] else []) + list(report["baselines"].items())
    for name, s in controllers:
        lines += _controller(name, s)
    s = report["solver"]
    if s is None:
        lines.append(f"  solver  {SOLVER_NOT_RUN}")
    else:
        solved = (f", solved episodes: mean return {s['mean_return_solved']:.1f}, mean length "
                  f"{s['mean_length_solved']:.1f}" if s["mean_return_solved"] is not None else "")
        budgets = ", ".join(f"{b['cpu_seconds']:g} s {100 * b['success_rate']:.1f}%" for b in s["success_at_budget"])
        lines.append(f"  solver  success {_rate(s)}, statuses {s['statuses']}, median "
                     f"{s['cpu_seconds_median'] or 0:.1f} CPU s per instance (limit {s['timeout_seconds']:g} CPU s)"
                     f"{solved}; within {budgets}")
    return "\n".join(lines)


def _controller(name: str, s: dict) -> list[str]:
    shielded = (f", shield replaced {100 * s['override_rate']:.1f}% of decisions ({s['overrides_per_episode']:.1f} "
                f"per episode)" if s["shield"] else "")
    shielded += (f", collisions from recoverable initial states {s['collisions_from_recoverable']} "
                 f"({100 * s['collision_from_recoverable_rate']:.1f}% of them)")
    lines = [f"  {name}{' + shield' if s['shield'] else ''}  success {_rate(s)} over {s['episodes']} episodes, "
             f"collisions {100 * s['collision_rate']:.1f}%, stalls {100 * s['stall_rate']:.1f}%, mean return "
             f"{s['mean_return']:.1f}, mean length {s['mean_length']:.1f}; {100 * s['recoverable_rate']:.1f}% "
             f"of the initial states recoverable, {100 * s['live_rate']:.1f}% live{shielded}"]
    for c in s["paired"].values():
        if c is not None:
            steps = (f"; on the {c['both']} where both succeed: mean steps {c['mean_steps_both']:.1f} against "
                     f"{c['other_mean_steps_both']:.1f}" if c["both"] else "")
            lines.append(f"    against {c['against']}: both {c['both']}, only this {c['only_this']}, only it "
                         f"{c['only_other']}, neither {c['neither']}, exact McNemar p = {c['mcnemar_p']:.3g}{steps}")
    return lines


def _rate(s: dict) -> str:
    return (f"{100 * s['success_rate']:.1f}% (95% CI {100 * s['success_low']:.1f}-{100 * s['success_high']:.1f})")
