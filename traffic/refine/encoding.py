"""The refinement's SMT problem (paper, section 5) for one horizon and tolerance, as SMT-LIB 2 text.

Time is cut into steps of ``time_step`` (dt) time units. Per car and step ``k`` a real speed
``v[k]`` (held from step k to k + 1) and a position ``p[k]`` (distance from the first node of the
car's path), defined by ``p[k + 1] = p[k] + dt * v[k]``: exactly the MDP step of appendix D.
``p[0]`` is the car's start, ``v[0]`` its initial speed (0 when none is given). Constraints:

* speed and acceleration: ``0 <= v[k] <= max_speed``, ``v[k] - dec*dt <= v[k+1] <= v[k] + acc*dt``;
* goal: every car at or past its goal at the horizon; a car that reaches its goal leaves the road
  (as in the MDP) and no longer constrains anybody;
* approximate timing: a plan event (entering a piece at time t, reaching the goal) happens at the
  latest at step ``floor((t + tolerance) / dt)``;
* the three rules of section 2 on the scenario's sections at every instant (docs/traffic.md,
  "Semantics"): :mod:`traffic.refine.rules`.

A slack encoding (``encode(..., slack=S)``) asks ``gap + slack`` from step 2 on
(:func:`traffic.refine.objectives.widest` finds its model with the largest slack). Details and
deviations: docs/traffic.md, "Refinement".
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from itertools import combinations
from math import ceil

import z3

from traffic.params import Params
from traffic.refine.bounds import Reach, deadlines, fastest
from traffic.refine.rules import conflicts
from traffic.refine.tasks import CarTask
from traffic.refine.terms import SLACK, Gap, num
from traffic.trajectory import Trajectory


@dataclass(frozen=True)
class Encoding:
    """The SMT problem for one horizon and tolerance: every car at its goal by step ``horizon``.

    ``positions[c][k]`` and ``speeds[c][k]`` are SMT-LIB terms: numerals at step 0, the declared
    real variables ``p.<car>.<k>`` and ``v.<car>.<k>`` after.
    """

    horizon: int
    tolerance: Fraction | None
    positions: dict[str, tuple[str, ...]]
    speeds: dict[str, tuple[str, ...]]
    assertions: tuple[str, ...]
    goals: dict[str, Fraction]
    initial: dict[str, tuple[Fraction, Fraction]]
    """Car -> (start, initial speed): the values of the step-0 numerals."""
    choices: tuple[str, ...] = ()
    """Boolean variables of a free-order encoding: one per pair of cars and shared section or node,
    true when the first car of the pair goes first."""
    slack: Fraction | None = None
    """The largest value of the real variable ``slack`` of a slack encoding (:func:`encode`); None:
    no such variable."""

    def at_goal(self, steps: int) -> str:
        """Every car at or past its goal at step ``steps`` (<= horizon)."""
        return "(and " + " ".join(f"(>= {self.positions[c][steps]} {num(g)})" for c, g in self.goals.items()) + ")"

    def script(self) -> str:
        """Declarations and assertions (no ``check-sat``)."""
        names = [t for terms in (*self.positions.values(), *self.speeds.values()) for t in terms[1:]]
        names += [SLACK] if self.slack is not None else []
        lines = [f"(declare-fun {n} () Real)" for n in names] + [f"(declare-fun {b} () Bool)" for b in self.choices]
        lines += [f"(assert {a})" for a in self.assertions]
        return "\n".join(lines) + "\n"


def encode(tasks: tuple[CarTask, ...], params: Params, horizon: int, tolerance: Fraction | None,
           margin: Fraction = Fraction(0), free_order: bool = False, slack: Fraction | None = None,
           early: Fraction | None = None) -> Encoding:
    """Section 5's constraints for ``horizon`` steps (see the module docstring). With
    ``free_order`` the plan's order is not imposed: for every pair of cars and every section or node
    they share, a Boolean chooses who goes first and guards that order's constraints (the
    tolerance must then be None: approximate timing needs a plan).

    ``slack`` (a slack encoding): a real variable :data:`SLACK` in ``[0, slack]`` is declared and
    every safety distance of rules 1 and 2 from step 2 on is ``gap + slack`` (:class:`Gap`; rule 3
    keeps no distance); a model's ``slack`` is then a lower bound on its smallest gap beyond ``gap``
    from step 2 on, and :func:`traffic.refine.objectives.widest` maximises it. With ``slack = 0``
    in a model the constraints are those of the plain encoding; without the option the text is
    exactly the plain one.

    ``early`` (approximate timing on both sides): no car gets past the position of a plan event
    more than ``early`` before the event's plan time (at a step ``k`` with ``k * dt < t - early``
    it is at most there: an upper envelope of its positions, which also narrows the steps where
    the rules can bind). Only a restriction: every solution is one of the problem without it."""
    assert not (free_order and tolerance is not None), "approximate timing needs the plan"
    assert slack is None or slack >= 0, "the largest slack is not negative"
    dt = params.time_step
    up, down, top, step = (num(params.max_acceleration * dt), num(params.max_deceleration * dt),
                           num(params.max_speed), num(dt))
    out: list[str] = []
    positions: dict[str, tuple[str, ...]] = {}
    speeds: dict[str, tuple[str, ...]] = {}
    reach: dict[str, Reach] = {}
    for t in tasks:
        v = [num(t.speed), *(f"v.{t.id}.{k}" for k in range(1, horizon + 1))]
        p = [num(t.start), *(f"p.{t.id}.{k}" for k in range(1, horizon + 1))]
        for k in range(1, horizon + 1):
            out += [f"(<= 0.0 {v[k]} {top})", f"(<= (- {v[k]} {v[k - 1]}) {up})", f"(<= (- {v[k - 1]} {v[k]}) {down})",
                    f"(= {p[k]} (+ {p[k - 1]} (* {step} {v[k - 1]})))"]
        kinematic = fastest(t.start, t.speed, params, horizon)
        envelope = kinematic if early is None else not_early(t, kinematic, early, dt)
        reach[t.id] = Reach(envelope, deadlines(t, params, tolerance, horizon))
        out += [f"(>= {p[k]} {num(pos)})" for pos, k in reach[t.id].deadlines]
        out += [f"(<= {p[k]} {num(cap)})" for k, cap in enumerate(envelope) if k and cap < kinematic[k]]
        positions[t.id], speeds[t.id] = tuple(p), tuple(v)
    gap = Gap(params.security_distance + margin, slack)
    out += [] if slack is None else [f"(<= 0.0 {SLACK} {num(slack)})"]
    choices: list[str] = []
    for a, b in combinations(tasks, 2):
        for rule, a_first, b_first, planned in conflicts(a, b):
            if not free_order:
                out += rule(*(a_first if planned else b_first), reach, positions, gap)
                continue
            choice = f"first.{len(choices)}"
            choices.append(choice)
            out += [f"(=> {choice} {c})" for c in rule(*a_first, reach, positions, gap)]
            out += [f"(=> (not {choice}) {c})" for c in rule(*b_first, reach, positions, gap)]
    return Encoding(horizon, tolerance, positions, speeds, tuple(out), {t.id: t.goal for t in tasks},
                    {t.id: (t.start, t.speed) for t in tasks}, tuple(choices), slack)


def not_early(t: CarTask, ahead: tuple[Fraction, ...], early: Fraction, dt: Fraction) -> tuple[Fraction, ...]:
    """The positions ``ahead`` (per step) capped so that the car is not past a plan event's position
    at a step more than ``early`` before the event's plan time."""
    out = list(ahead)
    for position, at in t.events:
        for k in range(min(len(out), ceil((at - early) / dt))):  # the steps with k * dt < at - early
            out[k] = min(out[k], position)
    return tuple(out)


def trajectory_of(enc: Encoding, model: z3.ModelRef, time_step: Fraction) -> Trajectory:
    """The model's trajectory, cut at the first step where every car is at its goal."""
    def value(term: str, initial: Fraction) -> Fraction:
        return model.eval(z3.Real(term), model_completion=True).as_fraction() if term[0].isalpha() else initial

    positions = {c: tuple(value(p, enc.initial[c][0]) for p in ps) for c, ps in enc.positions.items()}
    speeds = {c: tuple(value(v, enc.initial[c][1]) for v in vs) for c, vs in enc.speeds.items()}
    steps = max(next(k for k, p in enumerate(positions[c]) if p >= g) for c, g in enc.goals.items())
    return Trajectory(steps, time_step, {c: ps[: steps + 1] for c, ps in positions.items()},
                      {c: vs[: steps + 1] for c, vs in speeds.items()})
