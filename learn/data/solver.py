"""One initial state of the MDP solved by the layered solver and turned into an episode (section 6).

``solve_state`` builds the traffic scenario of the state (``InitialState.to_scenario``), runs
``traffic.solve.plan_and_refine`` (time-optimal plan, its check, z3 refinement; sections 4 and 5),
solves the refinement again for float safety (below), validates that trajectory with the
independent validator (once: the one that becomes the episode) and turns its speeds into an MDP
episode with ``learn.mdp.episode.episode_from_speeds`` (appendix D: the actions are the speed
differences).

Float safety (docs/dataset.md, "Float rounding"). The refinement is exact (rationals); the env
computes in float64 with float32 actions, so its positions drift from the exact ones by at most
3 * 2^-24 * 1.5 * T(T-1)/2 < 1e-3 over T <= 85 steps. Two things could then break a valid plan:
a gap of exactly e becoming e - 1e-9 (a collision), and a car exactly on a piece boundary or at
its goal landing on the other side (another rule applies, or the car finishes a step late). So

1. the refinement runs with ``MARGIN`` added to the security distance (``margin`` of
   ``traffic.solve.plan_and_refine``), and
2. its problem is solved again at the same timing tolerance (``traffic.refine.refine_with_clearance``)
   with every position after step 1 (fixed by the initial state) kept ``MARGIN`` away from every
   piece boundary of the car's route and from its goal (the "robust" solve), at the refinement's
   horizon (the fewest steps), else at most ``ROBUST_EXTRA_STEPS`` steps later,

so the env's float trajectory stays on the same pieces, finishes at the same steps and keeps
every gap above e; the episode is still checked to succeed in exactly the refined number of steps.

Episodes (docs/dataset.md, "Greedy episodes", "Slack episodes" and "Safety margin"): the robust
solve returns the model of one of ``traffic.refine.OBJECTIVES``: z3's first model (``first``: the
paper's solver solutions), the model that drives every car as far and as early as the rules allow
(``greedy``: z3's Optimize, 2-18 s more per instance at the default 85-step scale, measured), or
the model with the largest smallest gap at the same horizon (``slack``: ``traffic.refine.widest``
on the refinement's own encoding with its slack option, section 5); a caller may add more than
``MARGIN`` to the security distance (``margin``). The SMT problem is ``traffic.refine``'s alone:
this module gives it values (margins, boundaries, the objective).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from learn.mdp.episode import Episode, episode_from_speeds
from learn.mdp.initial import InitialState
from learn.mdp.layout import Layout, resolve_layout
from traffic.refine import OBJECTIVES, refine_with_clearance
from traffic.scenario import Scenario
from traffic.solve import plan_and_refine
from traffic.trajectory import Trajectory
from traffic.validate import validate

MARGIN = Fraction(1, 100)
"""Added to the security distance, and kept between every position and every piece boundary."""

ROBUST_EXTRA_STEPS = 2
"""Horizons tried beyond the refinement's when no robust solution exists at its own."""

EPISODES = OBJECTIVES
"""Which model of the robust solve becomes the episode (:func:`robust_resolve`): one of the
objectives of ``traffic.refine``."""

STATUSES = ("solved", "infeasible", "timeout", "fragile", "invalid")
"""``infeasible``: no plan, or no refinement of the optimal plan (traffic.solve); ``timeout``;
``fragile``: a refinement exists but none keeps the margin to piece boundaries, or its replay in
the env fails (float rounding at step 1, which the initial state fixes); ``invalid``: the
validator rejected a trajectory: a bug, never expected."""


@dataclass(frozen=True)
class Outcome:
    status: str
    seconds: float
    """Wall-clock seconds of the whole solve (a measurement: depends on the machine's load)."""
    episode: Episode | None
    detail: str = ""
    cpu_seconds: float | None = None
    """CPU seconds of the solving thread that the budget counted (plan search, refinement, robust
    solve): the same solve within any budget of at least this many CPU seconds gives the same
    outcome (docs/dataset.md, "Budgets"); the validation and the env replay after it are not counted."""


def solve_state(state: InitialState, timeout: float, layout: Layout | None = None,
                margin: Fraction = MARGIN, episodes: str = "first") -> Outcome:
    """Solve one initial state within ``timeout`` CPU seconds of the calling thread (cooperative
    limits of the plan search and z3: ``traffic.refine.deadline``; a budget that does not depend on
    the machine's load).

    ``margin`` (at least ``MARGIN``) is added to the security distance; a larger one gives
    episodes with room for a policy's small errors (docs/dataset.md, "Safety margin"). Positions
    are kept ``MARGIN`` away from piece boundaries whatever ``margin`` is. The episode is that of
    :func:`robust_resolve` (``episodes``: one of :data:`EPISODES`)."""
    if margin < MARGIN:
        raise ValueError(f"margin {margin} is below the float-safety margin {MARGIN}")
    layout = resolve_layout(layout)
    began, cpu_began = time.perf_counter(), time.thread_time()
    scenario = state.to_scenario(layout)
    solution = plan_and_refine(scenario, timeout=timeout, margin=margin, cpu_time=True, queues="counting")
    if solution.status != "refined":
        return Outcome(solution.status, time.perf_counter() - began, None, _phase(solution),
                       time.thread_time() - cpu_began)
    left = max(0.001, timeout - (time.thread_time() - cpu_began))
    trajectory, verdict = robust_resolve(scenario, solution, layout, margin, left, episodes)
    cpu_seconds = time.thread_time() - cpu_began
    if trajectory is None:
        return Outcome("timeout" if verdict == "unknown" else "fragile", time.perf_counter() - began, None,
                       cpu_seconds=cpu_seconds)
    violations = validate(scenario, trajectory)
    if violations:
        return Outcome("invalid", time.perf_counter() - began, None, str(violations[0]), cpu_seconds)
    episode = episode_from_speeds(state, speed_matrix(layout, trajectory), layout)
    if not episode.success or len(episode) != trajectory.steps:
        return Outcome("fragile", time.perf_counter() - began, None,
                       f"env replay: success={episode.success}, {len(episode)} steps, refined {trajectory.steps}",
                       cpu_seconds)
    return Outcome("solved", time.perf_counter() - began, episode, cpu_seconds=cpu_seconds)


def _phase(solution) -> str:
    """Which layer stopped: the plan search (section 4) or the refinement (section 5)."""
    if solution.problems:
        return "; ".join(solution.problems)
    if solution.refinement is None:
        return f"plan: {solution.plan.status} after {solution.plan.stats.states_explored} states"
    return f"refinement: {solution.refinement.status} after {len(solution.refinement.attempts)} z3 checks"


def speed_matrix(layout: Layout, trajectory: Trajectory) -> np.ndarray:
    """(steps + 1, n_cars) float64 speeds in the layout's car order; absent cars 0."""
    out = np.zeros((trajectory.steps + 1, layout.n_cars))
    for car, speeds in trajectory.speeds.items():
        out[:, layout.car_ids.index(car)] = [float(v) for v in speeds]
    return out


def boundaries(layout: Layout, scenario: Scenario) -> dict[str, tuple[Fraction, ...]]:
    """Per car of ``scenario``: exact path positions after its start where the env's rules change
    (the starts of the env's pieces on its route, and its goal)."""
    base = {c.id: c for c in layout.scenario.cars}
    out = {}
    for car in scenario.cars:
        cuts = {base[car.id].start + leg.offset for leg in layout.network.routes[car.id]} | {car.goal}
        out[car.id] = tuple(sorted(b for b in cuts if b > car.start))
    return out


def robust_resolve(scenario: Scenario, solution, layout: Layout, margin: Fraction,
                   timeout: float, episodes: str = "first") -> tuple[Trajectory | None, str]:
    """The refinement's problem (security distance plus ``margin``) at its solution's tolerance,
    plus: every position after step 1 at least ``MARGIN`` away from the boundaries of
    :func:`boundaries`; at the solution's horizon, else up to ``ROBUST_EXTRA_STEPS`` steps later
    (within the episode limit): ``traffic.refine.refine_with_clearance``.

    ``episodes`` (one of :data:`EPISODES`): ``first``, z3's first model; ``greedy``, of the
    solutions at that horizon the one with the largest sum of all positions at all steps (z3's
    Optimize; the first solution found if it runs out of time), which a state-feedback policy can
    imitate (docs/dataset.md, "Greedy episodes"); ``slack``, the encoding with a slack variable (up
    to the security distance) and, of the solutions at that horizon, the one with the largest
    slack, i.e. every gap from step 2 on as far above the security distance plus ``margin`` as the
    horizon allows (the best found when the time runs out; docs/dataset.md, "Slack episodes").
    ``timeout``: CPU seconds of the calling thread."""
    return refine_with_clearance(scenario, solution.plan, solution.refinement, margin=margin,
                                 boundaries=boundaries(layout, scenario), clearance=MARGIN,
                                 extra_steps=ROBUST_EXTRA_STEPS, objective=episodes, timeout=timeout, cpu_time=True)
