"""The shield's one-pass decision (learn.mdp.shield.CandidateSafety) decides exactly as the
implementation it replaced (a batch of candidate states through ``braking_safety``, main at
0c655ad): ``tests/data/shield_decisions.npz`` holds 240 states and proposals made by
:func:`decision_states` and that implementation's decisions on them (recorded 2026-12-18; the
states are stored, so that a later change of the env's initial states leaves the test as it is)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from learn.mdp.clearing import clearable, passes
from learn.mdp.dynamics import Cars, move, on_road
from learn.mdp.env import LayeredTrafficEnv
from learn.mdp.layout import default_layout
from learn.mdp.shield import CandidateSafety, Shield, braking, braking_safety, recoverable

LAYOUT = default_layout()
RECORDED = Path(__file__).resolve().parent / "data" / "shield_decisions.npz"


def rollout_states(count: int, rng: np.random.Generator) -> Cars:
    """``count`` recoverable states (``learn.mdp.shield.recoverable``) among the last 3 states of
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
    decision = Shield(LAYOUT, progress=False).filter(cars, proposed)
    assert np.array_equal(decision.action, recorded["action"])  # bit for bit
    assert np.array_equal(decision.overridden, recorded["overridden"])
    assert np.array_equal(decision.safe, recorded["safe"])
    replaced, safe = recorded["overridden"], recorded["safe"]
    assert (~replaced).sum() > 100 and (replaced & safe).sum() > 30 and (replaced & ~safe).sum() > 20
    for k in range(0, len(proposed), 37):  # one state at a time decides the same
        one = Shield(LAYOUT, progress=False).filter(Cars(*(f[k] for f in cars)), proposed[k])
        assert np.array_equal(one.action, recorded["action"][k])


def test_candidate_safety_is_braking_safety_of_the_candidate():
    """The per-car decomposition against the stacked states, on every state and 6 random mode
    vectors each (0 keep, 1 full throttle, 2 brake)."""
    cars, proposed = decision_states()
    own = np.clip(proposed, -1, 1)
    modes = np.random.default_rng(3).integers(0, 3, (6,) + own.shape)
    rows = np.arange(len(own))
    table = CandidateSafety(LAYOUT, cars, np.stack([own, np.ones_like(own), -np.ones_like(own)], 1))
    for m in modes:
        candidate = np.choose(m, [own, np.ones_like(own), -np.ones_like(own)])
        expected = braking_safety(LAYOUT, move(LAYOUT, cars, candidate))
        assert np.array_equal(table(rows, m[:, None])[:, 0], expected)
        assert len(np.unique(expected)) > 3
        end = Cars(*(f[-1] for f in braking(LAYOUT, move(LAYOUT, cars, candidate))))
        cleared = clearable(LAYOUT, passes(LAYOUT, end.position, end.position), on_road(end))
        assert np.array_equal(table.clearable(rows, m[:, None])[:, 0], cleared) and 0 < cleared.sum() < len(cleared)
