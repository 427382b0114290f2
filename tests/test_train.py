"""The training loop (learn.algo.train): exact resume, Ctrl-C, logs, command line."""

from __future__ import annotations

import csv
import json
import signal

import numpy as np
import pytest
import torch
from learn_data import tiny_config

from learn.algo import evaluate
from learn.algo.config import Config
from learn.algo.train import Trainer
from learn.cli import main
from learn.mdp.dynamics import move
from learn.mdp.shield import Shield
from learn.mdp.shield_reference import live

STEPS = 120  # its half ends on an evaluation (every 60 steps, tests/learn_data.py): the rows agree


@pytest.fixture(scope="module")
def data(scripted_data):
    return scripted_data(30)


def _state(trainer: Trainer) -> dict:
    return {"agent": trainer.agent.state_dict(), "buffer": trainer.buffer.state_dict(),
            "rng": trainer.rng.bit_generator.state, "step": trainer.step, "episodes": trainer.episodes,
            "obs": trainer.obs, "rows": [{k: v for k, v in r.items() if k != "seconds"} for r in trainer.rows]}


def _assert_same(a, b, path="state"):
    if isinstance(a, dict):
        assert a.keys() == b.keys(), path
        for k in a:
            _assert_same(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, list | tuple):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _assert_same(x, y, f"{path}[{i}]")
    elif isinstance(a, torch.Tensor):
        assert torch.equal(a, b), path
    elif isinstance(a, np.ndarray):
        assert np.array_equal(a, b), path
    else:
        assert a == b, path


@pytest.mark.slow
@pytest.mark.parametrize("algo, options", [
    ("td3bc", {}), ("td3", {}), ("td3bc", {"bc_mask": True}), ("td3bc", {"bc_on": "expert"}),
    ("td3bc", {"expert_share": 0.5}), ("td3bc", {"features": True, "bc_mask": True}), ("td3", {"features": True}),
    ("td3", {"shield": True}),
])
def test_resume_continues_the_same_run(algo, options, data, tmp_path):
    config = tiny_config(algo=algo, dataset=str(data) if algo == "td3bc" else None, steps=STEPS, start_steps=50,
                         **options)
    whole = Trainer(config, tmp_path / "whole")
    assert whole.train(progress=False) == "finished"
    half = Trainer(config.replace(steps=STEPS // 2), tmp_path / "half")
    assert half.train(progress=False) == "finished"
    resumed = Trainer.resume(tmp_path / "half", steps=STEPS)
    assert resumed.step == STEPS // 2
    assert resumed.train(progress=False) == "finished"
    _assert_same(_state(whole), _state(resumed))


@pytest.mark.slow
def test_ctrl_c_mid_episode_leaves_a_checkpoint_that_resumes_exactly(data, tmp_path, monkeypatch):
    config = tiny_config(dataset=str(data), steps=STEPS)
    whole = Trainer(config, tmp_path / "whole")
    whole.train(progress=False)

    original = Trainer._env_step
    seen = {"episode_len": None}

    def interrupt_at_97(self):
        ended = original(self)
        if self.step == 96:  # the step being taken is the 97th
            signal.raise_signal(signal.SIGINT)
            seen["episode_len"] = len(self.episode_actions)
        return ended

    monkeypatch.setattr(Trainer, "_env_step", interrupt_at_97)
    cut = Trainer(config, tmp_path / "cut")
    before = signal.getsignal(signal.SIGINT)  # the default, or SIG_IGN in a background job
    assert cut.train(progress=False) == "interrupted"
    assert cut.step == 97 and seen["episode_len"] > 0  # stopped in the middle of an episode
    assert signal.getsignal(signal.SIGINT) is before  # the handler is given back
    monkeypatch.setattr(Trainer, "_env_step", original)
    resumed = Trainer.resume(tmp_path / "cut")
    assert resumed.step == 97 and len(resumed.episode_actions) == seen["episode_len"]
    resumed.train(progress=False)
    _assert_same(_state(whole), _state(resumed))


def test_a_shielded_run_executes_and_stores_the_shields_decisions(tmp_path):
    """Uniformly random actions (start_steps) behind the shield: the buffer stores the action the
    env executed, the shield's decision on the random proposal, and from a live state the next one
    is live."""
    trainer = Trainer(tiny_config(algo="td3", steps=300, start_steps=300, shield=True), tmp_path)
    layout = trainer.env.unwrapped.layout
    shield, replaced = Shield(layout), 0
    for _ in range(300):
        before, state = trainer.env.unwrapped.cars, trainer.rng.bit_generator.state
        proposal = trainer._action(trainer.obs)
        trainer.rng.bit_generator.state = state  # _env_step draws the same proposal again
        trainer._env_step()
        stored = trainer.buffer.data["act"][trainer.buffer.ptr - 1]
        decision = shield.filter(before, proposal)
        assert np.array_equal(stored, decision.action)
        replaced += bool(decision.overridden)
        if live(layout, before):
            assert live(layout, move(layout, before, stored))
    assert replaced > 20 and trainer.episodes >= 1


@pytest.mark.slow
def test_run_directory_contents(data, tmp_path):
    config = tiny_config(dataset=str(data), steps=130)
    Trainer(config, tmp_path).train(progress=False)
    assert Config.from_json(tmp_path / "config.json") == config
    assert {"torch", "numpy", "gymnasium", "git_commit"} <= json.loads((tmp_path / "versions.json").read_text()).keys()
    with open(tmp_path / "eval.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [int(r["step"]) for r in rows] == [60, 120, 130]  # every eval_interval, and at the end
    assert all(0 <= float(r["success_rate"]) <= 1 for r in rows)
    assert list((tmp_path / "tb").glob("events.out.tfevents.*"))
    assert not list(tmp_path.glob(".*.tmp"))  # atomic writes leave no temporary files


@pytest.mark.slow
def test_cli_train_options_reach_the_config(data, tmp_path, capsys):
    run = tmp_path / "run"
    argv = ["train", "--dataset", str(data), "--steps", "20", "--out", str(run), "--eval-interval", "20",
            "--eval-episodes", "2", "--no-progress", "--bc-mask", "--bc-on", "expert", "--expert-share", "0.25",
            "--features"]
    assert main(argv) == 0
    config = Config.from_json(run / "config.json")
    assert (config.bc_mask, config.bc_on, config.expert_share, config.features) == (True, "expert", 0.25, True)
    assert main(["eval", str(run), "--episodes", "4", "--json"]) == 0  # eval sees the 765 numbers
    assert json.loads(capsys.readouterr().out.split("\n", 1)[1])["policy"]["episodes"] == 4


@pytest.mark.slow
def test_cli_train_then_eval(data, tmp_path, capsys):
    run = tmp_path / "run"
    argv = ["train", "--algo", "td3bc", "--dataset", str(data), "--steps", "80", "--seed", "3", "--out", str(run),
            "--eval-interval", "40", "--eval-episodes", "4", "--no-progress"]
    assert main(argv) == 0
    assert "finished at step 80" in capsys.readouterr().out
    assert main(argv) == 2
    assert "--resume" in capsys.readouterr().err
    assert main(["train", "--resume", "--out", str(run), "--steps", "100", "--no-progress"]) == 0
    assert Config.from_json(run / "config.json").steps == 100
    assert "finished at step 100" in capsys.readouterr().out
    assert main(["eval", str(run), "--episodes", "10", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["policy"]["episodes"] == 10 and report["algo"] == "td3bc" and report["solver"] is None
    assert main(["eval", str(run), "--episodes", "10"]) == 0
    assert "success" in capsys.readouterr().out


@pytest.mark.parametrize("argv, message", [
    (["--algo", "td3bc", "--steps", "10"], "needs --dataset"),
    (["--algo", "td3bc", "--dataset", "/nonexistent", "--steps", "10"], "not a directory"),
    (["--algo", "td3"], "--steps N is required for a new run"),
    (["--algo", "td3", "--steps", "10", "--device", "tpu"], "--device tpu: not a torch device"),
    (["--resume", "--steps", "10"], "no checkpoint to resume"),
    (["--resume", "--algo", "td3"], "accepts --steps and --device"),
    (["--algo", "td3", "--steps", "10", "--device", "cuda:7"], "no CUDA device"),
    (["--algo", "td3", "--steps", "10", "--bc-mask"], "algo td3bc"),
    (["--algo", "td3", "--steps", "10", "--expert-share", "0.5"], "needs a dataset"),
])
def test_cli_train_bad_input_exits_2(argv, message, tmp_path, capsys):
    if "cuda" in " ".join(argv) and torch.cuda.is_available():
        pytest.skip("a CUDA device is present")
    assert main(["train", "--out", str(tmp_path / "run"), "--no-progress", *argv]) == 2
    assert message in capsys.readouterr().err


def test_cli_eval_bad_input_exits_2(tmp_path, capsys):
    assert main(["eval", str(tmp_path)]) == 2
    assert "no such file" in capsys.readouterr().err
    (tmp_path / "policy.pt").write_bytes(b"junk")
    assert main(["eval", str(tmp_path)]) == 2
    assert "not a policy file" in capsys.readouterr().err


def test_wilson_interval():
    assert evaluate.wilson_interval(0, 10) == pytest.approx((0.0, 0.27753), abs=1e-4)
    assert evaluate.wilson_interval(5, 10) == pytest.approx((0.23659, 0.76341), abs=1e-4)
    assert evaluate.wilson_interval(10, 10) == pytest.approx((0.72247, 1.0), abs=1e-4)


def test_evaluation_uses_the_same_initial_states_as_the_env():
    import gymnasium as gym

    env = gym.make("LayeredTraffic-v0")
    outcomes = evaluate.run_episodes(lambda obs: np.ones((len(obs), 9), np.float32), 500, 8)
    for i in range(8):
        env.reset(seed=500 + i)
        total, length = 0.0, 0
        while True:
            _, r, term, trunc, info = env.step(np.ones(9, np.float32))
            total, length = total + r, length + 1
            if term or trunc:
                break
        assert (outcomes.success[i], outcomes.lengths[i]) == (info["success"], length)
        assert outcomes.returns[i] == pytest.approx(total)
