"""Pictures of runs: ``learn plot`` (curves across seeds) and ``learn play`` (an episode as .gif/.html)."""

from __future__ import annotations

import pytest
from learn_data import tiny_config
from PIL import Image

from learn.algo import plot
from learn.algo.train import Trainer
from learn.cli import main

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("train_outputs")]  # behind three trainings (docs/testing.md)


@pytest.fixture(scope="module")
def runs(tmp_path_factory, scripted_data):
    root = tmp_path_factory.mktemp("runs")
    data = scripted_data(30)
    out = []
    for algo, seed in (("td3bc", 0), ("td3bc", 1), ("td3", 0)):
        config = tiny_config(algo=algo, seed=seed, dataset=str(data) if algo == "td3bc" else None, steps=60,
                             eval_interval=20, start_steps=20)
        Trainer(config, root / f"{algo}-{seed}").train(progress=False)
        out.append(root / f"{algo}-{seed}")
    return out


def _cli(argv):
    try:
        return main(argv)
    except SystemExit as exc:  # a usage error
        return exc.code


def test_plot_several_runs_and_seeds(runs, tmp_path):
    assert _cli(["plot", *map(str, runs), "-o", str(tmp_path / "curve.png")]) == 0
    with Image.open(tmp_path / "curve.png") as image:
        assert image.size[0] > 300
    groups = {plot.read_run(r)[0].algo for r in runs}
    assert groups == {"td3", "td3bc"}
    assert plot.solver_rate_of([plot.read_run(r)[0] for r in runs]) is not None  # the dataset's solve_rate


def test_plot_bad_input_exits_2(runs, tmp_path, capsys):
    assert _cli(["plot", str(tmp_path), "-o", str(tmp_path / "c.png")]) == 2
    assert "config.json: not the config of a `learn train` run" in capsys.readouterr().err
    assert _cli(["plot", str(runs[0]), "-o", str(tmp_path / "c.txt")]) == 2


@pytest.mark.parametrize("suffix", [".gif", ".html"])
def test_play_writes_an_episode(runs, tmp_path, suffix, capsys):
    out = tmp_path / f"episode{suffix}"
    assert _cli(["play", str(runs[0]), "--seed", "3", "-o", str(out)]) == 0
    assert "after" in capsys.readouterr().out
    if suffix == ".gif":
        with Image.open(out) as image:
            assert image.n_frames >= 2
    else:
        assert out.read_text().startswith("<!DOCTYPE html>") and "data:image/gif;base64," in out.read_text()


def test_play_bad_input_exits_2(runs, tmp_path):
    assert _cli(["play", str(runs[0]), "-o", str(tmp_path / "e.mp4")]) == 2
    assert _cli(["play", str(tmp_path), "-o", str(tmp_path / "e.gif")]) == 2


def test_experiment_and_eval_flags_bad_input_exit_2(runs, tmp_path, capsys):
    assert _cli(["experiment", "--out", str(tmp_path / "e"), "--steps", "0"]) == 2
    assert _cli(["experiment", "--out", str(tmp_path / "e"), "--alpha", "-1"]) == 2
    assert "argument --alpha: -1: expected a finite number above 0" in capsys.readouterr().err
    for alpha in ("inf", "nan", "1e999"):  # a fuzzer found --alpha inf accepted (exit 0)
        assert _cli(["experiment", "--out", str(tmp_path / "e"), "--alpha", alpha]) == 2
        assert "expected a finite number above 0" in capsys.readouterr().err
    assert _cli(["experiment", "--out", str(tmp_path / "e"), "--dataset", str(tmp_path / "no")]) == 2
    assert _cli(["eval", str(runs[0]), "--solver", "--workers", "0"]) == 2
    assert "expected a whole number of at least 1" in capsys.readouterr().err
