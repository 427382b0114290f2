"""z3 checks of the refinement within a deadline, each recorded as an :class:`Attempt` (paper,
section 5): the goal at a horizon under an assumption literal, so that one solver keeps what it
learnt from one horizon to the next."""

from __future__ import annotations

import time
from dataclasses import dataclass
from fractions import Fraction

import z3

from traffic.refine.deadline import Deadline, bounded
from traffic.refine.encoding import Encoding


@dataclass(frozen=True)
class Attempt:
    tolerance: Fraction | None
    horizon: int
    result: str
    """``sat``, ``unsat`` or ``unknown`` (z3 gave up: time limit)."""
    seconds: float
    """Wall-clock seconds of the check."""
    speed_up: Fraction | None = None
    """The plan's timeline sped up by this (:func:`traffic.refine.horizon.refine_anytime`); None: the
    plain problem, whose events are bounded by the plan's times only from above."""


def check_horizon(solver: z3.Solver, enc: Encoding, horizon: int, deadline: Deadline | None) -> Attempt:
    """Is there a solution with every car at its goal by step ``horizon``? (an assumption literal,
    so that the solver keeps what it learnt between horizons)"""
    solver.from_string(f"(declare-fun goal.{horizon} () Bool) (assert (=> goal.{horizon} {enc.at_goal(horizon)}))")
    return timed_check(solver, enc, horizon, deadline, z3.Bool(f"goal.{horizon}"))


def timed_check(solver: z3.Solver, enc: Encoding, horizon: int, deadline: Deadline | None, *assumptions) -> Attempt:
    """``solver.check(*assumptions)`` within ``deadline`` (``unknown`` at once when it has passed)."""
    if deadline is not None and deadline.left() <= 0:
        return Attempt(enc.tolerance, horizon, "unknown", 0.0)
    began = time.perf_counter()
    with bounded(solver, deadline):
        verdict = solver.check(*assumptions)
    return Attempt(enc.tolerance, horizon, str(verdict), time.perf_counter() - began)
