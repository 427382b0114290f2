"""The refinement with the crossing order left free (section 5's sufficient conditions for safety
at every instant, no plan): a Boolean per pair of cars and shared section or node chooses who goes
first, and there is no approximate timing. A model is an episode of every car reaching its goal by
the horizon; it is not validated here (the caller checks it with :mod:`traffic.validate`)."""

from __future__ import annotations

import z3

from traffic.refine.deadline import Deadline, bounded
from traffic.refine.encoding import encode, trajectory_of
from traffic.refine.tasks import car_tasks
from traffic.scenario import Scenario
from traffic.trajectory import Trajectory


def free_order_trajectory(scenario: Scenario, horizon: int, timeout: float | None,
                          cpu_time: bool = False) -> Trajectory | None:
    """A trajectory with every car at its goal by step ``horizon`` and the crossing order free,
    found by z3 within ``timeout`` seconds (wall-clock, or CPU seconds of the calling thread with
    ``cpu_time``: :mod:`traffic.refine.deadline`; None: no limit); None when z3 finds none in time
    (``unsat`` or ``unknown``)."""
    if timeout is not None and timeout <= 0:
        return None
    deadline = Deadline.after(timeout, cpu_time)
    enc = encode(car_tasks(scenario, None), scenario.params, horizon, None, free_order=True)
    solver = z3.Solver()
    solver.from_string(enc.script() + f"(assert {enc.at_goal(horizon)})\n")
    with bounded(solver, deadline):
        result = solver.check() if deadline is None or deadline.left() > 0 else z3.unknown
    if result != z3.sat:
        return None
    return trajectory_of(enc, solver.model(), scenario.params.time_step)
