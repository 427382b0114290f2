"""Which initial-state distribution makes coordination pay (issue 24, point 3): per distribution of
:mod:`learn.mdp.distributions`, full throttle behind the shield and the solver at a CPU budget on the
same states.

    python bench/coordination_distributions.py [--names paper four-way-dense ...] [--episodes 80]
        [--solver-episodes 60] [--solver-timeout 5] [--workers 2] [--seed 900000]

Full throttle: ``learn.algo.evaluate.run_episodes`` on ``reset(seed=SEED + i)``, i < ``--episodes``,
behind the shield. Solver: ``learn.data.dataset.solve_state_task`` on the first ``--solver-episodes`` of
the same states, ``--solver-timeout`` CPU seconds each. Prints one JSON line per distribution.
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from learn.algo.evaluate import run_episodes, summarize, wilson_interval
from learn.algo.rules import rule_policy
from learn.data.dataset import solve_state_task
from learn.data.solver import MARGIN
from learn.data.workers import run_local
from learn.mdp.distributions import DISTRIBUTIONS
from learn.mdp.initial import sample_initial_state
from learn.mdp.layout import distribution_layout


def measure(name: str, episodes: int, solver_episodes: int, timeout: float, workers: int, seed: int) -> dict:
    layout = distribution_layout(name)
    throttle = summarize(run_episodes(rule_policy("full-throttle", layout.n_cars, seed), seed, episodes, layout,
                                      shield=True))
    row = {"distribution": name, "episodes": episodes, "full_throttle_shield": throttle.success_rate,
           "ft_low": throttle.success_low, "ft_high": throttle.success_high, "ft_stalled": throttle.stall_rate,
           "ft_collision": throttle.collision_rate,
           "ft_mean_steps": throttle.mean_length}
    if solver_episodes:
        states = [sample_initial_state(layout, np.random.default_rng(seed + i)) for i in range(solver_episodes)]
        tasks = [(i, seed + i, {"present": s.present.tolist(), "position": s.position.tolist(),
                                "speed": s.speed.tolist()}, timeout, str(MARGIN), name)
                 for i, s in enumerate(states)]
        steps = [r["record"]["steps"] for r in run_local(tasks, workers, timeout, solve_state_task)]
        solved = sum(s is not None for s in steps)
        low, high = wilson_interval(solved, solver_episodes)
        row |= {"solver_episodes": solver_episodes, "solver_timeout": timeout, "solver": solved / solver_episodes,
                "solver_low": low, "solver_high": high,
                "solver_median_steps": float(np.median([s for s in steps if s is not None])) if solved else None}
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--names", nargs="+", default=list(DISTRIBUTIONS))
    parser.add_argument("--episodes", type=int, default=80)
    parser.add_argument("--solver-episodes", type=int, default=60)
    parser.add_argument("--solver-timeout", type=float, default=5.0)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seed", type=int, default=900_000)
    args = parser.parse_args()
    for name in args.names:
        print(json.dumps(measure(name, args.episodes, args.solver_episodes, args.solver_timeout, args.workers,
                                 args.seed)), flush=True)


if __name__ == "__main__":
    main()
