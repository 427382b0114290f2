"""The per-car network's inputs (learn.mdp.pairwise): the numpy definition against a direct
computation pair by pair from the rules of section 2 (``pair_gaps`` of explicit continuations), and
the compiled core (learn.mdp._pairwise_core) against the numpy definition, bit for bit, on the states
of random-action episodes and on random states, for both distributions."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from learn_data import learn
from test_observe_core import episode_states, random_states

from learn.algo.export import NumpyPolicy, torch_actor
from learn.algo.pairwise import PairwiseActor
from learn.algo.policy import load_torch_policy
from learn.mdp import features as F
from learn.mdp import pairwise as W
from learn.mdp.clearing import passes
from learn.mdp.dynamics import Cars, move, observe, on_road, pair_gaps
from learn.mdp.env import LayeredTrafficEnv
from learn.mdp.features import GAP_SCALE, decode
from learn.mdp.layout import resolve_layout
from learn.mdp.shield_reference import brake_horizon


def continued(layout, cars: Cars, actions: list[float]) -> list[Cars]:
    """The states after each of ``actions``, every car playing it."""
    states = []
    for action in actions:
        cars = move(layout, cars, np.full(np.shape(cars.position), action))
        states.append(cars)
    return states


def direct(layout, cars: Cars) -> tuple[np.ndarray, np.ndarray]:
    """One state's inputs, pair by pair, from the module docstring."""
    n, scale, longest = layout.n_cars, GAP_SCALE * layout.security_distance, layout.goal.max()
    road = on_road(cars)
    own = np.zeros((n, W.OWN))
    pair = np.zeros((n, n, W.PAIR))
    a, b = layout.pairs
    brake = [-1.0] * brake_horizon(layout)
    for i in range(n):
        if road[i]:
            own[i] = 1, (layout.goal[i] - cars.position[i]) / longest, cars.speed[i] / layout.max_speed, \
                cars.position[i] / layout.goal[i]
        for j in range(n):
            if i == j or not (road[i] and road[j]):
                continue
            p = int(np.nonzero((a == min(i, j)) & (b == max(i, j)))[0][0])

            def gap(x: Cars, y: Cars, i: int = i, j: int = j, p: int = p) -> float:  # car i as in x, j as in y
                return float((pair_gaps(layout, x, y) if i < j else pair_gaps(layout, y, x))[p])

            gaps, every = [gap(cars, cars)], []
            for ai, aj in W.COMBOS:
                along = [gap(x, y) for x, y in zip(continued(layout, cars, [ai] + brake),
                                                    continued(layout, cars, [aj] + brake), strict=True)]
                gaps += [along[0], min(along)]
                every += along
            full = continued(layout, cars, [1.0] * max(W.FULL))
            gaps += [gap(full[k - 1], full[k - 1]) for k in W.FULL]
            end = continued(layout, cars, [-1.0] + brake)[-1]
            t = layout.ordered_pairs
            ij, ji = (int(np.nonzero((t.mover == x) & (t.stander == y))[0][0]) for x, y in ((i, j), (j, i)))
            still = bool(on_road(end)[i] and on_road(end)[j])
            now, later = passes(layout, cars.position, cars.position), passes(layout, end.position, end.position)
            waits = [now[ij], now[ji], later[ij] and still, later[ji] and still]
            related = np.isfinite(gaps + every).any() or any(waits)
            clip = lambda g, s: np.clip(g, -s, s) / s  # noqa: E731
            pair[i, j] = [related, cars.speed[j] / layout.max_speed, (layout.goal[j] - cars.position[j]) / longest,
                          i < j, clip(gaps[0], scale), clip(gaps[0], 4 * scale)] + [
                              clip(g, scale) for g in gaps[1:]] + waits
    return own.astype(np.float32), pair.astype(np.float32)


@pytest.mark.parametrize("scenario", [None, "coordination"])
def test_the_inputs_are_the_gaps_of_the_continuations_pair_by_pair(scenario):
    env = LayeredTrafficEnv(scenario)
    layout, rng = env.layout, np.random.default_rng(5)
    cars = episode_states(env, 2, rng)
    own, pair = W.pairwise_inputs(layout, cars)
    for s in rng.choice(len(cars.position), 12, replace=False):
        expected = direct(layout, Cars(*(f[s] for f in cars)))
        assert np.array_equal(own[s], expected[0]) and np.array_equal(pair[s], expected[1])
    assert pair[..., 0].any() and (pair[..., 6:16] < 1).any() and pair[..., 16:].any()  # gaps within the scale, waits


@pytest.mark.parametrize("scenario", [None, "coordination"])
def test_compiled_inputs_are_the_numpy_ones_bit_for_bit(scenario):
    env = LayeredTrafficEnv(scenario)
    layout, rng = env.layout, np.random.default_rng(12)
    F.observation(layout, Cars(*(f[:1] for f in random_states(layout, 1, rng))), True)  # its own per-layout core
    core = W._compiled_core(layout)
    assert core is not None and hasattr(core, "inputs")  # built by `make`
    for cars in (episode_states(env, 30, rng), random_states(layout, 2000, rng)):
        obs = observe(layout, cars)
        got, expected = W.from_observation(layout, obs), W.pairwise_inputs(layout, decode(layout, obs))
        for g, e in zip(got, expected, strict=True):
            assert g.dtype == e.dtype == np.float32 and g.shape == e.shape
            assert np.array_equal(g.view(np.uint32), e.view(np.uint32))
        one = W.from_observation(layout, obs[7])
        assert np.array_equal(one[0], expected[0][7]) and np.array_equal(one[1], expected[1][7])
    with pytest.raises(ValueError, match="expected at least"):
        W.from_observation(layout, obs[:, :10])


def test_the_network_decides_each_car_with_the_same_weights():
    """Cars that see the same numbers get the same action, whichever their slot: the per-car
    network permutes its outputs with the cars (the car-order input aside, which is set alike)."""
    layout = resolve_layout(None)
    torch.manual_seed(0)
    actor = PairwiseActor(layout, (8,), (8,))
    rng = np.random.default_rng(1)
    own = torch.as_tensor(rng.uniform(0, 1, (3, layout.n_cars, W.OWN)), dtype=torch.float32)
    pair = torch.as_tensor(rng.uniform(-1, 1, (3, layout.n_cars, layout.n_cars, W.PAIR)), dtype=torch.float32)
    pair[..., 0] = torch.as_tensor(rng.uniform(size=pair.shape[:-1]) < 0.5, dtype=torch.float32)
    order = torch.as_tensor(rng.permutation(layout.n_cars))
    with torch.no_grad():
        out = actor.pooled(own, pair)
        permuted = actor.pooled(own[:, order], pair[:, order][:, :, order])
        pair[..., 0] = 0  # no related pair: each car from its own numbers alone
        alone = actor.pooled(own, pair)
    assert torch.allclose(permuted, out[:, order], atol=1e-6)
    assert torch.allclose(alone, actor.head(torch.cat([own, torch.zeros(3, layout.n_cars, 16)], -1))[..., 0])


@pytest.mark.slow
def test_a_tiny_pairwise_run_exports_the_same_network_and_continues(tmp_path, capsys):
    out = tmp_path / "d"
    argv = ("--distribution", "coordination", "distil", "--out", str(out), "--rounds", "1", "--episodes", "3",
            "--updates", "4", "--eval-episodes", "2", "--network", "pairwise", "--no-progress")
    rc, stdout, _ = learn(capsys, *argv)
    assert rc == 0 and json.loads(stdout)["rounds"][0]["bare"]["episodes"] == 2
    rc, _, _ = learn(capsys, "export", str(out), "-o", str(tmp_path / "p.npz"))
    assert rc == 0
    exported = NumpyPolicy(tmp_path / "p.npz")
    assert exported.network == "pairwise" and exported.obs_dim == 40 and exported.act_dim == 4
    layout = resolve_layout("coordination")
    obs = observe(layout, random_states(layout, 64, np.random.default_rng(3)))
    with torch.no_grad():
        torch_out = load_torch_policy(out)[0].act(obs)
        again = torch_actor(exported)(torch.as_tensor(obs)).numpy()
    assert np.allclose(exported.act(obs), torch_out, atol=1e-5) and np.array_equal(again, torch_out)
    assert exported.act(obs[5]).shape == (4,)
    with np.load(tmp_path / "p.npz") as z:
        arrays = dict(z)
    np.savez(tmp_path / "misfit.npz", **(arrays | {"eb0": arrays["eb0"][:3]}))
    np.savez(tmp_path / "kind.npz", **(arrays | {"network": np.array("transformer")}))
    for name, message in (("misfit", "layer e0/eb0 does not fit"), ("kind", "expected mlp or pairwise")):
        rc, _, err = learn(capsys, "eval", str(tmp_path / f"{name}.npz"), "--episodes", "1")
        assert rc == 2 and message in err, err
    rc, stdout, _ = learn(capsys, "--distribution", "coordination", "eval", str(tmp_path / "p.npz"), "--episodes",
                          "2", "--shield", "--json")
    assert rc == 0 and json.loads(stdout)["policy"]["episodes"] == 2
    rc, stdout, _ = learn(capsys, *argv[:4], str(tmp_path / "e"), *argv[5:], "--start", str(tmp_path / "p.npz"))
    assert rc == 0
    rc, _, err = learn(capsys, *argv[:4], str(tmp_path / "f"), *argv[5:-3], "--start", str(tmp_path / "p.npz"),
                       "--no-progress")
    assert rc == 2 and "a pairwise network" in err and "this run trains a mlp network" in err


def test_the_shipped_per_car_network_runs_on_the_papers_cars():
    policy = NumpyPolicy("models/policies/pairwise.npz")
    layout = resolve_layout(None)
    assert policy.network == "pairwise" and (policy.obs_dim, policy.act_dim) == (layout.obs_size, layout.n_cars)
    obs = observe(layout, random_states(layout, 20, np.random.default_rng(4)))
    action = policy.act(obs)
    assert action.shape == (20, layout.n_cars) and np.abs(action).max() <= 1
    with torch.no_grad():
        assert np.allclose(torch_actor(policy)(torch.as_tensor(obs)).numpy(), action, atol=1e-5)
