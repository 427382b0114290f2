"""The solver as the baseline of ``learn eval --solver`` (section 6): the SWA-SMT solver on the
initial states the policy is evaluated on, with the same Wilson interval of its success rate.

Each instance is ``learn.data.dataset.solve_task`` (plan, refinement, validation, replay in the env)
in a fresh worker process (``learn.data.workers``), ended on overrun; the interval is
``learn.algo.evaluate``'s. This module ties the two, which is why it sits above both. The limit is
in CPU seconds of the worker's solving thread, and each instance records the CPU seconds its solve
took, so one run at a budget B gives the success at every smaller budget of :data:`BUDGETS` too
(docs/dataset.md, "Budgets").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from learn.algo.evaluate import wilson_interval
from learn.data.dataset import solve_task
from learn.data.solver import MARGIN
from learn.data.workers import run_local
from swa.console import Progress

BUDGETS = (1.0, 2.0, 5.0, 10.0, 60.0)
"""CPU seconds at which ``learn eval --solver`` reports the solver's success (those below its limit,
and the limit itself)."""


@dataclass(frozen=True)
class SolverOutcomes:
    """Per initial state, in order: the solver's status, CPU seconds (nan for a killed worker),
    wall-clock seconds, and its episode's steps and return (0 when unsolved)."""

    status: tuple[str, ...]
    cpu_seconds: np.ndarray
    seconds: np.ndarray
    steps: np.ndarray
    returns: np.ndarray
    timeout: float
    """The CPU-second limit the instances were solved within."""

    @property
    def solved(self) -> np.ndarray:
        return np.array([s == "solved" for s in self.status], dtype=bool)

    def solved_within(self, budget: float) -> np.ndarray:
        """The states solved within ``budget`` CPU seconds (at most :attr:`timeout`): the solve is
        deterministic and a limit only cuts it, so a state solved in c CPU seconds is solved within
        every budget >= c; at the limit itself, every state the run solved."""
        if budget >= self.timeout:
            return self.solved
        return self.solved & (np.nan_to_num(self.cpu_seconds, nan=np.inf) <= budget)


def solve_states(first_seed: int, episodes: int, timeout: float, workers: int, scenario: str | None,
                 progress: bool = True) -> SolverOutcomes:
    """The SWA-SMT solver on the initial states ``reset(seed=first_seed + i)``, i < episodes, within
    ``timeout`` CPU seconds each."""
    tasks = [(i, first_seed + i, timeout, str(MARGIN), scenario) for i in range(episodes)]
    results = []
    with Progress("learn eval --solver", total=episodes, unit="instances", enabled=progress) as line:
        for result in run_local(tasks, workers, timeout, solve_task):
            results.append(result)
            line.update(len(results), f"{sum(r['arrays'] is not None for r in results)} solved")
    results.sort(key=lambda r: r["record"]["index"])
    records = [r["record"] for r in results]
    return SolverOutcomes(tuple(r["status"] for r in records),
                          np.array([np.nan if r.get("cpu_seconds") is None else r["cpu_seconds"] for r in records]),
                          np.array([r["seconds"] for r in records]),
                          np.array([r["steps"] or 0 for r in records], dtype=np.int64),
                          np.array([0.0 if r["arrays"] is None else float(r["arrays"]["rewards"].sum())
                                    for r in results]), timeout)


def solver_report(outcomes: SolverOutcomes) -> dict:
    """The JSON of ``learn eval --solver`` (docs/learn.md, "learn eval --json")."""
    episodes, solved = len(outcomes.status), outcomes.solved
    low, high = wilson_interval(int(solved.sum()), episodes)
    statuses: dict[str, int] = {}
    for status in outcomes.status:
        statuses[status] = statuses.get(status, 0) + 1
    budgets = [b for b in BUDGETS if b < outcomes.timeout] + [outcomes.timeout]
    at_budget = []
    for budget in budgets:
        wins = int(outcomes.solved_within(budget).sum())
        b_low, b_high = wilson_interval(wins, episodes)
        at_budget.append({"cpu_seconds": budget, "solved": wins, "success_rate": wins / episodes,
                          "success_low": b_low, "success_high": b_high})
    cpu = outcomes.cpu_seconds[~np.isnan(outcomes.cpu_seconds)]
    return {"episodes": episodes, "success_rate": float(solved.mean()), "success_low": low, "success_high": high,
            "statuses": statuses, "budget": "cpu", "timeout_seconds": outcomes.timeout,
            "success_at_budget": at_budget,
            "cpu_seconds_median": float(np.median(cpu)) if len(cpu) else None,
            "seconds_median": float(np.median(outcomes.seconds)),
            "mean_return_solved": float(outcomes.returns[solved].mean()) if solved.any() else None,
            "mean_length_solved": float(outcomes.steps[solved].mean()) if solved.any() else None}
