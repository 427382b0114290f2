"""``learn eval`` and ``learn play`` on an exported .npz as well as a run directory, with ``--shield``
(issue 13, points 3 and 6); bad policy files exit 2 without a traceback."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from learn_data import learn, tiny_config

from learn.algo.export import NumpyPolicy, export_policy
from learn.algo.train import Trainer

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def run(tmp_path_factory, scripted_data):
    root = tmp_path_factory.mktemp("shield-cli")
    data = scripted_data(20)
    Trainer(tiny_config(dataset=str(data), steps=40, eval_interval=40, eval_episodes=2, seed=3),
            root / "run").train(progress=False)
    export_policy(root / "run", root / "policy.npz")
    return root / "run", root / "policy.npz"


def test_eval_reads_an_exported_policy_with_the_same_json(run, capsys):
    directory, npz = run
    rc, out, _ = learn(capsys, "eval", str(directory), "--episodes", "6", "--seed", "40", "--json")
    assert rc == 0
    from_run = json.loads(out)
    rc, out, _ = learn(capsys, "eval", str(npz), "--episodes", "6", "--seed", "40", "--json")
    assert rc == 0
    from_npz = json.loads(out)
    assert from_npz.keys() == from_run.keys() and from_npz["policy"].keys() == from_run["policy"].keys()
    assert (from_npz["algo"], from_npz["seed"], from_npz["shield"]) == ("td3bc", 3, False)
    for key in ("success_rate", "collision_rate", "stall_rate", "recoverable_rate", "mean_length"):
        assert from_npz["policy"][key] == from_run["policy"][key], key
    assert abs(from_npz["policy"]["mean_return"] - from_run["policy"]["mean_return"]) < 1e-3
    assert from_npz["policy"]["override_rate"] is None and from_npz["solver"] is None


@pytest.mark.parametrize("which", [0, 1])
def test_eval_with_the_shield(run, capsys, which):
    rc, out, _ = learn(capsys, "eval", str(run[which]), "--episodes", "8", "--seed", "0", "--shield", "--json")
    assert rc == 0
    report = json.loads(out)
    s = report["policy"]
    assert report["shield"] and s["shield"] and 0 < s["override_rate"] <= 1
    assert s["collisions_from_recoverable"] == 0
    assert s["collision_rate"] <= 1 - s["recoverable_rate"] + 1e-12
    rc, out, _ = learn(capsys, "eval", str(run[which]), "--episodes", "8", "--seed", "0", "--shield")
    assert rc == 0 and "policy + shield" in out and "collisions from recoverable initial states 0" in out


@pytest.mark.slow
def test_play_an_exported_policy_with_the_shield(run, tmp_path, capsys):
    out = tmp_path / "e.gif"
    rc, text, _ = learn(capsys, "play", str(run[1]), "--seed", "1", "--shield", "-o", str(out))
    assert rc == 0 and out.stat().st_size > 1000 and "with the shield" in text and "collision" not in text


def test_the_exported_runner_reports_its_shapes(run):
    policy = NumpyPolicy(run[1])
    assert (policy.obs_dim, policy.act_dim) == (720, 9) and policy.meta["config"]["seed"] == 3


def _bad_files(tmp_path: Path, npz: Path) -> dict[str, Path]:
    files = {"text": tmp_path / "text.npz", "missing": tmp_path / "missing.npz", "no-std": tmp_path / "no-std.npz",
             "narrow": tmp_path / "narrow.npz", "misfit": tmp_path / "misfit.npz"}
    files["text"].write_text("not a zip\n")
    with np.load(npz) as z:
        arrays = dict(z)
    np.savez(files["no-std"], **{k: v for k, v in arrays.items() if k != "std"})
    np.savez(files["narrow"], **(arrays | {"mean": arrays["mean"][:100], "std": arrays["std"][:100],
                                          "w0": arrays["w0"][:100]}))
    np.savez(files["misfit"], **(arrays | {"b0": arrays["b0"][:3]}))
    return files


@pytest.mark.parametrize("kind, message", [("text", "not a policy written by `learn export`"),
                                           ("missing", "not a policy written by `learn export`"),
                                           ("no-std", "not a policy written by `learn export`"),
                                           ("narrow", "a policy of 100 observations"),
                                           ("misfit", "layer w0/b0 does not fit")])
def test_bad_policy_files_exit_2(run, tmp_path, capsys, kind, message):
    path = _bad_files(tmp_path, run[1])[kind]
    for command in (["eval", str(path), "--episodes", "2"], ["play", str(path), "-o", str(tmp_path / "x.gif")]):
        rc, _, err = learn(capsys, *command)
        assert rc == 2 and str(path) in err and message in err, (command, err)


def test_an_exported_policy_runs_on_its_own_scenario(run, capsys):
    rc, _, err = learn(capsys, "--scenario", "models/traffic/grid.yaml", "eval", str(run[1]), "--episodes", "2")
    assert rc == 2 and "runs on its own scenario" in err
    rc, _, _ = learn(capsys, "--scenario", str(ROOT / "models/traffic/paper.yaml"), "eval", str(run[1]),
                     "--episodes", "2")
    assert rc == 0
