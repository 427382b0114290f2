"""Named initial-state distributions (learn.mdp.distributions, issue 24 point 3): the paper's is the
default and unchanged, the others draw safe states, and a run keeps the distribution it was trained on."""

from __future__ import annotations

import json

import numpy as np
import pytest
from learn_data import learn, tiny_config

from learn.algo.train import Trainer
from learn.mdp.distributions import DISTRIBUTIONS
from learn.mdp.env import LayeredTrafficEnv
from learn.mdp.initial import InitialState, sample_initial_state
from learn.mdp.layout import distribution_layout, resolve_layout

PAPER_STATES = {  # drawn before distributions existed (commit f16e69b): the default must keep them
    0: ([1, 1, 1, 0, 1, 0, 0, 1, 1], [10.7, 23.8, 96.0, 0.0, 70.2, 0.0, 0.0, 89.6, 94.7],
        [0.5, 0.0, 0.5, 0.0, 0.3, 0.0, 0.0, 0.4, 0.3]),
    123456: ([1, 1, 1, 1, 1, 1, 1, 1, 1], [55.4, 67.8, 78.5, 17.2, 25.7, 91.9, 46.7, 66.8, 70.2],
             [0.0, 0.7, 0.5, 0.0, 0.9, 0.8, 0.7, 0.0, 0.9]),
}


@pytest.mark.parametrize("spec", [None, "paper"])
def test_the_paper_distribution_draws_the_states_it_always_drew(spec):
    for seed, (present, position, speed) in PAPER_STATES.items():
        state = sample_initial_state(resolve_layout(spec), np.random.default_rng(seed))
        assert state.present.astype(int).tolist() == present
        assert state.position.tolist() == position and state.speed.tolist() == speed


@pytest.mark.parametrize("name", [n for n in DISTRIBUTIONS if n != "paper"])
def test_every_distribution_draws_safe_states_of_its_sampling(name):
    layout = distribution_layout(name)
    env = LayeredTrafficEnv(name)
    sampling = DISTRIBUTIONS[name].sampling
    for seed in range(3):
        _, info = env.reset(seed=seed)
        state = InitialState(env.cars.present, env.cars.position, env.cars.speed)
        InitialState.coerce(layout, state)  # raises on a collision at t = 0
        if sampling.presence == 1:
            assert state.present.all()
        assert np.all(state.position < float(sampling.reach) * layout.goal.max() + 1e-9)


@pytest.mark.slow
def test_a_run_records_its_distribution_and_eval_uses_it(tmp_path, scripted_data, capsys):
    run = tmp_path / "run"
    Trainer(tiny_config(dataset=str(scripted_data(20)), steps=20, eval_interval=20, eval_episodes=2,
                        scenario="paper-full"), run).train(progress=False)
    assert json.loads((run / "config.json").read_text())["scenario"] == "paper-full"
    rc, out, _ = learn(capsys, "eval", str(run), "--episodes", "3", "--json")
    assert rc == 0 and json.loads(out)["scenario"] == "paper-full"
    rc, out, _ = learn(capsys, "--distribution", "paper-dense", "eval", str(run), "--episodes", "3", "--json")
    assert rc == 0 and json.loads(out)["scenario"] == "paper-dense"  # the same network: told otherwise
    rc, _, err = learn(capsys, "--distribution", "four-way-dense", "eval", str(run), "--episodes", "3")
    assert rc == 2 and "--distribution four-way-dense" in err and "runs on its own scenario" in err
    rc, _, err = learn(capsys, "--distribution", "nowhere", "eval", str(run))
    assert rc == 2 and "invalid choice" in err


def test_scenario_stays_a_file_and_an_unknown_distribution_is_bad_input(tmp_path, capsys):
    rc, _, err = learn(capsys, "--scenario", str(tmp_path.name), "env")  # no "/", no ".yaml": still a file
    assert rc == 2 and "cannot read the file" in err
    with pytest.raises(ValueError, match="unknown distribution 'nowhere'"):
        resolve_layout("nowhere")
