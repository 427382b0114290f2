"""A runtime safety shield between a policy and the MDP (issue 13, point 3; docs/shield.md).

A state is *recoverable* when the continuation "every car on the road brakes as hard as allowed
(action -1) until it stands or finishes" breaks no rule at any instant: the env's own continuous
rule (:func:`learn.mdp.dynamics.crosses`) holds on each of its steps, computed by the env's own
:func:`learn.mdp.dynamics.move`, and after ``horizon`` = ceil(max_speed / speed_step_down) steps
every car on the road stands (a standing, collision-free state stays so forever). It is *live*
when, in addition, the standing state that ends that continuation is clearable: its cars can
leave one at a time (:mod:`learn.mdp.clearing`). These definitions, in numpy, and the decision
rule written plainly are :mod:`learn.mdp.shield_reference`; the shield computes the verdicts for
all its candidates at once, compiled (:class:`Shield`).

:meth:`Shield.filter` keeps the policy's action a when the next state ``move(s, a)`` is live;
otherwise it tries alternatives (one car braked or at full throttle; all cars braked but one;
full brake; the cars that may go alone going together) and takes the safest (recoverable first,
else the one whose braking continuation stays safe for the most steps), then live, then the
closest to a (L1 over the cars on the road). ``Shield(liveness=False)`` asks for recoverable only.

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

import functools
import warnings
from typing import NamedTuple, Protocol

import numpy as np

from learn.mdp.dynamics import Cars, flat_arrays
from learn.mdp.features import observation
from learn.mdp.layout import Layout
from learn.mdp.shield_reference import NumpyCore, brake_horizon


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
    (with ``Shield(liveness=False)``: the same as ``safe``)."""


class Shield:
    """:meth:`filter` a policy's actions (one state or a batch) so that live states stay so.

    A state is *live* when it is recoverable and the standing state that ends its braking
    continuation is clearable (:mod:`learn.mdp.clearing`); with ``liveness=False`` recoverable is
    enough (the shield before clearing, kept to measure what liveness brings). Candidates, in two
    stages: (1) one car changed, braked (-1) or at full throttle (+1), car by car; every car braked
    but one, which keeps its action; full brake; (2) the cars whose "all but me braked" candidate
    is live keep their actions together, the others brake (tried when two or more such cars
    exist). The chosen candidate is the safest (its braking continuation safe for the most steps:
    recoverable first), then live, then the closest to the proposal (L1 over the cars on the road,
    summed in float32), then the first in this order.

    The decision is compiled (``learn.mdp._shield_core``, imported when the first shield is made):
    in every candidate each car plays one of 3 first actions (its own, +1, -1) and ``move`` is per
    car, so each car has 3 braking continuations; the env's rule on a step is "some pair of cars
    breaks it", each pair's verdict from the two cars' windows only; a car's end position depends
    on its own first action only. So the verdicts of the 36 pairs x 3 x 3 first actions x 6 steps
    and the drives of the 72 ordered pairs x 3 x 3 are computed once per state (those of the
    proposal alone first, the rest only when it is not live), each with the numpy definitions'
    float operations, and each candidate is a look-up (tests/test_shield_core.py). Where the
    extension is not built, the shield decides with :class:`learn.mdp.shield_reference.NumpyCore`
    (the same decisions, slower) and says so once (a ``UserWarning``).
    """

    def __init__(self, layout: Layout, liveness: bool = True) -> None:
        self.layout, self.liveness = layout, liveness
        core = compiled_core()
        self.core = NumpyCore(layout) if core is None else core(layout, brake_horizon(layout))

    def filter(self, cars: Cars, action: np.ndarray) -> Decision:
        n = self.layout.n_cars
        batch = np.shape(cars.position)[:-1]
        position, speed, present, finished = flat_arrays(cars, n)
        proposed = np.ascontiguousarray(np.reshape(action, (-1, n)), np.float32)
        chosen = np.empty_like(proposed)
        overridden, safe, live_ = (np.zeros(len(proposed), np.uint8) for _ in range(3))
        self.core.decide(position, speed, present, finished, proposed, self.liveness, chosen, overridden, safe, live_)
        return Decision(chosen.reshape(np.shape(action)), *(f.view(np.bool_).reshape(batch)
                                                            for f in (overridden, safe, live_)))


@functools.cache
def compiled_core() -> type | None:
    """The compiled core's class (``learn.mdp._shield_core.Core``), or None, with one warning,
    when the extension cannot be imported (a checkout that ``pip install`` has not built)."""
    try:
        from learn.mdp._shield_core import Core
    except ImportError as e:
        warnings.warn(f"the runtime shield's compiled core is not available ({e}): the shield decides with its "
                      "numpy reference (learn.mdp.shield_reference), the same decisions, much slower; "
                      "`pip install -e .` builds it (docs/shield.md)", stacklevel=3)
        return None
    return Core


class StatePolicy(Protocol):
    def act(self, obs: np.ndarray) -> np.ndarray: ...


class ShieldedPolicy:
    """A policy of observations made a controller of states: observe (with the optional features
    when the policy was trained with them: its ``features`` attribute), act, shield."""

    def __init__(self, policy: StatePolicy, layout: Layout) -> None:
        self.policy, self.layout, self.shield = policy, layout, Shield(layout)
        self.features = bool(getattr(policy, "features", False))

    def decide(self, cars: Cars) -> Decision:
        return self.shield.filter(cars, self.policy.act(observation(self.layout, cars, self.features)))
