"""A runtime safety shield between a policy and the MDP (issue 13, point 3; docs/shield.md).

A state is *recoverable* when the continuation "every car on the road brakes as hard as allowed
(action -1) until it stands or finishes" breaks no rule at any instant: the env's own continuous
rule (:func:`learn.mdp.dynamics.crosses`) holds on each of its steps, computed by the env's own
:func:`learn.mdp.dynamics.move`, and after ``horizon`` = ceil(max_speed / speed_step_down) steps
every car on the road stands (a standing, collision-free state stays so forever).

:meth:`Shield.filter` keeps the policy's action a when the next state ``move(s, a)`` is
recoverable; otherwise it tries alternatives (one car braked or at full throttle; all cars braked
but one; full brake; the cars that may go alone going together) and takes the recoverable
candidate closest to a (L1 over the cars on the road). When no candidate is recoverable it takes
the *safest*: the one whose braking continuation stays safe for the most steps, then the closest.

Guarantee (exact with respect to the env's float verdict, which is the exact validator's away from
ties at a gap of exactly e; docs/env.md): the positions of a step come from the speeds before the
action, so the step from s is collision-free whatever the action exactly when ``crosses(s)`` and
``collides(move(s, .))`` are false, both of which "s recoverable" contains. If s is recoverable,
full brake leads to the second state of s's own braking continuation, whose braking continuation
is the rest of s's (the same floats: the same function on the same numbers), hence recoverable;
so a recoverable candidate always exists, the shield returns one, and by induction **a shielded
episode from a recoverable initial state never collides**. From a non-recoverable state nothing is
guaranteed (the shield then plays the candidate safe for longest). Not guaranteed: progress --
cars may stand and wait until the step limit (a stall); the shield is conservative (a state can
be safe by accelerating a car although braking everyone collides: it is then not recoverable).
"""

from __future__ import annotations

import math
from typing import NamedTuple, Protocol

import numpy as np

from learn.mdp.dynamics import Cars, crosses, move, observe, on_road
from learn.mdp.features import augment
from learn.mdp.layout import Layout


class Decision(NamedTuple):
    action: np.ndarray
    """The action to play, float32, shape of the policy's action (the policy's own where kept)."""
    overridden: np.ndarray
    """The shield replaced the policy's action (bool, batch shape)."""
    safe: np.ndarray
    """The next state is recoverable (bool, batch shape): always true when the state is."""


def braking_safety(layout: Layout, cars: Cars) -> np.ndarray:
    """Number of leading safe steps of the braking continuation from ``cars``, 0 to horizon + 1
    (batch shape); horizon + 1 means recoverable."""
    horizon = brake_horizon(layout)
    stacked = Cars(*(np.empty((horizon + 1,) + np.shape(f), dtype=np.asarray(f).dtype) for f in cars))
    for field, value in zip(stacked, cars, strict=True):
        field[0] = value
    brake = np.full(layout.n_cars, -1.0)
    for k in range(horizon):
        for field, value in zip(stacked, move(layout, Cars(*(f[k] for f in stacked)), brake), strict=True):
            field[k + 1] = value
    safe = ~crosses(layout, stacked)  # (horizon + 1, ...batch)
    last = Cars(*(f[-1] for f in stacked))
    safe[-1] &= ~(on_road(last) & (last.speed > 0)).any(-1)
    return np.cumprod(safe, axis=0).sum(0)


def recoverable(layout: Layout, cars: Cars) -> np.ndarray:
    """The braking continuation from ``cars`` breaks no rule at any instant (bool, batch shape)."""
    return braking_safety(layout, cars) == brake_horizon(layout) + 1


def brake_horizon(layout: Layout) -> int:
    """Braking steps that bring any speed in [0, max_speed] to 0."""
    return math.ceil(layout.max_speed / layout.speed_step_down)


class Shield:
    """:meth:`filter` a policy's actions (one state or a batch) so that recoverable states stay so.

    Candidates, in two stages: (1) one car changed, braked (-1) or at full throttle (+1); every car
    braked but one, which keeps its action; full brake; (2) the cars whose "all but me braked"
    candidate is recoverable keep their actions together, the others brake (tried when two or more
    such cars exist). The chosen candidate is the safest (its braking continuation safe for the
    most steps: recoverable first), then the closest to the proposal (L1 over the cars on the road),
    then the first in this order.
    """

    def __init__(self, layout: Layout) -> None:
        self.layout = layout
        self.horizon = brake_horizon(layout)
        n = layout.n_cars
        eye = np.eye(n, dtype=np.int8)
        # (3n + 1, n) overrides, -1 brake the car, +1 full throttle, 0 keep: one car braked, one car at
        # full throttle, all cars braked but one, full brake
        self.first = np.concatenate([-eye, eye, eye - 1, -np.ones((1, n), np.int8)])
        self.scale = 4.0 * n + 4  # > twice any change (at most 2 per car): safety first, then closeness

    def filter(self, cars: Cars, action: np.ndarray) -> Decision:
        n = self.layout.n_cars
        batch = np.shape(cars.position)[:-1]
        flat = Cars(*(np.reshape(f, (-1, n)) for f in cars))
        proposed = np.asarray(action, dtype=np.float32).reshape(-1, n)
        chosen = proposed.copy()
        safe = recoverable(self.layout, move(self.layout, flat, proposed))
        overridden = np.zeros(len(chosen), dtype=bool)
        todo = np.flatnonzero(~safe)
        if len(todo):
            chosen[todo], safe[todo] = self._alternatives(Cars(*(f[todo] for f in flat)),
                                                          np.clip(proposed[todo], -1, 1))
            overridden[todo] = True
        return Decision(chosen.reshape(np.shape(action)), overridden.reshape(batch), safe.reshape(batch))

    def _alternatives(self, cars: Cars, proposed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The chosen action and whether it is recoverable, for rows whose proposal is not."""
        road = on_road(cars)
        chosen = np.full_like(proposed, -1.0)  # full brake, until something better is found
        best = np.full(len(proposed), -np.inf)  # safety * scale - change of the best candidate so far
        settled = (self.horizon + 1) * self.scale - self.scale / 2

        def attempt(overrides: np.ndarray, rows: np.ndarray, useful: np.ndarray | bool = True):
            """Try ``overrides`` (C, n) or (R, C, n) on ``rows`` where ``useful`` (R, C); return the
            (row, candidate, recoverable) tried."""
            own = proposed[rows, None]
            candidates = np.where(overrides == -1, np.float32(-1), np.where(overrides == 1, np.float32(1), own))
            change = np.where(road[rows, None], np.abs(candidates - own), 0.0).sum(-1)
            r, c = np.nonzero((change > 0) & useful)  # a candidate that changes nothing is the proposal
            if not len(r):
                return r, c, np.zeros(0, dtype=bool)
            tried = candidates[r, c]
            safety = braking_safety(self.layout, move(self.layout, Cars(*(f[rows[r]] for f in cars)), tried))
            key = safety * self.scale - change[r, c]
            order = np.lexsort((-key, r))  # per row, its best candidate first (ties: the first one)
            top = order[np.unique(r[order], return_index=True)[1]]
            top = top[key[top] > best[rows[r[top]]]]
            best[rows[r[top]]], chosen[rows[r[top]]] = key[top], tried[top]
            return rows[r], c, safety == self.horizon + 1

        n = road.shape[1]
        useful = np.ones((len(proposed), 3 * n + 1), dtype=bool)
        useful[:, 2 * n: 3 * n] = road  # "all braked but car j" for a car j off the road is full brake
        r, c, ok = attempt(self.first, np.arange(len(proposed)), useful)
        alone = np.zeros(road.shape, dtype=bool)  # car i may keep its action when all others brake
        mine = ok & (c >= 2 * n) & (c < 3 * n)
        alone[r[mine], c[mine] - 2 * n] = True
        together = np.flatnonzero((alone & road).sum(-1) >= 2)
        if len(together):
            attempt(np.where(alone[together], 0, -1).astype(np.int8)[:, None], together)
        return chosen, best >= settled


class StatePolicy(Protocol):
    def act(self, obs: np.ndarray) -> np.ndarray: ...


class ShieldedPolicy:
    """A policy of observations made a controller of states: observe (with the optional features
    when the policy was trained with them: its ``features`` attribute), act, shield."""

    def __init__(self, policy: StatePolicy, layout: Layout) -> None:
        self.policy, self.layout, self.shield = policy, layout, Shield(layout)
        self.features = bool(getattr(policy, "features", False))

    def decide(self, cars: Cars) -> Decision:
        obs = observe(self.layout, cars)
        return self.shield.filter(cars, self.policy.act(augment(self.layout, obs) if self.features else obs))
