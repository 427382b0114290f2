"""Issue 12, learn: bad files and arguments exit 2 naming the file, exit 70 for a bug, checkpoints by
time, resume from any directory, progress lines, defaults in --help, honest frames and plots."""

from __future__ import annotations

import csv
import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from learn_data import learn, tiny_config

from learn import cli
from learn.algo import plot
from learn.algo.config import Config
from learn.algo.evaluate import wilson_interval
from learn.algo.train import CHECKPOINT_FILE, Trainer
from learn.cli import env as env_command
from learn.data.dataset import config_of
from learn.data.dataset_format import DatasetError, episode_path, load_dataset
from learn.mdp.dynamics import Cars
from learn.mdp.layout import default_layout
from learn.mdp.render import RED, draw, too_close
from swa.console import Progress

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def data(scripted_data):
    return scripted_data(20)


@pytest.fixture(scope="module")
def run(data, tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "run"
    Trainer(tiny_config(dataset=str(data), steps=40, eval_interval=40, eval_episodes=4), out).train(progress=False)
    return out


def _copy(data: Path, tmp_path: Path) -> Path:
    copy = tmp_path / "copy"
    shutil.copytree(data, copy)
    return copy


@pytest.mark.parametrize("content", [b"", b"PK\x03\x04 truncated", None])
def test_truncated_or_empty_episode_is_named(data, tmp_path, capsys, content):
    copy = _copy(data, tmp_path)
    path = next((copy / "episodes").glob("*.npz"))
    whole = path.read_bytes()
    path.write_bytes(whole[: len(whole) // 2] if content is None else content)
    with pytest.raises(DatasetError, match=re.escape(str(path)) + ": not a readable .npz"):
        load_dataset(copy)
    rc, _, err = learn(capsys, "dataset", "--verify", str(copy))
    assert rc == 2 and str(path) in err
    rc, _, err = learn(capsys, "train", "--algo", "td3bc", "--dataset", str(copy), "--steps", "10",
                       "--out", str(tmp_path / "r"), "--no-progress")
    assert rc == 2 and str(path) in err


def test_missing_episode_file_of_a_solved_record(data, tmp_path, capsys):
    copy = _copy(data, tmp_path)
    solved = next(json.loads(line) for line in (copy / "records.jsonl").read_text().splitlines()
                  if json.loads(line)["status"] == "solved")
    episode_path(copy, solved["index"]).unlink()
    rc, _, err = learn(capsys, "train", "--algo", "td3bc", "--dataset", str(copy), "--steps", "10",
                       "--out", str(tmp_path / "r"), "--no-progress")
    assert rc == 2 and f"{episode_path(copy, solved['index'])}: missing (record {solved['index']}" in err


def test_corrupted_checkpoint_is_named_on_resume(run, tmp_path, capsys):
    copy = tmp_path / "run"
    shutil.copytree(run, copy)
    whole = (copy / CHECKPOINT_FILE).read_bytes()
    for broken in (whole[: len(whole) // 3], b""):
        (copy / CHECKPOINT_FILE).write_bytes(broken)
        rc, _, err = learn(capsys, "train", "--resume", "--out", str(copy), "--steps", "50", "--no-progress")
        assert rc == 2 and f"{copy / CHECKPOINT_FILE}: not a readable checkpoint" in err


@pytest.mark.parametrize("argv", [["render", "--seed", "-1", "-o", "x.png"], ["rollout", "--seed", "-3"],
                                  ["play", "RUN", "--seed", "-1", "-o", "x.gif"], ["eval", "RUN", "--seed", "-2"],
                                  ["train", "--out", "R", "--seed", "-1", "--steps", "5"],
                                  ["dataset", "--seed", "-1", "--instances", "1", "--out", "D"],
                                  ["rollout", "--episodes", "0"], ["eval", "RUN", "--episodes", "0"]])
def test_negative_seeds_and_counts_are_usage_errors(capsys, argv):
    rc, _, err = learn(capsys, *argv)
    assert rc == 2 and "expected a" in err


def test_device_that_torch_does_not_know(tmp_path, capsys):
    rc, _, err = learn(capsys, "train", "--algo", "td3", "--steps", "5", "--device", "tpu", "--out", str(tmp_path))
    assert rc == 2 and "--device tpu: not a torch device" in err
    rc, _, err = learn(capsys, "experiment", "--out", str(tmp_path / "e"), "--device", "tpu")
    assert rc == 2 and "--device tpu: not a torch device" in err


def test_garbled_eval_csv_is_named_with_its_line(run, tmp_path, capsys):
    copy = tmp_path / "run"
    shutil.copytree(run, copy)
    rows = (copy / "eval.csv").read_text().splitlines()
    for garbled in ([rows[0].replace("success_rate", "sucess_rate"), *rows[1:]], [rows[0], "40,x,y"],
                    [rows[0], rows[1].replace(rows[1].split(",")[2], "7", 1)]):
        (copy / "eval.csv").write_text("\n".join(garbled) + "\n")
        rc, _, err = learn(capsys, "plot", str(copy), "-o", str(tmp_path / "c.png"))
        assert rc == 2 and f"{copy / 'eval.csv'}:2: expected" in err


def test_solver_rate_must_be_a_rate(run, tmp_path, capsys):
    rc, _, err = learn(capsys, "plot", str(run), "--solver-rate", "5", "-o", str(tmp_path / "c.png"))
    assert rc == 2 and "expected a rate in [0, 1]" in err
    assert learn(capsys, "plot", str(run), "--solver-rate", "0.7", "-o", str(tmp_path / "c.png"))[0] == 0


@pytest.mark.parametrize("argv", [["render", "-o", "{f}/x.png"], ["plot", "{run}", "-o", "{f}/c.png"],
                                  ["play", "{run}", "-o", "{f}/e.gif"], ["export", "{run}", "-o", "{f}/p.npz"],
                                  ["train", "--algo", "td3", "--steps", "5", "--out", "{f}/run"],
                                  ["dataset", "--instances", "1", "--out", "{f}/d"],
                                  ["experiment", "--out", "{f}/e"]])
def test_output_under_a_regular_file(run, tmp_path, capsys, argv):
    f = tmp_path / "file"
    f.write_text("not a directory")
    rc, _, err = learn(capsys, *(a.format(f=f, run=run) for a in argv))
    assert rc == 2 and str(f) in err


def test_scenario_option_must_match_the_run(run, capsys):
    rc, _, err = learn(capsys, "--scenario", "models/traffic/grid.yaml", "eval", str(run), "--episodes", "2")
    assert rc == 2 and "was trained on" in err and "models/traffic/paper.yaml" in err
    rc, _, err = learn(capsys, "--scenario", "models/traffic/grid.yaml", "play", str(run), "-o", "x.gif")
    assert rc == 2 and "was trained on" in err
    rc, _, _ = learn(capsys, "--scenario", str(ROOT / "models/traffic/paper.yaml"), "eval", str(run), "--episodes", "2")
    assert rc == 0


def test_wilson_bounds_are_exact_at_the_ends():
    assert wilson_interval(0, 50)[0] == 0.0 and wilson_interval(50, 50)[1] == 1.0
    low, high = wilson_interval(0, 7)
    assert low == 0.0 and 0 < high < 1 and repr(high) == repr(round(high, 12))


def test_checkpoints_by_time_and_at_the_end(data, tmp_path, monkeypatch):
    assert Config().checkpoint_seconds == 600 and Config().checkpoint_interval is None
    saves = []
    original = Trainer.save
    monkeypatch.setattr(Trainer, "save", lambda self: (saves.append(self.step), original(self)))
    Trainer(tiny_config(dataset=str(data), steps=30, checkpoint_interval=None, checkpoint_seconds=3600),
            tmp_path / "slow").train(progress=False)
    assert saves == [30]  # only the final one
    saves.clear()
    Trainer(tiny_config(dataset=str(data), steps=30, checkpoint_interval=None, checkpoint_seconds=1e-9),
            tmp_path / "fast").train(progress=False)
    assert saves == list(range(1, 31))  # the clock is always due: every step, and the end


@pytest.mark.slow
def test_resume_from_another_directory(data, tmp_path, capsys, monkeypatch):
    (tmp_path / "a").mkdir()
    shutil.copytree(data, tmp_path / "a" / "data")
    monkeypatch.chdir(tmp_path / "a")
    rc, _, _ = learn(capsys, "train", "--algo", "td3bc", "--dataset", "data", "--steps", "30", "--out", "run",
                     "--eval-interval", "30", "--eval-episodes", "2", "--no-progress")
    assert rc == 0 and Config.from_json(Path("run/config.json")).dataset == str(tmp_path / "a" / "data")
    monkeypatch.chdir(tmp_path)
    rc, out, _ = learn(capsys, "train", "--resume", "--out", "a/run", "--steps", "40", "--no-progress")
    assert rc == 0 and "finished at step 40" in out


def test_bare_train_needs_steps(tmp_path, capsys):
    rc, _, err = learn(capsys, "train", "--algo", "td3", "--out", str(tmp_path / "r"))
    assert rc == 2 and "--steps N is required" in err
    (tmp_path / "c.json").write_text(json.dumps({"steps": 20, "algo": "td3", "start_steps": 5}))
    rc, _, _ = learn(capsys, "train", "--config", str(tmp_path / "c.json"), "--out", str(tmp_path / "r"),
                     "--eval-interval", "20", "--eval-episodes", "2", "--no-progress")
    assert rc == 0


@pytest.mark.parametrize("command, default", [("eval", "(default: 200)"), ("dataset", "(default: 60.0)"),
                                              ("experiment", "(default: 20000)"), ("render", "(default: 0)"),
                                              ("train", "default 600")])
def test_help_shows_defaults(capsys, command, default):
    rc, out, _ = learn(capsys, command, "--help")
    assert rc == 0 and default in out.replace("\n", " ").replace("  ", " ")


def test_internal_error_exits_70(capsys, monkeypatch):
    monkeypatch.setattr(env_command, "describe", lambda scenario: 1 / 0)
    rc = cli.main(["env"])
    assert rc == 70 and "learn: internal error (a bug" in capsys.readouterr().err


class _Terminal:
    def __init__(self):
        self.text = ""

    def write(self, text):
        self.text += text

    def flush(self):
        pass

    def isatty(self):
        return True


def test_progress_live_on_a_terminal_plain_in_a_log(monkeypatch):
    tty = _Terminal()
    line = Progress("job", total=4, unit="items", stream=tty)
    for k in range(1, 5):
        line.update(k, force=True)
    line.close()
    assert tty.text.count("\r") >= 4 and "\n" not in tty.text and "job: 4/4 items (100%)" in tty.text
    monkeypatch.setenv("LAYERED_PROGRESS_SECONDS", "0")
    log = _Terminal()
    log.isatty = lambda: False
    line = Progress("job", total=4, unit="items", stream=log)
    for k in range(1, 5):
        line.update(k, "note")
    line.close()
    assert "\r" not in log.text and log.text.splitlines()[0].startswith("job: 1/4 items (25%), note, 0:00")
    assert len(log.text.splitlines()) == 5
    quiet = _Terminal()
    quiet.isatty = lambda: False
    monkeypatch.setenv("LAYERED_PROGRESS_SECONDS", "3600")
    line = Progress("job", stream=quiet)
    line.update(1)
    line.close()
    assert quiet.text == ""  # a short job in a log prints nothing


@pytest.mark.slow
def test_experiment_prints_progress(data, tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("LAYERED_PROGRESS_SECONDS", "0")
    rc, out, err = learn(capsys, "experiment", "--out", str(tmp_path / "e"), "--dataset", str(data), "--steps", "40",
                         "--seeds", "1", "--jobs", "2", "--eval-interval", "20", "--eval-episodes", "2",
                         "--test-episodes", "3", "--start-steps", "10")
    assert rc == 0, err
    assert "\r" not in err, [line for line in err.split("\n") if "\r" in line][:3]
    assert "learn experiment: runs: 0/2 finished" in err and "learn experiment: runs: 2/2" in err
    assert "testing each policy" in err
    log = (tmp_path / "e" / "runs" / "td3-seed0.log").read_text()
    assert "\r" not in log and "learn train td3 seed 0: " in log  # the run's own progress lines


@pytest.mark.slow
def test_dataset_and_solver_progress_lines(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("LAYERED_PROGRESS_SECONDS", "0")
    rc, _, err = learn(capsys, "dataset", "--instances", "2", "--seed", "19", "--out", str(tmp_path / "d"),
                       "--timeout", "20", "--margin", "1")  # seed 19: two quick instances (tests/test_dataset.py)
    assert rc == 0 and "\r" not in err
    assert re.search(r"learn dataset \S+: 2/2 instances \(100%\)", err)
    from learn.solver_baseline import solve_states, solver_report

    report = solver_report(solve_states(2_000_000, 1, 20.0, 1, None))
    err = capsys.readouterr().err
    assert report["episodes"] == 1 and "\r" not in err and "learn eval --solver: 1/1 instances (100%)" in err
    assert report["budget"] == "cpu" and [b["cpu_seconds"] for b in report["success_at_budget"]] == [1, 2, 5, 10, 20]
    solved = [b["solved"] for b in report["success_at_budget"]]
    assert solved == sorted(solved) and solved[-1] == report["statuses"].get("solved", 0)


def _cars(layout, gap: float) -> Cars:
    """Cars 0 and 1 of the paper's path P0 on the road, ``gap`` apart; the others absent."""
    n = layout.n_cars
    present = np.zeros(n, dtype=bool)
    present[[0, 1]] = True
    position = np.zeros(n)
    position[1] = 10.0
    position[0] = 10.0 - gap
    return Cars(position, np.ones(n), present, np.zeros(n, dtype=bool))


def test_frames_have_a_title_a_legend_and_marked_collisions():
    layout = default_layout()
    assert layout.scenario.cars[0].path == layout.scenario.cars[1].path
    safe, close = _cars(layout, 10.0), _cars(layout, 1.0)
    assert too_close(layout, close) == [(0, 1)] and too_close(layout, safe) == []
    red = [(draw(layout, cars, 4) == RED).all(-1).sum() for cars in (safe, close)]
    assert red[0] < red[1]  # rings and the joining line
    plain = draw(layout, safe)
    titled = draw(layout, safe, 4)
    assert (plain[:30] != titled[:30]).any()  # "step 4, time 12" in the title band
    assert (titled[-30:] != 255).any()  # the legend under the network
    flagged = draw(layout, safe, 4, collision=True)
    def reddish(image):  # the title is anti-aliased text
        band = image[:40].astype(int)
        return ((band[..., 0] > 150) & (band[..., 1] < 90) & (band[..., 2] < 90)).sum()

    assert reddish(flagged) > 0 and reddish(titled) == 0


def test_plot_legend_is_clear_of_the_curves(run, tmp_path):
    fig = plot.figure([run], solver_rate=0.5)
    fig.canvas.draw()
    ax = fig.axes[0]
    legend = ax.get_legend().get_window_extent()
    assert not legend.overlaps(ax.get_window_extent())


def test_dataset_format_doc_lists_what_config_json_holds():
    doc = (ROOT / "docs/dataset-format.md").read_text()
    section = doc[doc.index("## config.json"):doc.index("## Atomic writes")]
    keys = set(re.findall(r"^\| `(\w+)` \|", section, re.M))
    assert keys == set(config_of(1, 0, 1.0, None))


def test_design_doc_replaces_every_design_md_reference():
    assert (ROOT / "docs/design.md").is_file()
    code = [p for p in ROOT.glob("*/*.py") if p.parent.name in ("swa", "traffic", "learn", "bench")]
    for path in [ROOT / "README.md", *ROOT.glob("docs/*.md"), *code]:
        assert "DESIGN.md" not in path.read_text(), path
    text = (ROOT / "docs/design.md").read_text()
    assert all(f"| {code} |" in text for code in (0, 1, 2, 3, 70))


def test_eval_csv_columns_are_read_by_name(run):
    with open(run / "eval.csv", newline="") as f:
        assert {"step", "success_rate"} <= set(next(csv.reader(f)))


def test_a_dataset_of_other_traffic_parameters_is_not_continued(tmp_path, capsys):
    # config.json records the scenario's parameters: a directory made with the former step of 3
    # time units is refused, not silently extended with episodes of another MDP.
    out = tmp_path / "old"
    out.mkdir()
    config = config_of(1, 0, 1.0, None)
    config["parameters"] = dict(config["parameters"], time_step="3", max_speed="2")
    (out / "config.json").write_text(json.dumps(config))
    assert cli.main(["dataset", "--instances", "1", "--out", str(out), "--timeout", "1", "--no-progress"]) == 2
    assert "other parameters (parameters)" in capsys.readouterr().err


def test_a_dataset_of_wall_clock_budgets_is_not_continued(tmp_path, capsys):
    # before issue 24 config.json had no "budget": its timeout_seconds were wall-clock seconds
    out = tmp_path / "old"
    out.mkdir()
    config = config_of(1, 0, 1.0, None)
    del config["budget"]
    (out / "config.json").write_text(json.dumps(config))
    assert cli.main(["dataset", "--instances", "1", "--out", str(out), "--timeout", "1", "--no-progress"]) == 2
    assert "other parameters (budget)" in capsys.readouterr().err
