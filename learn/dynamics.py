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
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from learn.layout import LINEAR, OPPOSITE, SAME_DIRECTION, Layout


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
    when every present car has crossed its goal, ``collision`` on a violation of the three rules.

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


def locate(layout: Layout, position: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Leg index (into ``layout.leg_*``) and distance driven within that leg, per car."""
    reached = position[..., None] >= layout.leg_offset  # (..., n, K), +inf pads never reached
    leg = np.maximum(reached.sum(-1) - 1, 0)
    offset = np.take_along_axis(np.broadcast_to(layout.leg_offset, leg.shape + layout.leg_offset.shape[-1:]),
                                leg[..., None], axis=-1)[..., 0]
    return leg, position - offset


def pair_gaps(layout: Layout, cars: Cars) -> np.ndarray:
    """(..., n, n) distance between cars i < j on the road under the rules of section 2.

    ``inf`` where no rule relates the two cars (or either is off the road, or i >= j); ``0`` for
    opposite directions on one piece (rule 3 forbids it at any distance).
    """
    n = layout.n_cars
    leg, rel = locate(layout, cars.position)
    i, j = np.arange(n)[:, None], np.arange(n)[None, :]
    li, lj = leg[..., :, None], leg[..., None, :]
    kind = layout.pair_kind[i, j, li, lj]
    ri, rj = rel[..., :, None], rel[..., None, :]
    linear = layout.pair_const[i, j, li, lj] + layout.pair_ci[i, j, li, lj] * ri + layout.pair_cj[i, j, li, lj] * rj
    gap = np.select([kind == SAME_DIRECTION, kind == OPPOSITE, kind == LINEAR], [np.abs(ri - rj), 0.0, linear], np.inf)
    road = on_road(cars)
    related = road[..., :, None] & road[..., None, :] & (i < j)
    return np.where(related, gap, np.inf)


def min_gap(layout: Layout, cars: Cars) -> np.ndarray:
    """Smallest distance between two cars on the road (``inf`` if no two are related)."""
    gaps = pair_gaps(layout, cars)
    return gaps.reshape(gaps.shape[:-2] + (-1,)).min(-1)


def collides(layout: Layout, cars: Cars) -> np.ndarray:
    """Some pair of cars on the road violates the security distance (rules 1-3 of section 2)."""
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
    collision = gap < layout.security_distance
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
