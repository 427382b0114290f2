"""The runtime shield (learn.mdp.shield, docs/shield.md): from a recoverable initial state a shielded
episode never collides, whatever the policy, and from a live one every state stays live; the exact
validator (traffic.validate.check_motions, the specification's rules on the float trajectory as
rationals) confirms it on whole episodes; the unshielded policies do collide from the same states,
so the shield really intervenes; with liveness it stalls far less than without."""

from __future__ import annotations

from dataclasses import replace
from fractions import Fraction

import numpy as np
import pytest

from learn.algo.evaluate import run_episodes
from learn.mdp.dynamics import Cars, crosses, move, on_road
from learn.mdp.env import LayeredTrafficEnv
from learn.mdp.layout import default_layout
from learn.mdp.shield import Shield, ShieldedPolicy
from learn.mdp.shield_reference import brake_horizon, braking_safety, live, recoverable
from traffic.validate import check_motions

LAYOUT = default_layout()
TIE = Fraction(1, 10**9)
"""Gaps within this of e are ties that float64 cannot decide (docs/env.md)."""


def full_throttle(obs):
    return np.ones((len(obs), 9), np.float32)


def uniform(seed):
    rng = np.random.default_rng(seed)
    return lambda obs: rng.uniform(-1, 1, (len(obs), 9)).astype(np.float32)


def bang_bang(seed):
    rng = np.random.default_rng(seed)
    return lambda obs: rng.choice(np.float32([-1, 1]), (len(obs), 9))


@pytest.mark.parametrize("name, make, first", [("full throttle", lambda: full_throttle, 0),
                                               ("uniform", lambda: uniform(1), 100),
                                               ("bang-bang", lambda: bang_bang(2), 200)])
def test_no_shielded_collision_from_a_recoverable_state(name, make, first):
    """Same policy (same random actions) with and without the shield, from the same 40 states."""
    bare = run_episodes(make(), first, 40)
    shielded = run_episodes(make(), first, 40, shield=True)
    assert np.array_equal(bare.recoverable, shielded.recoverable) and bare.recoverable.mean() > 0.8
    assert (bare.collision & bare.recoverable).sum() >= 5, name  # the policy alone collides from such states
    assert not (shielded.collision & shielded.recoverable).any(), name
    assert shielded.overrides[bare.collision & bare.recoverable].min() >= 1  # the shield intervened there
    assert shielded.shield and not bare.shield and not bare.overrides.any()


def test_non_recoverable_states_exist_and_are_not_promised():
    """About 5 % of the initial states are not recoverable (some collide at step 1 whatever the policy)."""
    env = LayeredTrafficEnv()
    states = []
    for seed in range(60):
        env.reset(seed=seed)
        states.append(env.cars)
    cars = Cars(*(np.stack(f) for f in zip(*states, strict=True)))
    ok = recoverable(LAYOUT, cars)
    assert 0 < (~ok).sum() < 10
    assert not crosses(LAYOUT, cars)[ok].any()  # the first step of a recoverable state is safe, any action


def random_states(rng, count):
    """Random states with cars close together (many not recoverable), present cars 80 %."""
    present = rng.random((count, 9)) < 0.8
    position = rng.uniform(0, 1, (count, 9)) * LAYOUT.goal * 0.95
    speed = rng.uniform(0, LAYOUT.max_speed, (count, 9))
    return Cars(position, speed, present, np.zeros((count, 9), bool))


def test_full_brake_keeps_a_recoverable_state_recoverable():
    """The lemma behind the induction, on random states: the braking continuation of the next state
    is the rest of the current one's."""
    cars = random_states(np.random.default_rng(5), 3000)
    ok = recoverable(LAYOUT, cars)
    assert 100 < ok.sum() < 2900
    after = move(LAYOUT, Cars(*(f[ok] for f in cars)), -np.ones(9))
    assert recoverable(LAYOUT, after).all()
    safety = braking_safety(LAYOUT, cars)
    assert set(np.unique(safety)) <= set(range(brake_horizon(LAYOUT) + 2)) and len(np.unique(safety)) > 2


def test_full_brake_keeps_a_live_state_live():
    """The same lemma for liveness: the braking continuation of the next state ends where the
    current one's does."""
    cars = random_states(np.random.default_rng(5), 3000)
    ok = live(LAYOUT, cars)
    assert 100 < ok.sum() < recoverable(LAYOUT, cars).sum()  # some recoverable states are not live
    assert live(LAYOUT, move(LAYOUT, Cars(*(f[ok] for f in cars)), -np.ones(9))).all()


@pytest.mark.parametrize("liveness", [True, False])
def test_the_shield_keeps_a_safe_action_and_returns_a_safe_one(liveness):
    """Kept exactly when the next state is live (recoverable without liveness), and the next state is."""
    good = live if liveness else recoverable
    cars = random_states(np.random.default_rng(6), 1500)
    cars = Cars(*(f[good(LAYOUT, cars)] for f in cars))
    proposed = np.random.default_rng(7).uniform(-1, 1, cars.position.shape).astype(np.float32)
    decision = Shield(LAYOUT, liveness).filter(cars, proposed)
    kept = ~decision.overridden
    assert decision.safe.all() and decision.live.all() and kept.sum() > 100 and decision.overridden.sum() > 20
    assert np.array_equal(decision.action[kept], proposed[kept])  # bit for bit
    assert good(LAYOUT, move(LAYOUT, cars, decision.action)).all()
    assert not good(LAYOUT, move(LAYOUT, Cars(*(f[~kept] for f in cars)), proposed[~kept])).any()
    one = Shield(LAYOUT, liveness).filter(Cars(*(f[0] for f in cars)), proposed[0])  # one state, unbatched
    assert one.action.shape == (9,) and one.overridden.shape == () and np.array_equal(one.action, decision.action[0])


def test_liveness_ends_the_stalls_of_full_throttle():
    """Full throttle behind the shield, 40 states: without liveness most episodes end standing
    (cars stopped short of a merge node, waiting for each other); with it most succeed."""
    plain = run_episodes(full_throttle, 0, 40, shield=True, liveness=False)
    ahead = run_episodes(full_throttle, 0, 40, shield=True)
    assert not (ahead.collision & ahead.recoverable).any() and not (plain.collision & plain.recoverable).any()
    assert plain.stalled.sum() >= 15 and ahead.stalled.sum() <= 6
    assert ahead.success.sum() >= plain.success.sum() + 12 and ahead.live.mean() > 0.8


def test_the_shield_changes_as_little_as_it_can():
    """Car 2 stands 8.5 ahead of car 1 (speed 2) on P0; both at full throttle, car 1 would drive
    7.5 + 6.25 while braking, car 2 only 0.5 + 0.5: 0.75 apart. Braking car 1 alone suffices (10.5 and
    14.5): the shield brakes car 1 and lets car 2 go."""
    present = np.zeros(9, bool)
    present[[0, 1]] = True
    cars = Cars(np.array([5.5, 14.0] + [0.0] * 7), np.array([2.0, 0.0] + [0.0] * 7), present, np.zeros(9, bool))
    assert recoverable(LAYOUT, cars)
    decision = Shield(LAYOUT).filter(cars, np.ones(9, np.float32))
    assert bool(decision.overridden) and bool(decision.safe)
    assert decision.action[0] == -1 and decision.action[1] == 1


def motions(states: list[Cars]) -> dict[str, tuple]:
    """Each car's piecewise-linear motion over the episode, exactly (the floats as rationals)."""
    dt = Fraction(LAYOUT.time_step)
    out = {}
    for k in np.flatnonzero(on_road(states[0])):
        points, position = [], None
        for t, cars in enumerate(states):
            position = Fraction(float(cars.position[k]))
            points.append((t * dt, position))
            if cars.finished[k]:
                break
        out[LAYOUT.car_ids[k]] = tuple(points)
    return out


def violations(states: list[Cars]) -> list:
    """The exact validator on a whole episode, e lowered by TIE (ties are the floats' to decide)."""
    scenario = LAYOUT.scenario
    params = replace(scenario.params, security_distance=scenario.params.security_distance - TIE)
    return check_motions(replace(scenario, params=params), motions(states))


def play(seed: int, shielded: bool) -> tuple[list[Cars], dict]:
    env, guard = LayeredTrafficEnv(), Shield(LAYOUT)
    env.reset(seed=seed)
    states = [env.cars]
    while True:
        action = np.ones(9, np.float32)
        if shielded:
            decision = guard.filter(env.cars, action)
            assert bool(decision.safe) and bool(decision.live)  # the invariant: every next state live
            action = decision.action
        _, _, terminated, truncated, info = env.step(action)
        states.append(env.cars)
        if terminated or truncated:
            return states, info


INTERVENE = (1, 2, 4, 9, 10)
"""Initial states reset(seed=S), all live, where full throttle collides and the shield must
intervene (found by running the first 60 seeds; 2026-12-15)."""


@pytest.mark.parametrize("seed", INTERVENE)
def test_the_exact_validator_confirms_a_shielded_episode(seed):
    bare, info = play(seed, shielded=False)
    assert info["collision"] and violations(bare)  # the validator can fail: full throttle collides
    states, info = play(seed, shielded=True)
    assert not info["collision"] and violations(states) == []


def test_a_shielded_policy_decides_from_the_state():
    class Constant:
        def act(self, obs):
            assert obs.shape[-1] == LAYOUT.obs_size
            return np.ones(obs.shape[:-1] + (9,), np.float32)

    env = LayeredTrafficEnv()
    env.reset(seed=INTERVENE[0])
    controller = ShieldedPolicy(Constant(), LAYOUT)
    overridden = 0
    for _ in range(LAYOUT.episode_steps):
        decision = controller.decide(env.cars)
        overridden += int(decision.overridden)
        _, _, terminated, truncated, info = env.step(decision.action)
        assert not info["collision"]
        if terminated or truncated:
            break
    assert overridden > 0
