"""A refined trajectory (paper, section 5): per car, its position and speed at every time step.

Plain data shared by the refinement, the validator, the pictures and the JSON output; no logic.
Semantics (docs/traffic.md, "Refinement"): ``positions[c][k]`` is the distance from the first
node of car ``c``'s path at step ``k`` (time ``k * time_step``), for ``k = 0 .. steps``;
``speeds[c][k]`` is the constant speed the car holds from step ``k`` to step ``k + 1`` (distance
per time unit), for ``k = 0 .. steps``, so ``positions[c][k + 1] = positions[c][k] + time_step *
speeds[c][k]``, exactly the MDP step of appendix D. A car whose position reaches its goal has
left the road.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction


@dataclass(frozen=True)
class Trajectory:
    steps: int
    time_step: Fraction
    positions: dict[str, tuple[Fraction, ...]]
    speeds: dict[str, tuple[Fraction, ...]]
