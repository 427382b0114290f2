"""Refinement of the high-level plan into piecewise-constant speeds, with z3 (paper, section 5).

The package owns the refinement's SMT encoding and every objective over its solutions; nothing
outside it builds z3 terms or SMT-LIB text for it. Its parts, each with one job:

* :mod:`~traffic.refine.tasks`: each car's route and plan events in path coordinates;
* :mod:`~traffic.refine.bounds`: kinematic bounds (fastest motion, fewest steps, deadlines);
* :mod:`~traffic.refine.terms`: SMT-LIB numerals and the term builders of the constraints;
* :mod:`~traffic.refine.rules`: the three rules of section 2 as constraints between two cars;
* :mod:`~traffic.refine.encoding`: the problem for one horizon and tolerance, and a model's trajectory;
* :mod:`~traffic.refine.checks`: z3 checks within a deadline, recorded as attempts;
* :mod:`~traffic.refine.horizon`: the search for the fewest steps, relaxing the timing tolerance (and
  the anytime refinement of a plan not proven optimal);
* :mod:`~traffic.refine.objectives`: which model at a horizon: z3's first, greedy, widest (largest slack);
* :mod:`~traffic.refine.clearance`: the problem again with positions kept clear of given boundaries;
* :mod:`~traffic.refine.free_order`: the problem without a plan, the crossing order left free.

Details and deviations: docs/traffic.md, "Refinement".
"""

from traffic.refine.checks import Attempt
from traffic.refine.clearance import refine_with_clearance
from traffic.refine.encoding import Encoding, encode, trajectory_of
from traffic.refine.free_order import free_order_trajectory
from traffic.refine.horizon import Refinement, horizon_cap, refine, refine_anytime, tolerances
from traffic.refine.objectives import OBJECTIVES, Widest, widest
from traffic.refine.tasks import CarTask, car_tasks

__all__ = ["OBJECTIVES", "Attempt", "CarTask", "Encoding", "Refinement", "Widest", "car_tasks", "encode",
           "free_order_trajectory", "horizon_cap", "refine", "refine_anytime", "refine_with_clearance", "tolerances",
           "trajectory_of", "widest"]
