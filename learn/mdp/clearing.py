"""Standing states that can be cleared: the liveness half of the runtime shield (docs/shield.md).

A recoverable state (:mod:`learn.mdp.shield_reference`) is safe, but its braking continuation may
end with cars standing where none can ever move again: two cars stopped short of a merge node,
each nearer to it than e less the other's distance, wait for each other forever (rule 2 of
section 2: their distances to the node add up to at least e). The former shield stalled like this
on most held-out states.

A standing state (every car on the road at speed 0) is **clearable** when the cars on the road
can leave one at a time: there is an order in which each car, while the cars after it stand
where they are and those before it have finished, drives from its position to its goal without
coming closer than e to a standing car at any instant. Then it really can be driven (each car
accelerates and drives on, the others wait), whatever the speeds of the drive.

Car i's drive *passes* car j standing at y when some position x' in [x, goal_i] of i breaks a rule
with y: on each of i's route sections from x on, the rule of the two sections (``Layout.rules``,
the env's own rows) is a gap linear in i's distance driven in the section, so its infimum over
the section is at an end, or 0 where two cars on one section pass each other -- the env's own
formula (:func:`learn.mdp.dynamics.broken_windows`) on a window covering the rest of the section.
The state is clearable exactly when the relation "i's drive passes j" among the cars on the road
has no cycle: i may go once every car its drive passes has gone, so an order is a topological
order of the relation, and one exists if and only if it has no cycle.
"""

from __future__ import annotations

import numpy as np

from learn.mdp.layout import Layout


def passes(layout: Layout, mover: np.ndarray, stander: np.ndarray) -> np.ndarray:
    """For every ordered pair d of ``Layout.ordered_pairs``: car ``mover[d]`` driving from its
    position in ``mover`` (..., n) to its goal breaks a rule with car ``stander[d]`` standing at its
    position in ``stander`` (..., n), batch shapes broadcast; shape (..., D) bool. Positions of
    cars off the road are ignored by the caller (any finite value may stand there)."""
    t = layout.ordered_pairs
    width = t.start.shape[1]
    x = mover[..., t.mover, None]  # (..., D, 1)
    y = stander[..., t.stander, None]
    leg_y = np.minimum((y >= t.stander_offset).sum(-1, keepdims=True) - 1, width - 1)  # (..., D, 1)
    rel_y = y - np.take_along_axis(np.broadcast_to(t.stander_offset, leg_y.shape[:-1] + t.stander_offset.shape[-1:]),
                                   leg_y, -1)
    lo = np.maximum(x - t.start, 0.0)  # (..., D, S): the stretch of each section still to drive
    hi = t.length
    at = np.arange(len(t.mover))[:, None], np.arange(width), leg_y
    fixed = t.const[at] + t.c_stander[at] * rel_y
    c_mover = t.c_mover[at]
    g_lo, g_hi = fixed + c_mover * lo, fixed + c_mover * hi
    low = np.where(t.same[at] > 0, np.where(g_lo * g_hi < 0, 0.0, np.minimum(np.abs(g_lo), np.abs(g_hi))),
                   np.minimum(g_lo, g_hi))
    return ((lo < hi) & (low < layout.security_distance)).any(-1)


def clearable(layout: Layout, passing: np.ndarray, road: np.ndarray) -> np.ndarray:
    """Whether the standing states with the :func:`passes` relation ``passing`` (..., D) and the
    cars on the road ``road`` (..., n) can be cleared one car at a time; shape (...).

    The relation "i waits for j" (i's drive passes j, both on the road) has no cycle exactly when
    it has no walk of n steps; squaring its adjacency matrix k times gives the walks of 2^k steps."""
    t = layout.ordered_pairs
    n = layout.n_cars
    walks = np.zeros(passing.shape[:-1] + (n, n), dtype=np.float32)  # walks[i, j]: i waits for j
    walks[..., t.mover, t.stander] = passing & road[..., t.mover] & road[..., t.stander]
    for _ in range(max(n - 1, 1).bit_length()):  # 2^k >= n
        walks = np.minimum(walks @ walks, 1.0)
    return ~walks.any((-2, -1))
