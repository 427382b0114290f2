"""A complete feasibility check of one initial state, without a plan (z3 over the MDP's dynamics).

The layered solver (sections 4 and 5) fixes the crossing order by the time-optimal high-level plan
and refines only that order, so an "infeasible" or "timeout" of it does not prove that no solution
exists. This module asks the question directly, in exact arithmetic, with the crossing order free,
from both sides of the rules "at every instant" (docs/traffic.md, "Semantics"):

* a *relaxation* on the env's own discrete model (appendix D, docs/env.md): a real speed
  ``v[c][k]`` per car and step, ``p[c][k + 1] = p[c][k] + dt * v[c][k]``, the speed and
  acceleration bounds, the three rules of section 2 on the env's pieces (its pair table
  ``Layout.pair_kind``) at the steps 1..N only, between every two cars still on the road, and every
  car at its goal at step N (the episode limit). It shares no code with ``traffic.refine``. Every
  episode that is safe at every instant is safe at the steps, so ``unsat`` proves that no
  successful episode exists;
* the refinement's *sufficient* conditions for safety at every instant (``traffic.refine``'s
  ``free_order_trajectory``: a Boolean per pair of cars and shared section or node chooses who goes
  first, no approximate timing). ``sat`` gives an episode, which is checked with the exact
  validator (``traffic.validate``) before it is believed: a successful episode exists.

Neither answer within the time limit: ``unknown``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from fractions import Fraction
from itertools import combinations

import z3

from learn.mdp.initial import InitialState
from learn.mdp.layout import LINEAR, NONE, OPPOSITE, SAME_DIRECTION, Layout, resolve_layout
from traffic.refine import free_order_trajectory
from traffic.validate import validate


@dataclass(frozen=True)
class Verdict:
    result: str
    """``sat`` (a successful episode exists), ``unsat`` (none) or ``unknown``."""
    seconds: float


def _q(x: float) -> Fraction:
    """The exact decimal of a layout number (lengths are decimals with at most 4 places)."""
    return Fraction(f"{x:.6f}")


def _num(x: Fraction) -> str:
    if x < 0:
        return f"(- {_num(-x)})"
    return f"{x.numerator}.0" if x.denominator == 1 else f"(/ {x.numerator}.0 {x.denominator}.0)"


def encode(layout: Layout, state: InitialState, horizon: int | None = None) -> str:
    """The SMT-LIB script (declarations and assertions) of the feasibility question: every car at
    its goal by step ``horizon`` (the episode limit when None)."""
    dt, top = _q(layout.time_step), _q(layout.max_speed)
    up, down = _q(layout.speed_step_up), _q(layout.speed_step_down)
    horizon, e = horizon or layout.episode_steps, _q(layout.security_distance)
    cars = [c for c in range(layout.n_cars) if state.present[c]]
    lines: list[str] = []
    pos: dict[int, list[str]] = {}
    legs: dict[int, list[tuple[Fraction, Fraction]]] = {}
    earliest: dict[int, list[int]] = {}
    for c in cars:
        start, speed = _q(state.position[c]), _q(state.speed[c])
        p, v = [_num(start)], [_num(speed)]
        for k in range(1, horizon + 1):
            p.append(f"p{c}_{k}")
            v.append(f"v{c}_{k}")
            lines += [f"(declare-fun {p[k]} () Real)", f"(declare-fun {v[k]} () Real)",
                      f"(assert (= {p[k]} (+ {p[k - 1]} (* {_num(dt)} {v[k - 1]}))))",
                      f"(assert (<= 0.0 {v[k]} {_num(top)}))", f"(assert (<= (- {v[k]} {v[k - 1]}) {_num(up)}))",
                      f"(assert (<= (- {v[k - 1]} {v[k]}) {_num(down)}))"]
        goal = _q(layout.goal[c])
        lines.append(f"(assert (>= {p[horizon]} {_num(goal)}))")
        pos[c] = p
        offsets = [_q(o) for o in layout.leg_offset[c] if o != float("inf")]
        legs[c] = list(zip(offsets, [*offsets[1:], goal], strict=True))
        fastest, s = [start], speed  # accelerating as hard as allowed: the earliest arrivals
        for _ in range(horizon):
            fastest.append(fastest[-1] + dt * s)
            s = min(top, s + up)
        earliest[c] = [next((k for k, f in enumerate(fastest) if f > lo), horizon + 1) for lo, _ in legs[c]]
    for i, j in combinations(cars, 2):
        for a, (alo, ahi) in enumerate(legs[i]):
            for b, (blo, bhi) in enumerate(legs[j]):
                kind = int(layout.pair_kind[i, j, a, b])
                if kind == NONE or ahi <= _q(state.position[i]) or bhi <= _q(state.position[j]):
                    continue
                for k in range(max(1, earliest[i][a], earliest[j][b]), horizon + 1):
                    pi, pj = pos[i][k], pos[j][k]
                    both = (f"(and (<= {_num(alo)} {pi}) (< {pi} {_num(ahi)})"
                            f" (<= {_num(blo)} {pj}) (< {pj} {_num(bhi)}))")
                    ri, rj = f"(- {pi} {_num(alo)})", f"(- {pj} {_num(blo)})"
                    if kind == OPPOSITE:
                        lines.append(f"(assert (not {both}))")
                    elif kind == SAME_DIRECTION:
                        lines.append(f"(assert (=> {both} (or (>= (- {ri} {rj}) {_num(e)}) (>= (- {rj} {ri}) "
                                     f"{_num(e)}))))")
                    elif kind == LINEAR:
                        ci, cj = layout.pair_ci[i, j, a, b], layout.pair_cj[i, j, a, b]
                        const = (ahi - alo if ci < 0 else 0) + (bhi - blo if cj < 0 else 0)
                        terms = f"({'-' if ci < 0 else '+'} {ri}) ({'-' if cj < 0 else '+'} {rj})"
                        lines.append(f"(assert (=> {both} (>= (+ {_num(const)} {terms}) {_num(e)})))")
    return "\n".join(lines) + "\n"


def relaxation(state: InitialState, timeout: float, layout: Layout | None = None,
               horizon: int | None = None) -> Verdict:
    """The relaxation alone (the rules at the steps only, crossing order free): ``unsat`` proves
    that no successful episode exists within ``horizon`` steps; ``sat`` says only that the steps
    allow one (a lower bound on the steps of any episode safe at every instant)."""
    layout = resolve_layout(layout)
    began = time.perf_counter()
    solver = z3.Solver()
    solver.set(timeout=max(1, int(timeout * 1000)))
    solver.from_string(encode(layout, InitialState.coerce(layout, state), horizon))
    return Verdict(str(solver.check()), time.perf_counter() - began)


def feasible(state: InitialState, timeout: float, layout: Layout | None = None,
             horizon: int | None = None) -> Verdict:
    """Does a successful episode from ``state`` exist (within ``horizon`` steps, the episode limit
    when None)? The relaxation first (``unsat``: none), then the sufficient conditions (``sat``: one,
    validated exactly); z3 within ``timeout`` seconds in all."""
    layout = resolve_layout(layout)
    state = InitialState.coerce(layout, state)
    horizon = horizon or layout.episode_steps
    began = time.perf_counter()
    if relaxation(state, timeout, layout, horizon).result == "unsat":
        return Verdict("unsat", time.perf_counter() - began)
    scenario = state.to_scenario(layout)
    trajectory = free_order_trajectory(scenario, horizon, timeout - (time.perf_counter() - began))
    if trajectory is None:
        return Verdict("unknown", time.perf_counter() - began)
    problems = validate(scenario, trajectory)
    if problems:
        raise AssertionError(f"free-order refinement broke a rule: {problems[0]}")
    return Verdict("sat", time.perf_counter() - began)
