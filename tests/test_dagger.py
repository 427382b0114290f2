"""``learn dagger`` (learn/dagger.py, learn/cli/dagger.py): solver labels of visited states, aggregation,
resume, bad input.

One small real run (a scripted dataset of 30 instances, a tiny network, 2 rounds, 2 rollouts, the
states 6 steps before each failure and none sampled: 2 solver instances at 5 CPU-s, one solved in
about 2.2 CPU-s, one out of time) is shared by the tests; the resume test runs it again, killed in
the middle.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
import torch
from learn_data import TINY

from learn.algo.config import Config
from learn.algo.policy import load_torch_policy
from learn.cli import build_parser, main
from learn.cli.dagger import settings_of
from learn.dagger import GRID, Settings, _prepare_out, failure_step, rollout, solver_state, states_to_label
from learn.data.dataset_format import episode_path, load_dataset, read_episode, read_records
from learn.data.workers import RAY_CONNECT_SECONDS
from learn.mdp.dynamics import on_road
from learn.mdp.env import LayeredTrafficEnv

ROOT = Path(__file__).resolve().parent.parent


def _args(source: Path, out: Path, config: Path, **changes) -> list[str]:
    options = {"--rounds": 2, "--steps": 120, "--states": 2, "--before": "6", "--sample": 0, "--timeout": 5,
               "--workers": 2, "--eval-episodes": 6, "--config": config} | changes
    return ["dagger", "--dataset", str(source), "--out", str(out), "--no-progress",
            *[str(x) for kv in options.items() for x in kv]]


pytestmark = pytest.mark.xdist_group("dagger")  # the tests of its module fixture in one worker (docs/testing.md)


@pytest.fixture(scope="module")
def run(tmp_path_factory, scripted_data):
    base = tmp_path_factory.mktemp("dagger")
    source = scripted_data(30)
    config = base / "tiny.json"
    config.write_text(json.dumps(TINY | {"eval_interval": 120}))
    out = base / "out"
    assert main(_args(source, out, config)) == 0
    return source, out, config


def _solved_labels(out: Path) -> list[dict]:
    return [r for r in read_records(out / "round-001" / "labels") if r["status"] == "solved"]


@pytest.mark.slow
def test_labels_are_solver_episodes_of_visited_states_that_replay_with_success(run):
    source, out, _ = run
    labels = read_records(out / "round-001" / "labels")
    planned = json.loads((out / "round-001" / "rollouts.json").read_text())["planned"]
    assert len(labels) == len(planned) >= 1
    solved = _solved_labels(out)
    assert solved, [r["status"] for r in labels]
    policy, _ = load_torch_policy(out / "round-000" / "train")
    for record in solved:
        # The state is the one round 0's policy visits at that step from the rollout's reset seed
        # (on the grid of 1/GRID: at most 1/(2 GRID) away).
        env = LayeredTrafficEnv()
        obs, _ = env.reset(seed=record["seed"])
        for _ in range(record["step"]):
            obs, *_ = env.step(policy.act(obs))
        state, road = record["state"], on_road(env.cars)
        assert road.tolist() == state["present"]
        for key in ("position", "speed"):
            assert np.abs(getattr(env.cars, key)[road] - np.array(state[key])[road]).max() <= 0.5 / GRID + 1e-12
        # Its episode replays from that state, with the solver's success (+2000), observation for observation.
        episode = read_episode(episode_path(out / "data", record["index"]))
        assert np.abs(episode["observations"][0] - obs).max() <= 1e-3
        replay = LayeredTrafficEnv()
        obs, _ = replay.reset(options={"state": state})
        total = 0.0
        for t, action in enumerate(episode["actions"]):
            assert np.abs(obs - episode["observations"][t]).max() <= 1e-6
            obs, reward, terminated, truncated, info = replay.step(action)
            total += reward
        assert terminated and info["success"] and not info["collision"]
        assert total >= 2000 and len(episode["actions"]) == record["steps"]
    assert main(["dataset", "--verify", str(out / "data")]) == 0


@pytest.mark.slow
def test_aggregation_grows_the_dataset_by_exactly_the_labels(run):
    source, out, _ = run
    before, after = load_dataset(source), load_dataset(out / "data")
    solved = _solved_labels(out)
    assert after.episodes == before.episodes + len(solved)
    assert len(after) == len(before) + sum(r["steps"] for r in solved)
    for record in read_records(source):  # the source's episodes, unchanged, and nothing else of it moved
        if record["status"] == "solved":
            assert episode_path(out / "data", record["index"]).read_bytes() == \
                episode_path(source, record["index"]).read_bytes()
    trained = [json.loads((out / f"round-{r:03d}" / "trained.json").read_text()) for r in (0, 1)]
    assert [t["expert_transitions"] for t in trained] == [len(before), len(after)]
    summary = json.loads((out / "summary.json").read_text())
    assert [row["round"] for row in summary["rounds"]] == [0, 1]
    assert summary["rounds"][1]["labelled"] == len(solved)
    ev = summary["rounds"][1]["eval"]
    assert ev["episodes"] == 6 and ev["success_rate"] + ev["collision_rate"] + ev["stall_rate"] == pytest.approx(1)


def _without_seconds(path: Path) -> list[dict]:
    return [{k: v for k, v in r.items() if k not in ("seconds", "cpu_seconds")} for r in read_records(path)]


@pytest.mark.slow
def test_a_killed_run_continues_to_the_same_result(run, tmp_path):
    source, reference, config = run
    out = tmp_path / "out"
    command = [sys.executable, "-m", "learn.cli", *_args(source, out, config)]
    process = subprocess.Popen(command, cwd=ROOT, start_new_session=True, stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL)
    records = out / "round-001" / "labels" / "records.jsonl"
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and process.poll() is None:
        if records.exists() and records.read_bytes().count(b"\n") >= 1:
            break
        time.sleep(0.05)
    assert process.poll() is None, "the run ended before it could be killed"
    os.killpg(process.pid, signal.SIGKILL)  # the command and its solver workers, as a crash would
    process.wait()
    assert not (out / "round-001" / "aggregated.json").exists()
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    finished = subprocess.run(command, cwd=elsewhere, capture_output=True, text=True, timeout=600)
    assert finished.returncode == 0, finished.stderr
    assert _without_seconds(out / "data") == _without_seconds(reference / "data")
    for record in read_records(reference / "data"):
        if record["status"] == "solved":
            assert episode_path(out / "data", record["index"]).read_bytes() == \
                episode_path(reference / "data", record["index"]).read_bytes()
    for name in ("rollouts.json", "eval.json"):
        assert (out / "round-001" / name).read_text() == (reference / "round-001" / name).read_text()
    mine, theirs = (torch.load(d / "round-001" / "train" / "policy.pt", weights_only=True)["actor"]
                    for d in (out, reference))
    assert all(torch.equal(mine[k], theirs[k]) for k in theirs)


@pytest.mark.slow
def test_bad_input_exits_2(run, tmp_path, capsys):
    source, out, config = run
    file = tmp_path / "file"
    file.write_text("x")
    empty = tmp_path / "empty"
    empty.mkdir()
    cases = [
        (_args(tmp_path / "missing", tmp_path / "o1", config), "not a directory"),
        (_args(source, file, config), "not a directory"),
        (_args(source, out, config, **{"--states": 3}), "other parameters (states)"),
        (_args(source, source / "inside", config), "inside --dataset"),
        (_args(empty, tmp_path / "o2", config), "records.jsonl: no such file"),
    ]
    for argv, message in cases:
        assert main(argv) == 2, argv
        assert message in capsys.readouterr().err
    for flag, value in (("--before", "0"), ("--before", "two"), ("--steps", "0")):
        with pytest.raises(SystemExit) as exit_:
            main(_args(source, tmp_path / "o3", config, **{flag: value}))
        assert exit_.value.code == 2
    assert not (tmp_path / "o1").exists() and not (tmp_path / "o2" / "data").exists()


def _episode(outcome: str, speeds: list[float]) -> dict:
    """A rollout record whose states are one real initial state with all speeds set to ``speeds[t]``."""
    env = LayeredTrafficEnv()
    env.reset(seed=3)
    cars = env.cars
    return {"outcome": outcome, "steps": len(speeds), "seed": 7,
            "states": [{"present": cars.present.tolist(), "position": cars.position.tolist(),
                        "speed": np.where(cars.present, v, 0.0).tolist()} for v in speeds]}


def test_failure_states_and_sample():
    layout = LayeredTrafficEnv().layout
    assert failure_step(_episode("success", [1, 1])) is None
    assert failure_step(_episode("collision", [1, 1, 0, 0])) == 4  # the state the colliding step led to
    assert failure_step(_episode("stall", [1, 1, 0.5, 0, 0, 0])) == 3  # the final standstill starts at 3
    assert failure_step(_episode("stall", [1, 0, 0, 0.1])) == 4  # never all stopped at the end
    episodes = [_episode("collision", [1] * 10), _episode("stall", [1, 1, 1, 0, 0]), _episode("success", [1])]
    rng = np.random.default_rng(0)
    picked = states_to_label(episodes, (2, 5), 0, rng, layout)
    assert [(p["rollout"], p["step"], p["why"]) for p in picked] == [
        (0, 5, "collision-5"), (0, 8, "collision-2"), (1, 0, "stall-5"), (1, 1, "stall-2")]
    everything = states_to_label(episodes, (2,), 100, rng, layout)  # more samples than visited states: each state once
    assert [(p["rollout"], p["step"]) for p in everything] == [(i, t) for i, n in enumerate((10, 5, 1))
                                                                 for t in range(n)]
    assert everything[0]["state"] == episodes[0]["states"][0]  # a reset state is on the grid already


def test_a_visited_state_is_rounded_to_the_grid_the_solver_takes():
    layout = LayeredTrafficEnv().layout
    state = _episode("stall", [1])["states"][0]
    k = state["present"].index(True)
    state["position"][k] += 0.123456789  # a mid-episode float
    state["speed"][k] = 0.76698123
    rounded = solver_state(layout, state)
    assert rounded["position"][k] == pytest.approx(state["position"][k], abs=0.5 / GRID)
    assert rounded["speed"][k] == 0.767 and Fraction(repr(rounded["position"][k])).denominator <= GRID
    paths = [car.path for car in layout.scenario.cars]
    j, i = next((j, i) for j in range(len(paths)) for i in range(j) if paths[i] == paths[j]
                and state["present"][i] and state["present"][j])
    unsafe = dict(state, position=list(state["position"]))
    unsafe["position"][j] = unsafe["position"][i]  # two cars of one path at one place: not a state to label
    assert solver_state(layout, unsafe) is None


@pytest.mark.slow
def test_episodes_option_like_learn_dataset(run, tmp_path):
    """``--episodes first|greedy|slack`` (``--greedy`` the same as ``--episodes greedy``) reaches the
    run's config and the labels' config; a run made before the option reopens as it was."""
    source, out, config = run
    parse = build_parser("dagger").parse_args
    chosen = {flags: settings_of(parse(_args(source, tmp_path / "o", config) + list(flags))).episodes
              for flags in ((), ("--greedy",), ("--episodes", "slack"), ("--episodes", "greedy"))}
    assert list(chosen.values()) == ["first", "greedy", "slack", "greedy"]
    with pytest.raises(SystemExit) as exit_:
        parse(_args(source, tmp_path / "o", config, **{"--episodes": "best"}))
    assert exit_.value.code == 2
    assert json.loads((out / "config.json").read_text())["episodes"] == "first"
    assert json.loads((out / "round-001" / "labels" / "config.json").read_text())["episodes"] == "first"
    settings = settings_of(parse(_args(source, tmp_path / "old", config)))
    for greedy, ok in ((False, True), (True, False)):  # a config.json of before the option
        old = tmp_path / "old"
        old.mkdir(exist_ok=True)
        legacy = {k: v for k, v in settings.to_dict().items() if k != "episodes"} | {"greedy": greedy}
        (old / "config.json").write_text(json.dumps(legacy))
        if ok:
            _prepare_out(old, settings)
            assert json.loads((old / "config.json").read_text())["episodes"] == "first"
        else:
            with pytest.raises(ValueError, match=r"other parameters \(episodes\)"):
                _prepare_out(old, settings)


def test_rollouts_run_behind_the_shield_when_training_does():
    """reset(seed=1): full throttle collides alone (tests/test_shield.py, INTERVENE); behind the shield
    the rollout of the same policy does not."""
    class FullThrottle:
        def act(self, obs):
            return np.ones(9, np.float32)

    bare = rollout(FullThrottle(), 1, None, Config())
    shielded = rollout(FullThrottle(), 1, None, Config(shield=True))
    assert bare["outcome"] == "collision" and shielded["outcome"] != "collision"
    assert shielded["steps"] > bare["steps"] and shielded["states"][0] == bare["states"][0]


def test_a_ray_address_where_nothing_answers_exits_2_before_anything_is_written(tmp_path, capsys):
    with socket.socket() as probe:  # a port where nothing listens
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    (tmp_path / "source").mkdir()
    began = time.monotonic()
    assert main(["dagger", "--dataset", str(tmp_path / "source"), "--out", str(tmp_path / "out"), "--steps", "10",
                 "--ray", f"127.0.0.1:{port}", "--no-progress"]) == 2
    assert time.monotonic() - began < RAY_CONNECT_SECONDS + 5
    assert f"learn dagger: error: Ray address 127.0.0.1:{port}: no Ray server answers" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_a_run_whose_training_config_predates_a_field_reopens_with_the_field_at_its_default(tmp_path):
    """A config.json written before a Config field existed (here ``free_throttle``) is the same run;
    one that set the field otherwise is not."""
    train = Config(algo="bc", dataset=str(tmp_path / "data")).to_dict()
    settings = Settings(str(tmp_path / "source"), 2, 10, (5,), 0, 1.0, "1/100", "first", 0, 4, 3_000_000, None, train)
    for stored, ok in (({k: v for k, v in train.items() if k != "free_throttle"}, True), (train | {"free_throttle":
                                                                                                  True}, False)):
        out = tmp_path / f"run-{ok}"
        out.mkdir()
        (out / "config.json").write_text(json.dumps(settings.to_dict() | {"train": stored}))
        if ok:
            _prepare_out(out, settings)
        else:
            with pytest.raises(ValueError, match=r"other parameters \(train\)"):
                _prepare_out(out, settings)
