"""The solver as the baseline of ``learn eval --solver`` (section 6): the SWA-SMT solver on the
initial states the policy is evaluated on, with the same Wilson interval of its success rate.

Each instance is ``learn.data.dataset.solve_task`` (plan, refinement, validation, replay in the env)
in a fresh worker process (``learn.data.workers``), killed on overrun; the interval is
``learn.algo.evaluate``'s. This module ties the two, which is why it sits above both.
"""

from __future__ import annotations

import numpy as np

from learn.algo.evaluate import wilson_interval
from learn.data.dataset import solve_task
from learn.data.solver import MARGIN
from learn.data.workers import run_local
from swa.console import Progress


def solver_report(first_seed: int, episodes: int, timeout: float, workers: int, scenario: str | None,
                  progress: bool = True) -> dict:
    """The SWA-SMT solver on the initial states ``reset(seed=first_seed + i)``, i < episodes."""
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
