"""Slack episodes (docs/dataset.md, "Slack episodes"): valid, at the first model's horizon, with
gaps at least as large; `learn dataset --episodes slack` verifies and is recorded in config.json."""

from __future__ import annotations

import json

import numpy as np
import pytest

from learn import cli
from learn.data.dataset import generate
from learn.data.solver import MARGIN, robust_resolve, solve_state
from learn.mdp.dynamics import min_gap
from learn.mdp.env import LayeredTrafficEnv
from learn.mdp.initial import sample_instance
from learn.mdp.layout import default_layout
from traffic.solve import solve

LAYOUT = default_layout()
SEED = 5
"""Dataset seed 5: its first two instances are solved with slack episodes in 5 and 2 s (66-67
steps; 2026-12-18, 2 cores beside another job)."""


def smallest_gap(seed: int, actions: np.ndarray) -> float:
    """The env's smallest gap over the states from step 2 on (steps 0 and 1 are fixed)."""
    env = LayeredTrafficEnv()
    env.reset(seed=seed)
    gaps = []
    for action in actions:
        env.step(action)
        gaps.append(float(min_gap(LAYOUT, env.cars)))
    return min(gaps[1:])


@pytest.mark.slow
def test_slack_episode_keeps_the_horizon_and_widens_the_smallest_gap():
    seed = 0  # a quick instance (tests/test_solver_episodes.py)
    state, _ = sample_instance(LAYOUT, np.random.default_rng(seed))
    first = solve_state(state, timeout=60.0, layout=LAYOUT)
    slack = solve_state(state, timeout=60.0, layout=LAYOUT, episodes="slack")  # validated, replayed in the env
    assert first.status == slack.status == "solved"
    assert len(slack.episode) == len(first.episode)
    wide, narrow = smallest_gap(seed, slack.episode.actions), smallest_gap(seed, first.episode.actions)
    assert wide >= narrow and wide > LAYOUT.security_distance + float(MARGIN) + 0.1


def test_unknown_episodes_are_refused():
    state, _ = sample_instance(LAYOUT, np.random.default_rng(0))
    scenario = state.to_scenario(LAYOUT)
    solution = solve(scenario, timeout=60.0, margin=MARGIN)
    with pytest.raises(ValueError, match="expected one of first, greedy, slack"):
        robust_resolve(scenario, solution, LAYOUT, MARGIN, 60.0, episodes="best")
    with pytest.raises(ValueError, match="expected one of first, greedy, slack"):
        generate("unused", 1, episodes="best", progress=False)


def test_greedy_is_an_alias_of_episodes_greedy():
    parser = cli.build_parser("dataset")
    assert parser.parse_args(["dataset", "--greedy"]).episodes == "greedy"
    assert parser.parse_args(["dataset"]).episodes == "first"
    assert parser.parse_args(["dataset", "--episodes", "slack"]).episodes == "slack"
    with pytest.raises(SystemExit) as usage:
        parser.parse_args(["dataset", "--episodes", "best"])
    assert usage.value.code == 2


@pytest.mark.slow
def test_slack_dataset_verifies_and_does_not_resume_with_other_episodes(tmp_path, capsys):
    out = str(tmp_path / "slack")
    command = ["dataset", "--instances", "2", "--out", out, "--seed", str(SEED), "--timeout", "120", "--no-progress"]
    assert cli.main([*command, "--episodes", "slack"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["solved"] == 2
    assert json.loads((tmp_path / "slack" / "config.json").read_text())["episodes"] == "slack"
    assert cli.main(["dataset", "--verify", out]) == 0
    assert json.loads(capsys.readouterr().out)["episodes"] == 2
    for other in (["--episodes", "first"], ["--greedy"], []):
        assert cli.main([*command, *other]) == 2
        assert "other parameters (episodes)" in capsys.readouterr().err
