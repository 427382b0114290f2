"""The shield's compiled decision (learn.mdp._shield_core, through learn.mdp.shield.Shield) against
the numpy definitions and the documented rule (docs/shield.md, "The decision"):

* its verdicts on candidates are ``braking_safety`` of the candidate's next state and the
  clearability of its braking end (``learn.mdp.clearing``), computed on stacked states;
* its decisions are those of the numpy reference (``learn.mdp.shield_reference.decide``: a plain
  re-statement of the rule, every candidate's next state through ``braking_safety`` and
  ``live``), liveness on and off;
* where the compiled core cannot be imported, the shield decides with that reference, says so
  once, and decides as the compiled one;
* without liveness it decides exactly as the first numpy implementation (a batch of candidate
  states through ``braking_safety``, main at 0c655ad): ``tests/data/shield_decisions.npz`` holds
  240 states and proposals made by :func:`decision_states` and that implementation's decisions
  on them (recorded 2026-12-18; the states are stored, so that a later change of the env's
  initial states leaves the test as it is)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from learn.mdp._shield_core import Core

from learn.mdp.clearing import clearable, passes
from learn.mdp.dynamics import Cars, move, on_road
from learn.mdp.env import LayeredTrafficEnv
from learn.mdp.layout import build_layout, default_layout
from learn.mdp.shield import Shield, compiled_core
from learn.mdp.shield_reference import NumpyCore, brake_horizon, braking, braking_safety, decide, recoverable

LAYOUT = default_layout()
RECORDED = Path(__file__).resolve().parent / "data" / "shield_decisions.npz"


def rollout_states(count: int, rng: np.random.Generator) -> Cars:
    """``count`` recoverable states (``learn.mdp.shield_reference.recoverable``) among the last 3 states of
    unshielded episodes from ``reset(seed=3000 + i)`` with random accelerations in [0, 1] (most end
    in a collision, so that the shield has to replace many proposals there)."""
    env, states = LayeredTrafficEnv(), []
    for i in range(count):
        env.reset(seed=3000 + i)
        episode = [env.cars]
        while True:
            _, _, terminated, truncated, _ = env.step(rng.uniform(0, 1, LAYOUT.n_cars).astype(np.float32))
            if terminated or truncated:
                break
            episode.append(env.cars)
        last = Cars(*(np.stack(f) for f in zip(*episode[-3:], strict=True)))
        states += [Cars(*(f[k] for f in last)) for k in np.flatnonzero(recoverable(LAYOUT, last))]
        if len(states) >= count:
            return Cars(*(np.stack(f) for f in zip(*states[:count], strict=True)))
    raise AssertionError(f"only {len(states)} recoverable states")


def crowded_states(count: int, rng: np.random.Generator) -> Cars:
    """Random states with cars close together (most not recoverable), some finished or standing."""
    n = LAYOUT.n_cars
    present = rng.random((count, n)) < 0.8
    finished = present & (rng.random((count, n)) < 0.1)
    position = rng.uniform(0, 1, (count, n)) * LAYOUT.goal * 0.95
    speed = np.where(rng.random((count, n)) < 0.15, 0.0, rng.uniform(0, LAYOUT.max_speed, (count, n)))
    return Cars(position, speed, present, finished)


def decision_states(seed: int = 13) -> tuple[Cars, np.ndarray]:
    """160 recoverable rollout states and 80 crowded ones, with proposals: a third full throttle, a third
    uniform in [-1.2, 1.2] (outside [-1, 1] too), a third random +-1."""
    rng = np.random.default_rng(seed)
    parts = rollout_states(160, rng), crowded_states(80, rng)
    cars = Cars(*(np.concatenate(f) for f in zip(*parts, strict=True)))
    count, n = cars.position.shape
    kind = np.arange(count) % 3
    proposed = np.where(kind[:, None] == 0, 1.0, np.where(kind[:, None] == 1, rng.uniform(-1.2, 1.2, (count, n)),
                                                          rng.choice([-1.0, 1.0], (count, n))))
    return cars, proposed.astype(np.float32)


def test_the_shield_decides_as_recorded():
    recorded = np.load(RECORDED)
    cars, proposed = Cars(*(recorded[f] for f in Cars._fields)), recorded["proposed"]
    decision = Shield(LAYOUT, liveness=False).filter(cars, proposed)
    assert np.array_equal(decision.action, recorded["action"])  # bit for bit
    assert np.array_equal(decision.overridden, recorded["overridden"])
    assert np.array_equal(decision.safe, recorded["safe"])
    replaced, safe = recorded["overridden"], recorded["safe"]
    assert (~replaced).sum() > 100 and (replaced & safe).sum() > 30 and (replaced & ~safe).sum() > 20
    for k in range(0, len(proposed), 37):  # one state at a time decides the same
        one = Shield(LAYOUT, liveness=False).filter(Cars(*(f[k] for f in cars)), proposed[k])
        assert np.array_equal(one.action, recorded["action"][k])


@pytest.mark.slow
def test_the_verdicts_on_candidates_are_the_definitions():
    """Safety and clearability of 6 random mode vectors per state (0 keep, 1 full throttle, 2
    brake) against the stacked continuation of each candidate."""
    cars, proposed = decision_states()
    own = np.clip(proposed, -1, 1)
    modes = np.random.default_rng(3).integers(0, 3, (len(own), 6, LAYOUT.n_cars))
    safety = np.zeros(modes.shape[:2], np.int_)
    clear = np.zeros(modes.shape[:2], np.uint8)
    Core(LAYOUT, brake_horizon(LAYOUT)).verdicts_of(cars.position, cars.speed, cars.present.view(np.uint8),
                                    cars.finished.view(np.uint8), own, modes, safety, clear)
    for c in range(modes.shape[1]):
        candidate = np.choose(modes[:, c], [own, np.ones_like(own), -np.ones_like(own)])
        expected = braking_safety(LAYOUT, move(LAYOUT, cars, candidate))
        assert np.array_equal(safety[:, c], expected) and len(np.unique(expected)) > 3
        end = Cars(*(f[-1] for f in braking(LAYOUT, move(LAYOUT, cars, candidate))))
        cleared = clearable(LAYOUT, passes(LAYOUT, end.position, end.position), on_road(end))
        assert np.array_equal(clear[:, c].astype(bool), cleared) and 0 < cleared.sum() < len(cleared)


@pytest.mark.slow
def test_the_decisions_follow_the_documented_rule():
    cars, proposed = decision_states(21)
    for liveness in (True, False):
        decision = Shield(LAYOUT, liveness).filter(cars, proposed)
        replaced = 0
        for k in range(len(proposed)):
            action, overridden, safe, alive = decide(LAYOUT, Cars(*(f[k] for f in cars)), proposed[k], liveness)
            assert np.array_equal(decision.action[k], action), (liveness, k)
            assert (decision.overridden[k], decision.safe[k], decision.live[k]) == (overridden, safe, alive)
            replaced += overridden
        assert 50 < replaced < 200


def test_the_decisions_follow_the_documented_rule_on_a_smaller_network():
    """models/traffic/four_way.yaml: 4 cars (the change is then summed in order, not pairwise),
    crowded random states and random proposals."""
    layout = build_layout(Path(__file__).resolve().parent.parent / "models/traffic/four_way.yaml")
    rng = np.random.default_rng(5)
    count, n = 300, layout.n_cars
    present = rng.random((count, n)) < 0.9
    cars = Cars(rng.uniform(0, 1, (count, n)) * layout.goal * 0.95, rng.uniform(0, layout.max_speed, (count, n)),
                present, present & (rng.random((count, n)) < 0.05))
    proposed = rng.uniform(-1.2, 1.2, (count, n)).astype(np.float32)
    for liveness in (True, False):
        decision = Shield(layout, liveness).filter(cars, proposed)
        for k in range(count):
            action, overridden, safe, alive = decide(layout, Cars(*(f[k] for f in cars)), proposed[k], liveness)
            assert np.array_equal(decision.action[k], action), (liveness, k)
            assert (decision.overridden[k], decision.safe[k], decision.live[k]) == (overridden, safe, alive)
        assert 20 < decision.overridden.sum() < count - 20


def test_without_the_compiled_core_the_shield_decides_in_numpy_as_compiled(monkeypatch):
    """``import learn.mdp._shield_core`` made to fail (as in a checkout that pip install has not
    built): the shield says so once and decides with the numpy reference, bit for bit as compiled."""
    recorded = np.load(RECORDED)
    cars, proposed = Cars(*(recorded[f] for f in Cars._fields)), recorded["proposed"]
    compiled = {liveness: Shield(LAYOUT, liveness).filter(cars, proposed) for liveness in (True, False)}
    monkeypatch.setitem(sys.modules, "learn.mdp._shield_core", None)
    compiled_core.cache_clear()
    try:
        with pytest.warns(UserWarning, match="compiled core is not available") as caught:
            shields = {liveness: Shield(LAYOUT, liveness) for liveness in (True, False)}
        assert len(caught) == 1 and all(isinstance(s.core, NumpyCore) for s in shields.values())  # said once
        for liveness, shield in shields.items():
            decision = shield.filter(cars, proposed)
            for mine, theirs in zip(decision, compiled[liveness], strict=True):
                assert np.array_equal(mine, theirs)  # bit for bit
            assert 20 < decision.overridden.sum() < len(proposed) - 100
        one = shields[False].filter(Cars(*(f[5] for f in cars)), proposed[5])  # one state, unbatched
        assert one.action.shape == (9,) and np.array_equal(one.action, recorded["action"][5])
    finally:
        compiled_core.cache_clear()
