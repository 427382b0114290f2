"""Objectives over the refinement's solutions at a fixed horizon (paper, section 5): which of the
models becomes the answer (:data:`OBJECTIVES`; docs/dataset.md, "Greedy episodes" and "Slack
episodes"). Any model of the constraints is a valid trajectory, but z3 returns an arbitrary one,
so two similar problems get unrelated answers; the objectives pick a model by what it does.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

import z3

from traffic.refine.checks import Attempt, timed_check
from traffic.refine.deadline import Deadline, bounded
from traffic.refine.encoding import Encoding
from traffic.refine.terms import SLACK

OBJECTIVES = ("first", "greedy", "slack")
"""``first``: z3's first model; ``greedy``: the one with the largest sum of all positions at all
steps, every car as far and as early as the rules allow (:func:`greedy`); ``slack``: the one with
the largest slack, every gap from step 2 on as far above the encoding's distance as the horizon
allows (:func:`widest`, a slack encoding)."""


def chosen(objective: str, solver: z3.Solver, enc: Encoding, horizon: int, model: z3.ModelRef,
           deadline: Deadline) -> z3.ModelRef:
    """The model of ``objective`` (one of :data:`OBJECTIVES`) at ``horizon``, given ``model``, one of
    ``solver``'s there: itself (``first``), or the best found by ``deadline``,
    never worse than it."""
    if objective == "greedy":
        return greedy(solver, enc, horizon, deadline) or model
    if objective == "slack":
        return widest(solver, enc, horizon, model, deadline).model
    return model


def goal_at(enc: Encoding, horizon: int) -> z3.BoolRef:
    """Every car at its goal at step ``horizon``, as a z3 formula over the encoding's positions."""
    return z3.parse_smt2_string(f"(assert {enc.at_goal(horizon)})", decls=_reals(enc))[0]


def greedy(solver: z3.Solver, enc: Encoding, horizon: int, deadline: Deadline) -> z3.ModelRef | None:
    """A model of ``solver``'s assertions with every car at its goal at ``horizon`` maximising the
    sum of all positions (z3's Optimize, within ``deadline``), or None."""
    assertions = solver.assertions()
    if deadline.left() <= 0:
        return None
    optimize = z3.Optimize()
    optimize.add(assertions)
    optimize.add(goal_at(enc, horizon))
    optimize.maximize(z3.Sum([z3.Real(t) for terms in enc.positions.values() for t in terms[1:horizon + 1]
                              if t[0].isalpha()]))
    with bounded(optimize, deadline):
        found = optimize.check() == z3.sat
    return optimize.model() if found else None


def _reals(enc: Encoding) -> dict[str, z3.ArithRef]:
    return {t: z3.Real(t) for terms in enc.positions.values() for t in terms[1:]}

RESOLUTION = Fraction(1, 64)
"""The bisection of :func:`widest` stops when the largest slack is known to within this."""


@dataclass(frozen=True)
class Widest:
    """The result of :func:`widest`."""

    model: z3.ModelRef
    slack: Fraction
    """The model's value of :data:`SLACK`: every safety distance from step 2 on is at least gap + this."""
    bound: Fraction | None
    """The smallest slack proven unsatisfiable at the horizon (no model reaches it): at most
    ``slack + resolution`` when the bisection finished; None when no check was unsat (``slack`` is
    the encoding's largest, or the deadline cut the search)."""
    attempts: tuple[Attempt, ...]


def widest(solver: z3.Solver, enc: Encoding, horizon: int, model: z3.ModelRef, deadline: Deadline | None,
           resolution: Fraction = RESOLUTION) -> Widest:
    """The model with the largest slack at ``horizon`` (section 5's problem with more room: the
    largest smallest gap beyond ``gap`` from step 2 on), by bisection on :data:`SLACK` with plain
    checks under assumption literals (``slack >= s``, every car at its goal at ``horizon``), so that
    z3 keeps what it learnt.

    ``solver`` holds ``enc`` (a slack encoding, :func:`traffic.refine.encoding.encode` with ``slack``) and any extra
    constraints of the caller; ``model`` is one of its models at ``horizon`` (e.g. z3's first):
    the search starts from its slack and never returns less. The largest slack, ``enc.slack``, is
    tried first (the optimum of most instances at the dataset's scale, docs/dataset.md, "Slack
    episodes"); then each sat answer raises the lower end to the new model's slack (at least the
    middle), each unsat lowers the upper end, until they are ``resolution`` apart. ``deadline``
    cuts the search: the best model so far is returned."""
    if enc.slack is None:
        raise ValueError("widest needs a slack encoding (encode(..., slack=...))")
    goal = z3.And([z3.Real(enc.positions[c][horizon]) >= z3.RealVal(g) for c, g in enc.goals.items()])
    attempts: list[Attempt] = []
    low, high, bound = _slack_of(model), enc.slack, None
    while low < high and (not attempts or high - low > resolution):
        middle = high if not attempts else (low + high) / 2  # the largest first: often reached
        attempts.append(timed_check(solver, enc, horizon, deadline, goal, z3.Real(SLACK) >= z3.RealVal(middle)))
        if attempts[-1].result == "sat":
            model = solver.model()
            low = _slack_of(model)  # >= middle
        elif attempts[-1].result == "unsat":
            high = bound = middle
        else:
            break
    return Widest(model, low, bound, tuple(attempts))


def _slack_of(model: z3.ModelRef) -> Fraction:
    return model.eval(z3.Real(SLACK), model_completion=True).as_fraction()
