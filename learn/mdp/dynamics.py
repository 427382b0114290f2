"""The MDP of the paper's appendix D as pure numpy functions over batches of cars.

A state is :class:`Cars`: arrays ``position``, ``speed``, ``present``, ``finished`` of shape
``(..., n_cars)`` (any leading batch shape). The scalar env, the vector env and the replay of
solver episodes all call these functions, so they agree bit for bit.

Units (``traffic.params``): positions in the distance unit of the section lengths, speeds in
distance per time unit, one MDP step lasts ``time_step`` time units. Appendix D writes the step
with duration 1: position += speed, then speed += acceleration; here

    position += time_step * speed
    speed = clip(speed + dv, 0, max_speed),  dv = a * max_acceleration * time_step  (a >= 0)
                                             dv = a * max_deceleration * time_step  (a < 0)

for an action component a in [-1, 1] (values outside are clipped), which is exactly the speed
change allowed in one step of the refinement (section 5). A car whose position reaches its goal
is finished: it leaves the road and no longer collides nor counts in the observation.

Collisions follow the one continuous-time semantics (docs/traffic.md, "Semantics"): within a
step a car on the road drives linearly, position + s * speed for s in [0, time_step], and is on
the road until the instant it reaches its goal; the three rules of section 2 hold on the YAML's
sections at every instant of the step. :func:`crosses` checks them in float64, exactly in the
reals: it splits the step into the windows where two cars are each on one section (entries,
exits and goals are the critical instants), where every gap is linear in s, so its smallest
value over a window is at an end of the window, or 0 where two cars on one section pass each
other. ``tests/test_env_continuous.py`` cross-checks it against ``traffic.validate.check_motions``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from learn.mdp.layout import Layout


class Cars(NamedTuple):
    position: np.ndarray
    """Distance driven from the first node of the car's path (float64)."""
    speed: np.ndarray
    present: np.ndarray
    """The car takes part in the episode (bool)."""
    finished: np.ndarray
    """The car has crossed its goal (bool); finished cars are off the road."""


@dataclass(frozen=True)
class Rewards:
    """Reward scales (appendix D leaves the shaping weights open; these are our choice).

    Per step: ``speed_weight * mean(speed / max_speed)`` over the cars that were on the road at
    the start of the step (their speed after the action) plus ``distance_weight * min(gap, clamp)
    / clamp`` with gap the smallest distance between two cars on the road after the step (``clamp``
    if fewer than two), clamp = ``distance_clamp_factor * security_distance``. On top: ``success``
    when every present car has crossed its goal, ``collision`` on a violation of the three rules
    at some instant of the step (:func:`crosses`; the gap of the shaping term is the one at the
    end of the step only).

    Bound. Both shaping terms lie in [0, 1], so one step of an unsuccessful episode earns at most
    ``speed_weight + distance_weight`` (a collision step earns less); an episode has at most
    ``episode_steps`` steps, hence an unsuccessful return is at most ``episode_steps *
    (speed_weight + distance_weight)`` = 85 * 2 = 170 < 2000. A successful episode has no
    collision step (a collision ends the episode, and a success step has no car left on the road
    to collide), and shaping is never negative, so its return is at least ``success`` = 2000.
    Hence return >= 2000 if and only if the episode succeeds. :meth:`check_bound` asserts it.
    """

    success: float = 2000.0
    collision: float = -100.0
    speed_weight: float = 1.0
    distance_weight: float = 1.0
    distance_clamp_factor: float = 2.0

    def check_bound(self, episode_steps: int) -> None:
        best_failure = episode_steps * (self.speed_weight + self.distance_weight)
        if not (self.speed_weight >= 0 and self.distance_weight >= 0 and best_failure < self.success):
            raise ValueError(f"an unsuccessful episode could earn {best_failure} >= success {self.success}")


def on_road(cars: Cars) -> np.ndarray:
    return cars.present & ~cars.finished


def flat_arrays(cars: Cars, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The compiled cores' view of a batch of states: (B, n) C-contiguous position and speed
    (float64), present and finished (uint8)."""
    position, speed = (np.ascontiguousarray(np.reshape(f, (-1, n)), np.float64) for f in cars[:2])
    present, finished = (np.ascontiguousarray(np.reshape(f, (-1, n)), np.bool_).view(np.uint8) for f in cars[2:])
    return position, speed, present, finished


def _leg(offsets: np.ndarray, position: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Leg index (into a (n, K) table of leg starts, +inf pads) and distance driven in it, per car
    (half-open: a car exactly at a node is on the leg it is about to drive)."""
    leg = np.maximum((position[..., None] >= offsets).sum(-1) - 1, 0)  # +inf pads never reached
    return leg, position - offsets.ravel()[np.arange(len(offsets)) * offsets.shape[1] + leg]


def _take(table: np.ndarray, index: np.ndarray) -> np.ndarray:
    """``table[car, index[..., car, k]]`` for a (n, K) table and (..., n, m) indices."""
    return table.ravel()[(np.arange(len(table)) * table.shape[1])[:, None] + index]


def locate(layout: Layout, position: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Piece leg index (into ``layout.leg_*``) and distance driven within that piece, per car."""
    return _leg(layout.leg_offset, position)


def _rule_gap(rows: np.ndarray, ri: np.ndarray, rj: np.ndarray) -> np.ndarray:
    """The signed rule gap ``const + ci * ri + cj * rj`` of ``Layout.rules`` rows (4 first)."""
    return rows[0] + rows[1] * ri + rows[2] * rj


def min_gap(layout: Layout, cars: Cars) -> np.ndarray:
    """Smallest distance between two cars on the road under the rules of section 2, now (``inf``
    if no two are related; 0 for opposite directions on one section, which rule 3 forbids)."""
    return pair_gaps(layout, cars).min(-1, initial=np.inf)


def pair_gaps(layout: Layout, cars: Cars, other: Cars | None = None) -> np.ndarray:
    """The distance of each pair of cars ``layout.pairs`` under the rules of section 2, now, shape
    (..., pairs): ``inf`` where the two are not both on the road or no rule relates them. With
    ``other``, the second car of each pair (j of i < j) is taken from ``other`` instead of ``cars``
    (the gap between two continuations of the same state, ``learn.mdp.pairwise``)."""
    a, b = layout.pairs
    other = cars if other is None else other
    width = layout.rules.shape[1]
    leg, rel = _leg(layout.section_offset, cars.position)
    leg_b, rel_b = (leg, rel) if other is cars else _leg(layout.section_offset, other.position)
    index = np.arange(len(a)) * width * width + leg[..., a] * width + leg_b[..., b]
    rows = [column[index] for column in layout.rule_columns]
    gap = _rule_gap(rows, rel[..., a], rel_b[..., b])
    gap = np.where(rows[3] > 0, np.abs(gap), gap)
    return np.where(on_road(cars)[..., a] & on_road(other)[..., b], gap, np.inf)


def crosses(layout: Layout, cars: Cars) -> np.ndarray:
    """Some pair of cars on the road breaks a rule at some instant s of the coming step, cars
    driving ``position + s * speed`` (the current speed) until they reach their goal.

    Exact in the reals for s in [0, time_step) and for the limits at time_step; the instant
    time_step itself is the next state (:func:`collides` on it). Per car, its route sections
    touched in the step (``step_sections``) and the window [lo, hi) of the step it spends on
    each (:func:`step_windows`); per pair of cars and pair of such windows with an overlap of
    positive length, the rule of the two sections applies and the gap is linear on the overlap:
    its infimum is at an end, or 0 where two cars on one section pass each other
    (:func:`broken_windows`). Shape: the batch shape.
    """
    windows = step_windows(layout, cars)
    broken, _ = broken_windows(layout, windows, windows)
    return np.bincount(broken, minlength=len(windows.live)).astype(bool).reshape(cars.position.shape[:-1])


class Windows(NamedTuple):
    """Each car's ``step_sections`` windows of one step, flat index car * step_sections + window,
    for a flat batch of B states; a car's windows depend on that car's state only."""

    live: np.ndarray
    """(B, n * m) the car is on the road during a window of positive length (bool)."""
    section: np.ndarray
    """(B, n * m) the window's route section, capped at the last column of ``Layout.rules``."""
    motion: np.ndarray
    """(B, n * m, 4) the window's start lo and end hi in [0, time_step], the distance driven in the
    section at s = 0, and the speed."""


def step_windows(layout: Layout, cars: Cars) -> Windows:
    """The windows of the coming step of each car of each state of ``cars`` (batch flattened)."""
    dt, m, width, n = layout.time_step, layout.step_sections, layout.rules.shape[1], layout.n_cars
    p, v = cars.position.reshape(-1, n, 1), cars.speed.reshape(-1, n, 1)
    legs = (p >= layout.section_offset).sum(-1, keepdims=True) - 1 + np.arange(m)  # (B, n, m)
    at = (np.arange(n) * layout.section_offset.shape[1])[:, None] + legs
    enter, leave = layout.section_offset.ravel()[at], layout.section_offset.ravel()[at + 1]
    moving = v > 0
    pace = np.where(moving, v, 1.0)
    lo = np.where(np.arange(m) == 0, 0.0, np.where(moving, (enter - p) / pace, np.inf))
    hi = np.where(moving, np.minimum((np.minimum(leave, layout.goal[:, None]) - p) / pace, dt), dt)
    live = ((cars.present & ~cars.finished).reshape(-1, n, 1) & (lo < hi)).reshape(len(p), -1)
    motion = np.stack([lo, hi, p - enter, np.broadcast_to(v, lo.shape)], -1).reshape(len(p), -1, 4)
    return Windows(live, np.minimum(legs, width - 1).reshape(len(p), -1), motion)


def broken_windows(layout: Layout, a: Windows, b: Windows) -> tuple[np.ndarray, np.ndarray]:
    """The (state, q) where the window pair q of ``layout.window_pairs`` breaks its rule, the first
    car's windows taken from ``a`` and the second's from ``b``, whose batch shapes broadcast
    (state: flat index into the broadcast batch shape). :func:`crosses` of state k is "some q for
    k" when ``a`` = ``b`` are the windows of the states. The pair of cars of q is q //
    step_sections ** 2 (the order of ``layout.pairs``)."""
    ia, ib, row = layout.window_pairs
    both = np.take(a.live, ia, -1) & np.take(b.live, ib, -1)  # the pairs of windows where both cars drive
    env, q = np.nonzero(both.reshape(-1, len(ia)))

    def state_of(side: Windows) -> np.ndarray:
        """The flat index into ``side``'s own batch of each ``env`` of the broadcast batch."""
        shape = side.live.shape[:-1]
        return np.broadcast_to(np.arange(math.prod(shape)).reshape(shape), both.shape[:-1]).ravel()[env]

    sa, sb = state_of(a), state_of(b)
    index = (row[q] + a.section.reshape(-1, a.section.shape[-1])[sa, ia[q]] * layout.rules.shape[1]
             + b.section.reshape(-1, b.section.shape[-1])[sb, ib[q]])
    rules = layout.rules.reshape(-1, 4)
    related = rules[index, 0] < np.inf  # on two sections a rule relates
    env, q, index, sa, sb = env[related], q[related], index[related], sa[related], sb[related]
    wa = a.motion.reshape((-1,) + a.motion.shape[-2:])[sa, ia[q]].T
    wb = b.motion.reshape((-1,) + b.motion.shape[-2:])[sb, ib[q]].T
    ends = np.stack([np.maximum(wa[0], wb[0]), np.minimum(wa[1], wb[1])])  # the overlap; wa, wb: (4, K)
    rows = rules[index].T
    g = _rule_gap(rows[:, None], wa[2] + wa[3] * ends, wb[2] + wb[3] * ends)  # (2, K) at both ends
    low = np.where(rows[3] > 0, np.where(g[0] * g[1] < 0, 0.0, np.abs(g).min(0)), g.min(0))
    broken = (ends[0] < ends[1]) & (low < layout.security_distance)
    return env[broken], q[broken]


def collides(layout: Layout, cars: Cars) -> np.ndarray:
    """Some pair of cars on the road violates the security distance (rules 1-3 of section 2) now."""
    return min_gap(layout, cars) < layout.security_distance


def scale_action(layout: Layout, action: np.ndarray) -> np.ndarray:
    """Action in [-1, 1] (clipped) -> speed change in [-max_deceleration, max_acceleration] * time_step."""
    a = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
    return np.where(a >= 0, a * layout.speed_step_up, a * layout.speed_step_down)


def move(layout: Layout, cars: Cars, action: np.ndarray) -> Cars:
    """One step of appendix D: position += time_step * speed, then speed += dv, clipped.

    Components of absent or finished cars are ignored; cars reaching their goal finish.
    """
    road = on_road(cars)
    position = np.where(road, cars.position + layout.time_step * cars.speed, cars.position)
    speed = np.where(road, np.clip(cars.speed + scale_action(layout, action), 0.0, layout.max_speed), cars.speed)
    finished = cars.finished | (road & (position >= layout.goal))
    return Cars(position, speed, cars.present, finished)


def step(layout: Layout, rewards: Rewards, cars: Cars, action: np.ndarray) -> tuple[Cars, np.ndarray, np.ndarray,
                                                                                      np.ndarray, np.ndarray]:
    """(next cars, reward, terminated, success, collision) for one step; truncation is the caller's."""
    road = on_road(cars)
    nxt = move(layout, cars, action)
    moving = np.maximum(road.sum(-1), 1)
    mean_speed = np.where(road, nxt.speed, 0.0).sum(-1) / moving / layout.max_speed
    clamp = rewards.distance_clamp_factor * layout.security_distance
    gap = min_gap(layout, nxt)
    closeness = np.minimum(gap, clamp) / clamp
    success = ~on_road(nxt).any(-1)
    collision = crosses(layout, cars) | (gap < layout.security_distance)
    reward = (rewards.speed_weight * mean_speed + rewards.distance_weight * closeness
              + np.where(success, rewards.success, 0.0) + np.where(collision, rewards.collision, 0.0))
    return nxt, reward, success | collision, success, collision


def observe(layout: Layout, cars: Cars) -> np.ndarray:
    """The 720-number observation of appendix D, shape (..., pieces * slots * 5), float32.

    Piece p, slot s, field f is at index (p * slots + s) * 5 + f with fields (position within the
    piece / piece length, speed / max_speed, id_a, id_b, 1). A position within a piece is the
    distance the car has driven in it (its direction of travel). The cars on a piece fill its first
    slots, front car (largest position within the piece) first, ties by car order; empty slots
    are all zero.
    """
    batch = cars.position.shape[:-1]
    flat = Cars(*(np.reshape(a, (-1, layout.n_cars)) for a in cars))
    m, n = flat.position.shape
    leg, rel = locate(layout, flat.position)
    piece = np.take_along_axis(np.broadcast_to(layout.leg_piece, (m,) + layout.leg_piece.shape), leg[..., None],
                               axis=-1)[..., 0]
    length = layout.piece_lengths[piece]
    road = on_road(flat)
    key_piece = np.where(road, piece, layout.n_pieces)  # off-road cars sort last
    order = np.lexsort((np.broadcast_to(np.arange(n), (m, n)), -rel / length, key_piece), axis=-1)
    sorted_piece = np.take_along_axis(key_piece, order, -1)
    first = np.ones((m, n), dtype=bool)
    first[:, 1:] = sorted_piece[:, 1:] != sorted_piece[:, :-1]
    rank = np.arange(n)[None, :]
    slot_sorted = rank - np.maximum.accumulate(np.where(first, rank, 0), axis=-1)
    slot = np.empty_like(slot_sorted)
    np.put_along_axis(slot, order, slot_sorted, -1)
    obs = np.zeros((m, layout.n_pieces, layout.slots, 5), dtype=np.float32)
    env, car = np.nonzero(road)
    p, s = piece[env, car], slot[env, car]
    obs[env, p, s, 0] = rel[env, car] / length[env, car]
    obs[env, p, s, 1] = flat.speed[env, car] / layout.max_speed
    obs[env, p, s, 2:4] = layout.car_code[car]
    obs[env, p, s, 4] = 1.0
    return obs.reshape(batch + (layout.obs_size,))
