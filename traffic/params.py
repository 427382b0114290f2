"""The physical parameters of a traffic scenario, with their defaults in one place.

The paper fixes only the security distance of its running example (e = 3, section 2). Every
other number below is our choice, documented in docs/traffic.md ("Parameters"):

* distances are in the unit of the section lengths (sections of the running example are 30);
* ``nominal_speed`` is 1 distance unit per time unit, so a car clock of the automata
  (section 4.2) measures both the distance driven and the time spent driving;
* the refinement (section 5) discretises time into steps of ``time_step`` time units and lets
  speeds range over [0, max_speed] with bounded acceleration and deceleration;
* ``timing_tolerance`` is the paper's approximate-timing parameter: an important event of the
  refined plan happens at most that many time units after it happens in the high-level plan;
* ``episode_steps`` is the episode limit of the MDP (appendix D: 85 steps).
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from fractions import Fraction


@dataclass(frozen=True)
class Params:
    security_distance: Fraction = Fraction(3)
    """e: minimum distance between two cars (section 2, running example)."""
    nominal_speed: Fraction = Fraction(1)
    """Speed of a driving car in the high-level plan (distance per time unit)."""
    max_speed: Fraction = Fraction(9, 4)
    """Upper bound of the refined speeds (section 5)."""
    max_acceleration: Fraction = Fraction(1, 2)
    """Bound on the speed increase per time unit (section 5)."""
    max_deceleration: Fraction = Fraction(1, 2)
    """Bound on the speed decrease per time unit (section 5)."""
    time_step: Fraction = Fraction(1)
    """Duration of one step of the refinement and of the MDP (section 5, appendix D)."""
    timing_tolerance: Fraction = Fraction(6)
    """Approximate timing: refined events at most this much later than planned (section 5)."""
    episode_steps: int = 85
    """Maximum number of steps of an MDP episode (appendix D)."""


PARAM_NAMES: tuple[str, ...] = tuple(f.name for f in fields(Params))
DEFAULTS = Params()
