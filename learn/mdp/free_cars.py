"""Cars that no rule can relate to any other car any more (issue 24, point 4; docs/dagger.md).

Car i is **free** when, for every other car j on the road, no pair of positions x' >= x_i of i and
y' >= y_j of j on their routes (before their goals) breaks a rule of section 2 between them: whatever
both do from now on (cars only drive forward), they never come closer than e. A free car's fastest
continuation, full throttle to its goal, is then safe with respect to every car, so a time-optimal
controller plays +1 for it; the solver's episodes often do not (their speeds come from the
refinement, which lets a car that is not the last one dawdle: nothing in the plan's objective
minds), and a policy that cannot see the clock copies the dawdling and runs out of steps.

The test is exact: on each pair of route sections (si of i, sj of j) that both still have ahead
of them, the rule's gap (``Layout.ordered_pairs``, the env's own rows) is linear in the two
distances driven in the sections, so its infimum over the rectangle of their future positions is
at a corner, or 0 for the |gap| of two cars on one section whose sign changes inside the rectangle
-- the formula of :func:`learn.mdp.clearing.passes` with the stander's range in place of its point.
"""

from __future__ import annotations

import numpy as np

from learn.mdp.layout import Layout


def free_cars(layout: Layout, position: np.ndarray, road: np.ndarray) -> np.ndarray:
    """(..., n) bool: the cars on the road (``road``) that no rule relates to another car on the road
    at any of their future positions (module docstring); ``position`` (..., n) route positions."""
    t = layout.ordered_pairs
    width = t.start.shape[1]
    start_j = layout.section_offset[t.stander, :width]
    length_j = np.minimum(layout.section_offset[t.stander, 1:width + 1], layout.goal[t.stander][:, None]) - start_j
    x, y = position[..., t.mover, None], position[..., t.stander, None]  # (..., D, 1)
    lo_i, lo_j = np.maximum(x - t.start, 0.0), np.maximum(y - start_j, 0.0)  # (..., D, S)
    corners = np.stack([t.const + t.c_mover * ri[..., :, None] + t.c_stander * rj[..., None, :]
                        for ri in (lo_i, np.broadcast_to(t.length, lo_i.shape))
                        for rj in (lo_j, np.broadcast_to(length_j, lo_j.shape))])  # (4, ..., D, S, S)
    lo, hi = corners.min(0), corners.max(0)
    low = np.where(t.same > 0, np.where((lo < 0) & (hi > 0), 0.0, np.minimum(np.abs(lo), np.abs(hi))), lo)
    ahead = (lo_i < t.length)[..., :, None] & (lo_j < length_j)[..., None, :]
    related = (ahead & (low < layout.security_distance)).any((-2, -1))
    related &= road[..., t.mover] & road[..., t.stander]  # (..., D)
    bound = np.zeros(np.shape(road), bool)
    np.logical_or.at(np.moveaxis(bound, -1, 0), t.mover, np.moveaxis(related, -1, 0))
    return road & ~bound
