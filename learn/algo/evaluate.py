"""Evaluation of a policy (section 6): success rate with a Wilson interval, collisions, return, length.

:func:`run_episodes` plays a deterministic policy from the initial states ``reset(seed=S + i)``, i < N;
:func:`summarize` reduces the outcomes. A successful episode has return >= 2000 (appendix D), i.e.
the env's ``success`` flag. The ``learn eval`` command, which also runs the solver and the rule-based
baselines (``learn.algo.rules``) and compares them pairwise (``learn.algo.paired``), is ``learn.cli.evaluate``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from learn.mdp.rollout import rollout
from learn.mdp.shield_reference import live, recoverable
from learn.mdp.vector_env import LayeredTrafficVectorEnv
from learn.mdp.wrappers import wrapped

TEST_SEED = 2_000_000
"""Default first seed of ``learn eval``: states apart from training (random seeds < 2^31 are drawn for
training episodes) and from the evaluations during training (``Config.eval_seed`` = 1e6 onwards)."""


@dataclass(frozen=True)
class Outcomes:
    """Per episode: success, collision, return, length, stall (the step limit without success),
    whether the initial state is recoverable and whether it is live (``learn.mdp.shield_reference``),
    and the decisions the shield overrode (0 without a shield); arrays of the same length."""

    success: np.ndarray
    collision: np.ndarray
    returns: np.ndarray
    lengths: np.ndarray
    stalled: np.ndarray
    recoverable: np.ndarray
    live: np.ndarray
    overrides: np.ndarray
    shield: bool = False


@dataclass(frozen=True)
class Summary:
    episodes: int
    success_rate: float
    success_low: float
    success_high: float
    """95% Wilson score interval of the success rate."""
    collision_rate: float
    mean_return: float
    mean_length: float
    stall_rate: float
    """Episodes that reached the step limit without success (and so without collision)."""
    recoverable_rate: float
    """Initial states that are recoverable (learn.mdp.shield_reference): the shield's guarantee covers these."""
    collisions_from_recoverable: int
    """Collisions from recoverable initial states: 0 whenever ``shield`` (the guarantee)."""
    collision_from_recoverable_rate: float
    """``collisions_from_recoverable`` / the recoverable initial states (0 when none is): how often a
    controller collides where some controller need not (issue 24's bare target)."""
    live_rate: float
    """Initial states that are live (learn.mdp.shield_reference): some continuation finishes every car, and the
    shield keeps it so."""
    shield: bool
    override_rate: float | None
    """With the shield, the share of decisions (steps) it replaced; None without."""
    overrides_per_episode: float | None
    """With the shield, the decisions it replaced per episode; None without."""


def wilson_interval(successes: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (95% for the default z)."""
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    low = 0.0 if successes == 0 else max(0.0, centre - half)  # exactly 0 and 1, not 5.55e-17 off
    high = 1.0 if successes == n else min(1.0, centre + half)
    return round(low, 12), round(high, 12)


def summarize(outcomes: Outcomes) -> Summary:
    n = len(outcomes.success)
    wins = int(outcomes.success.sum())
    low, high = wilson_interval(wins, n)
    o = outcomes
    avoidable = int((o.collision & o.recoverable).sum())
    return Summary(n, wins / n, low, high, float(o.collision.mean()), float(o.returns.mean()), float(o.lengths.mean()),
                   float(o.stalled.mean()), float(o.recoverable.mean()), avoidable,
                   avoidable / max(1, int(o.recoverable.sum())),
                   float(o.live.mean()), o.shield, float(o.overrides.sum() / o.lengths.sum()) if o.shield else None,
                   float(o.overrides.sum() / n) if o.shield else None)


def run_episodes(policy: Callable[[np.ndarray], np.ndarray], first_seed: int, episodes: int,
                 scenario: str | None = None, *, shield: bool = False, features: bool = False,
                 liveness: bool = True) -> Outcomes:
    """Play ``policy`` (a batch of observations -> a batch of actions) once from each ``reset(seed=first_seed + i)``,
    through :class:`learn.mdp.shield.Shield` if ``shield`` (its ``liveness``).

    The episodes run side by side in :class:`LayeredTrafficVectorEnv`, whose sub-environment i is
    ``LayeredTraffic-v0`` reset with seed ``first_seed + i`` (:func:`learn.mdp.rollout.rollout`);
    ``features``: the observations with the per-car features (a policy trained with them sees them),
    the wrappers of :mod:`learn.mdp.wrappers`.
    """
    env = wrapped(LayeredTrafficVectorEnv(episodes, scenario=scenario), features, shield, liveness)
    obs, info = env.reset(seed=[first_seed + i for i in range(episodes)])
    layout, cars = env.unwrapped.layout, env.unwrapped.cars
    start_ok, start_live = recoverable(layout, cars), live(layout, cars)
    success, collision, stalled = (np.zeros(episodes, dtype=bool) for _ in range(3))
    returns, lengths, overrides = np.zeros(episodes), np.zeros(episodes, dtype=np.int64), np.zeros(episodes, np.int64)
    for t in rollout(env, policy, obs, info):
        running = t.running
        returns[running] += t.reward[running]
        lengths[running] += 1
        success |= running & t.next_info["success"]
        collision |= running & t.next_info["collision"]
        stalled |= running & t.truncated
        if shield:
            overrides[running] += t.next_info["shield"].overridden[running]
    return Outcomes(success, collision, returns, lengths, stalled, start_ok, start_live, overrides, shield)
