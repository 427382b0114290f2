"""The runtime shield in numpy (docs/shield.md): the definitions and the decision rule.

The definitions: a state's *braking continuation* (every car on the road brakes as hard as allowed
until it stands or finishes, computed by the env's own :func:`learn.mdp.dynamics.move`), how many
of its steps are safe (the env's own :func:`learn.mdp.dynamics.crosses`), *recoverable* (all of
them, and every car stands at the end) and *live* (recoverable, and the standing end is clearable:
:mod:`learn.mdp.clearing`), all batched.

The decision (:func:`decide`): docs/shield.md's rule written plainly, one state at a time, every
candidate's next state through these definitions. It is the reference of the compiled decision
(``learn.mdp._shield_core``; tests/test_shield_core.py compares the two) and the decision of
:class:`learn.mdp.shield.Shield` when the compiled core is not built (:class:`NumpyCore`), the
same decisions bit for bit, about 50 times slower (docs/shield.md).
"""

from __future__ import annotations

import math

import numpy as np

from learn.mdp.clearing import clearable, passes
from learn.mdp.dynamics import Cars, crosses, move, on_road
from learn.mdp.layout import Layout


def brake_horizon(layout: Layout) -> int:
    """Braking steps that bring any speed in [0, max_speed] to 0."""
    return math.ceil(layout.max_speed / layout.speed_step_down)


def braking(layout: Layout, cars: Cars) -> Cars:
    """The braking continuation from ``cars``: its horizon + 1 states, stacked on a new first axis."""
    states = [cars]
    for _ in range(brake_horizon(layout)):
        states.append(move(layout, states[-1], -1.0))
    return Cars(*(np.stack(f) for f in zip(*states, strict=True)))


def braking_safety(layout: Layout, cars: Cars) -> np.ndarray:
    """Number of leading safe steps of the braking continuation from ``cars``, 0 to horizon + 1
    (batch shape); horizon + 1 means recoverable."""
    return _safe_steps(layout, braking(layout, cars))


def _safe_steps(layout: Layout, stacked: Cars) -> np.ndarray:
    """:func:`braking_safety` of the braking continuation ``stacked`` (:func:`braking`)."""
    safe = ~crosses(layout, stacked)  # (horizon + 1, ...batch)
    last = Cars(*(f[-1] for f in stacked))
    safe[-1] &= ~(on_road(last) & (last.speed > 0)).any(-1)
    return np.cumprod(safe, axis=0).sum(0)


def recoverable(layout: Layout, cars: Cars) -> np.ndarray:
    """The braking continuation from ``cars`` breaks no rule at any instant (bool, batch shape)."""
    return _all_safe(layout, braking(layout, cars))


def _all_safe(layout: Layout, stacked: Cars) -> np.ndarray:
    """Every step of the braking continuation ``stacked`` is safe (:func:`recoverable`)."""
    return _safe_steps(layout, stacked) == brake_horizon(layout) + 1


def live(layout: Layout, cars: Cars) -> np.ndarray:
    """Recoverable, and the braking continuation ends in a clearable standing state
    (:mod:`learn.mdp.clearing`): some continuation finishes every car (bool, batch shape)."""
    stacked = braking(layout, cars)
    last = Cars(*(f[-1] for f in stacked))
    return _all_safe(layout, stacked) & clearable(layout, passes(layout, last.position, last.position), on_road(last))


def decide(layout: Layout, cars: Cars, proposed: np.ndarray, liveness: bool) -> tuple[np.ndarray, bool, bool, bool]:
    """docs/shield.md's decision on one state (``cars`` of one state, ``proposed`` float32 of one
    action): (action, overridden, safe, live). Kept when the next state is live (recoverable
    without ``liveness``); else the best candidate by (safety, live, -change), first in order."""
    n, top = layout.n_cars, brake_horizon(layout) + 1
    good = live if liveness else recoverable
    if good(layout, move(layout, cars, proposed)):
        return proposed, False, True, True
    own, road = np.clip(proposed, -1, 1), on_road(cars)
    scale = 4.0 * n + 4

    def keys(overrides: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        candidates = np.where(overrides == -1, np.float32(-1), np.where(overrides == 1, np.float32(1), own))
        change = np.where(road, np.abs(candidates - own), np.float32(0)).sum(-1)  # float32, numpy's order
        stacked = Cars(*(np.broadcast_to(f, candidates.shape) for f in cars))
        nxt = move(layout, stacked, candidates)
        steps, ok = braking_safety(layout, nxt), good(layout, nxt) & (change > 0)
        return candidates, np.where(change > 0, (2 * steps + ok) * scale - change, -np.inf), ok

    eye = np.eye(n, dtype=np.int8)
    first = np.concatenate([-eye, eye, eye - 1, -np.ones((1, n), np.int8)])
    candidates, key, ok = keys(first)
    key[2 * n: 3 * n] = np.where(road, key[2 * n: 3 * n], -np.inf)  # all braked but an absent car: full brake
    alone = ok[2 * n: 3 * n] & road
    chosen, best = np.full(n, -1, np.float32), -np.inf
    if key.max() > best:
        chosen, best = candidates[key.argmax()], key.max()
    if alone.sum() >= 2:
        together, k, _ = keys(np.where(alone, 0, -1).astype(np.int8)[None])
        if k[0] > best:
            chosen, best = together[0], k[0]
    recoverable_key = 2 * top * scale - scale / 2
    return chosen, True, bool(best >= recoverable_key), bool(best >= recoverable_key + scale)


class NumpyCore:
    """:func:`decide` state by state behind the interface of the compiled core's ``decide``
    (``learn.mdp._shield_core.Core``), which :class:`learn.mdp.shield.Shield` calls."""

    def __init__(self, layout: Layout) -> None:
        self.layout = layout

    def decide(self, position: np.ndarray, speed: np.ndarray, present: np.ndarray, finished: np.ndarray,
               proposed: np.ndarray, liveness: bool, action: np.ndarray, overridden: np.ndarray, safe: np.ndarray,
               live_: np.ndarray) -> None:
        """The decision on each state r of the (states, cars) arrays; writes ``action`` etc."""
        for r in range(len(proposed)):
            cars = Cars(position[r], speed[r], present[r].astype(bool), finished[r].astype(bool))
            action[r], overridden[r], safe[r], live_[r] = decide(self.layout, cars, proposed[r], liveness)
