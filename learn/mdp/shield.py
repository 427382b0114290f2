"""A runtime safety shield between a policy and the MDP (issue 13, point 3; docs/shield.md).

A state is *recoverable* when the continuation "every car on the road brakes as hard as allowed
(action -1) until it stands or finishes" breaks no rule at any instant: the env's own continuous
rule (:func:`learn.mdp.dynamics.crosses`) holds on each of its steps, computed by the env's own
:func:`learn.mdp.dynamics.move`, and after ``horizon`` = ceil(max_speed / speed_step_down) steps
every car on the road stands (a standing, collision-free state stays so forever). It is *live*
when, in addition, the standing state that ends that continuation is clearable: its cars can
leave one at a time (:mod:`learn.mdp.clearing`). The shield computes these verdicts for all its
candidates at once (:class:`CandidateSafety`).

:meth:`Shield.filter` keeps the policy's action a when the next state ``move(s, a)`` is live;
otherwise it tries alternatives (one car braked or at full throttle; all cars braked but one;
full brake; the cars that may go alone going together) and takes the safest (recoverable first,
else the one whose braking continuation stays safe for the most steps), then live, then the
closest to a (L1 over the cars on the road). ``Shield(progress=False)`` asks for recoverable only.

Guarantee (exact with respect to the env's float verdict, which is the exact validator's away from
ties at a gap of exactly e; docs/env.md): the positions of a step come from the speeds before the
action, so the step from s is collision-free whatever the action exactly when ``crosses(s)`` and
``collides(move(s, .))`` are false, both of which "s recoverable" contains. If s is recoverable,
full brake leads to the second state of s's own braking continuation, whose braking continuation
is the rest of s's (the same floats: the same function on the same numbers), hence recoverable,
and live if s is (the same end); so a recoverable (live) candidate always exists, the shield
returns one, and by induction **a shielded episode from a recoverable initial state never
collides, and from a live one never enters a deadlock** (every state it visits has a continuation
that finishes every car). From a non-recoverable state nothing is guaranteed (the shield then
plays the candidate safe for longest). Not guaranteed: finishing within the step limit (a policy
that keeps braking stalls); the shield is conservative (a state can be safe by accelerating a car
although braking everyone collides: it is then not recoverable).
"""

from __future__ import annotations

import math
from typing import NamedTuple, Protocol

import numpy as np

from learn.mdp.clearing import clearable, passes
from learn.mdp.dynamics import Cars, Windows, broken_windows, crosses, move, observe, on_road, step_windows
from learn.mdp.features import augment
from learn.mdp.layout import Layout


class Decision(NamedTuple):
    action: np.ndarray
    """The action to play, float32, shape of the policy's action (the policy's own where kept)."""
    overridden: np.ndarray
    """The shield replaced the policy's action (bool, batch shape)."""
    safe: np.ndarray
    """The next state is recoverable (bool, batch shape): always true when the state is."""
    live: np.ndarray
    """The next state is live: recoverable, its braking continuation ending in a clearable
    standing state (:mod:`learn.mdp.clearing`; bool, batch shape): always true when the state is
    (with ``Shield(progress=False)``: the same as ``safe``)."""


def braking_safety(layout: Layout, cars: Cars) -> np.ndarray:
    """Number of leading safe steps of the braking continuation from ``cars``, 0 to horizon + 1
    (batch shape); horizon + 1 means recoverable."""
    stacked = braking(layout, cars)
    safe = ~crosses(layout, stacked)  # (horizon + 1, ...batch)
    last = Cars(*(f[-1] for f in stacked))
    safe[-1] &= ~(on_road(last) & (last.speed > 0)).any(-1)
    return np.cumprod(safe, axis=0).sum(0)


def braking(layout: Layout, cars: Cars) -> Cars:
    """The braking continuation from ``cars``: its horizon + 1 states, stacked on a new first axis."""
    states = [cars]
    for _ in range(brake_horizon(layout)):
        states.append(move(layout, states[-1], -1.0))
    return Cars(*(np.stack(f) for f in zip(*states, strict=True)))


def recoverable(layout: Layout, cars: Cars) -> np.ndarray:
    """The braking continuation from ``cars`` breaks no rule at any instant (bool, batch shape)."""
    return braking_safety(layout, cars) == brake_horizon(layout) + 1


def live(layout: Layout, cars: Cars) -> np.ndarray:
    """Recoverable, and the braking continuation ends in a clearable standing state
    (:mod:`learn.mdp.clearing`): some continuation finishes every car (bool, batch shape)."""
    stacked = braking(layout, cars)
    last = Cars(*(f[-1] for f in stacked))
    return recoverable(layout, cars) & clearable(layout, passes(layout, last.position, last.position), on_road(last))


def brake_horizon(layout: Layout) -> int:
    """Braking steps that bring any speed in [0, max_speed] to 0."""
    return math.ceil(layout.max_speed / layout.speed_step_down)


def mode_continuations(layout: Layout, cars: Cars, actions: np.ndarray) -> Cars:
    """The braking continuations from ``move(cars, action)`` for M actions (R, M, n) of states
    ``cars`` (R, n), shape (horizon + 1, R, M, n): for every car on the road the same floats as
    ``braking(layout, move(layout, cars, action))`` (the same operations in the same order; the
    cars off the road, which no rule sees, drive on at their speed instead of standing still)."""
    start = move(layout, Cars(*(f[:, None] for f in cars)), actions)
    speed = np.empty((brake_horizon(layout) + 1,) + start.speed.shape)
    speed[0] = start.speed
    for k in range(len(speed) - 1):  # = clip(v - speed_step_down, 0, max_speed): on the road v <= max_speed
        np.maximum(speed[k] - layout.speed_step_down, 0.0, out=speed[k + 1])
    shape = speed.shape
    position = np.add.accumulate(np.concatenate([np.broadcast_to(start.position, (1,) + shape[1:]),
                                                 layout.time_step * speed[:-1]]), axis=0)
    reached = np.logical_or.accumulate(position[1:] >= layout.goal, axis=0)
    finished = np.concatenate([np.broadcast_to(start.finished, (1,) + shape[1:]),
                               start.finished | (cars.present[:, None] & reached)])
    return Cars(position, speed, np.broadcast_to(cars.present[:, None], shape), finished)


class CandidateSafety:
    """:func:`braking_safety` of ``move(s, candidate)`` for the candidates of states s where each
    car plays one of M first actions, its *modes* (the :class:`Shield`'s: 0 the proposal, 1 full
    throttle, 2 brake, ``override % 3`` for the overrides 0, +1, -1), and whether the standing
    state at the end of the continuation is clearable.

    An exact decomposition, not an approximation: ``move`` is per car, so a car's continuation
    depends on its own state and first action only (M continuations per car,
    :func:`mode_continuations`), and the env's rule on a step (:func:`learn.mdp.dynamics.crosses`)
    is "some pair of cars breaks it", each pair's verdict computed from the two cars' windows only
    (:func:`learn.mdp.dynamics.broken_windows`). The verdict of each pair of cars in each pair of
    modes at each step, computed once, is then the verdict, on the same floats, of that pair in
    every candidate's stacked continuation: the same bits as :func:`braking_safety`
    (tests/test_shield_same.py checks both). Likewise a car's end position depends on its own mode
    only, so "i's drive passes j" (:func:`learn.mdp.clearing.passes`) is computed once per pair of
    modes.
    """

    def __init__(self, layout: Layout, cars: Cars, firsts: np.ndarray) -> None:
        """``cars`` (R, n) and the first actions ``firsts`` (R, M, n), clipped to [-1, 1]."""
        self.layout, self.pair = layout, np.arange(len(layout.pairs[0]))
        states = mode_continuations(layout, cars, firsts)
        shape = states.position.shape[:3]  # (horizon + 1, R, M modes)
        windows = Windows(*(f.reshape(shape + f.shape[1:]) for f in step_windows(layout, states)))
        state, q = broken_windows(layout, Windows(*(f[:, :, :, None] for f in windows)),
                                  Windows(*(f[:, :, None] for f in windows)))
        # the steps where it breaks, as bits: step k of the continuation is bit horizon - k, so that
        # the number of leading safe steps is horizon + 1 - the bit length (exact: horizon < 52)
        horizon, rest = shape[0] - 1, math.prod(shape[1:]) * shape[2]
        broken = np.zeros((rest, len(self.pair)), dtype=np.int64)  # (R * mode of a * mode of b, pair)
        np.bitwise_or.at(broken, (state % rest, q // layout.step_sections ** 2), 1 << (horizon - state // rest))
        self.broken = broken.reshape(shape[1:] + (shape[2], -1))
        last = Cars(*(f[-1] for f in states))
        self.moving = (on_road(last) & (last.speed > 0)).astype(np.int64)  # (R, M, n): bit 0, the last step
        self.end, self.end_road = last.position, on_road(last)  # (R, M, n): where each car stands at the end
        self._passes: np.ndarray | None = None

    def __call__(self, rows: np.ndarray, modes: np.ndarray) -> np.ndarray:
        """The safety of the candidates ``modes`` (T, C, n) of the states ``rows`` (T,), shape (T, C)."""
        a, b = self.layout.pairs
        at = rows[:, None, None]
        unsafe = (np.bitwise_or.reduce(self.broken[at, modes[..., a], modes[..., b], self.pair], axis=-1)
                  | np.bitwise_or.reduce(self.moving[at, modes, np.arange(modes.shape[-1])], axis=-1))
        return brake_horizon(self.layout) + 1 - np.frexp(unsafe)[1]

    def clearable(self, rows: np.ndarray, modes: np.ndarray) -> np.ndarray:
        """Whether the standing state at the end of each candidate's braking continuation is
        clearable (:mod:`learn.mdp.clearing`), shape (T, C)."""
        pairs = self.layout.ordered_pairs
        movers, standers = pairs.mover, pairs.stander
        if self._passes is None:  # (R, mode of the mover, mode of the stander, D)
            self._passes = passes(self.layout, self.end[:, :, None], self.end[:, None])
        at = rows[:, None, None]
        passing = self._passes[at, modes[..., movers], modes[..., standers], np.arange(len(movers))]
        return clearable(self.layout, passing, self.end_road[at, modes, np.arange(modes.shape[-1])])


class Shield:
    """:meth:`filter` a policy's actions (one state or a batch) so that live states stay so.

    A state is *live* when it is recoverable and the standing state that ends its braking
    continuation is clearable (:mod:`learn.mdp.clearing`); with ``progress=False`` recoverable is
    enough (the shield before clearing, kept to measure what progress brings). Candidates, in two
    stages: (1) one car changed, braked (-1) or at full throttle (+1); every car braked but one,
    which keeps its action; full brake; (2) the cars whose "all but me braked" candidate is live
    keep their actions together, the others brake (tried when two or more such cars exist). The
    chosen candidate is the safest (its braking continuation safe for the most steps: recoverable
    first), then live, then the closest to the proposal (L1 over the cars on the road), then the
    first in this order. The braking safety of all candidates comes from one
    :class:`CandidateSafety` of the state.
    """

    def __init__(self, layout: Layout, progress: bool = True) -> None:
        self.layout, self.progress = layout, progress
        self.horizon = brake_horizon(layout)
        n = layout.n_cars
        eye = np.eye(n, dtype=np.int8)
        # (3n + 1, n) overrides, -1 brake the car, +1 full throttle, 0 keep: one car braked, one car at
        # full throttle, all cars braked but one, full brake
        self.first = np.concatenate([-eye, eye, eye - 1, -np.ones((1, n), np.int8)])
        self.scale = 4.0 * n + 4  # > twice any change (at most 2 per car): safety, then live, then closeness

    def filter(self, cars: Cars, action: np.ndarray) -> Decision:
        n = self.layout.n_cars
        batch = np.shape(cars.position)[:-1]
        flat = Cars(*(np.reshape(f, (-1, n)) for f in cars))
        proposed = np.asarray(action, dtype=np.float32).reshape(-1, n)
        chosen, own = proposed.copy(), np.clip(proposed, -1, 1)
        proposals = CandidateSafety(self.layout, flat, own[:, None])  # first the proposals alone
        rows = np.arange(len(own))
        keep = np.zeros((len(own), 1, n), np.int8)
        safe = proposals(rows, keep)[:, 0] == self.horizon + 1
        live = safe.copy()
        if self.progress and safe.any():
            live[safe] = proposals.clearable(rows[safe], keep[safe])[:, 0]
        overridden = np.zeros(len(chosen), dtype=bool)
        todo = np.flatnonzero(~live)
        if len(todo):  # the candidates: each car keeps its proposal, goes full throttle or brakes
            sub, mine = Cars(*(f[todo] for f in flat)), own[todo]
            safety = CandidateSafety(self.layout, sub, np.stack([mine, np.ones_like(mine), -np.ones_like(mine)], 1))
            chosen[todo], safe[todo], live[todo] = self._alternatives(on_road(sub), mine, safety)
            overridden[todo] = True
        return Decision(chosen.reshape(np.shape(action)), overridden.reshape(batch), safe.reshape(batch),
                        live.reshape(batch))

    def _alternatives(self, road: np.ndarray, proposed: np.ndarray,
                      safety: CandidateSafety) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The chosen action, whether it is recoverable and whether it is live, for states whose
        proposal is not live (the states of ``safety``)."""
        chosen = np.full_like(proposed, -1.0)  # full brake, until something better is found
        best = np.full(len(proposed), -np.inf)  # (safety * 2 + live) * scale - change of the best so far
        recoverable = 2 * (self.horizon + 1) * self.scale - self.scale / 2

        def attempt(overrides: np.ndarray, rows: np.ndarray, useful: np.ndarray | bool = True) -> np.ndarray:
            """Try ``overrides`` (C, n) or (R, C, n) on ``rows`` where ``useful`` (R, C); return
            which were tried and are live (R, C)."""
            own = proposed[rows, None]
            candidates = np.where(overrides == -1, np.float32(-1), np.where(overrides == 1, np.float32(1), own))
            change = np.where(road[rows, None], np.abs(candidates - own), 0.0).sum(-1)
            tried = (change > 0) & useful  # a candidate that changes nothing is the proposal
            modes = np.broadcast_to(overrides % 3, candidates.shape)
            steps = safety(rows, modes)
            ok = tried & (steps == self.horizon + 1)
            if self.progress:
                ok &= safety.clearable(rows, modes)
            key = np.where(tried, (2 * steps + ok) * self.scale - change, -np.inf)
            top = key.argmax(-1)  # per row, its best candidate (ties: the first one)
            better = np.flatnonzero(key[np.arange(len(rows)), top] > best[rows])
            best[rows[better]] = key[better, top[better]]
            chosen[rows[better]] = candidates[better, top[better]]
            return ok

        n = road.shape[1]
        useful = np.ones((len(proposed), 3 * n + 1), dtype=bool)
        useful[:, 2 * n: 3 * n] = road  # "all braked but car j" for a car j off the road is full brake
        alone = attempt(self.first, np.arange(len(proposed)), useful)[:, 2 * n: 3 * n]  # i may go alone
        together = np.flatnonzero((alone & road).sum(-1) >= 2)
        if len(together):
            attempt(np.where(alone[together], 0, -1).astype(np.int8)[:, None], together)
        return chosen, best >= recoverable, best >= recoverable + self.scale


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
