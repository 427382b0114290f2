"""Kinematic bounds of the refinement (paper, section 5): how far a car can get, the fewest steps
to its goal (the horizon search's lower bound), and by which step approximate timing forces it
past a position: together, the steps at which a constraint can bind."""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from math import floor

from traffic.params import Params
from traffic.refine.tasks import CarTask


def fastest(start: Fraction, speed: Fraction, params: Params, steps: int) -> tuple[Fraction, ...]:
    """Positions ``p[0..steps]`` when accelerating as hard as allowed: an upper bound of any trajectory."""
    out = [start]
    for _ in range(steps):
        out.append(out[-1] + params.time_step * speed)
        speed = min(params.max_speed, speed + params.max_acceleration * params.time_step)
    return tuple(out)


def min_steps(task: CarTask, params: Params) -> int:
    """The fewest steps that bring the car from its start to its goal, alone on the road (counted up to
    one past the episode limit: beyond it no horizon is tried, and a long road would take ages)."""
    steps, position, speed = 0, task.start, task.speed
    while position < task.goal and steps <= params.episode_steps:
        position += params.time_step * speed
        speed = min(params.max_speed, speed + params.max_acceleration * params.time_step)
        steps += 1
    return steps


def lower_bound(tasks: tuple[CarTask, ...], params: Params) -> int:
    return max(min_steps(t, params) for t in tasks)


def deadlines(task: CarTask, params: Params, tolerance: Fraction | None,
              horizon: int) -> tuple[tuple[Fraction, int], ...]:
    """(position, step by which the car is at or past it): approximate timing, and the goal at the horizon."""
    timed = () if tolerance is None else tuple(
        (pos, floor((t + tolerance) / params.time_step)) for pos, t in task.events
    )
    return tuple((pos, k) for pos, k in timed if k < horizon) + ((task.goal, horizon),)


@dataclass(frozen=True)
class Reach:
    """When a car can be where: the earliest step it can reach a position, the step it must pass it."""

    fastest: tuple[Fraction, ...]
    deadlines: tuple[tuple[Fraction, int], ...]

    def earliest(self, position: Fraction) -> int:
        return next((k for k, p in enumerate(self.fastest) if p >= position), len(self.fastest))

    def latest(self, position: Fraction) -> int:
        """The step by which the car is at or past ``position`` (it can be before it only earlier)."""
        return min(k for pos, k in self.deadlines if pos >= position)

