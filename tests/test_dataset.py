"""learn dataset: the stored episodes replay in the env, a killed run resumes to the clean result,
Ray gives the local result, bad input exits 2."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from learn import cli
from learn.data.dataset import RESULT_KEYS, generate, instance_seed, verify
from learn.data.dataset_format import DatasetError, load_dataset, read_records
from learn.data.workers import check_ray_address

SEED, INSTANCES, TIMEOUT = 19, 2, 300.0
"""Dataset seed 19: its first two instances are solved (42 and 61 steps at time_step 1) in 0.5 and
1.4 CPU-s (2026-12-20; seed 3's first three took 8.6 CPU-s together), far from the limit even on a
loaded machine (a timeout there would break the comparison). Two instances: the killed run stops
after the first and before the last."""


def result(directory: Path) -> tuple[list[tuple], dict[str, dict[str, bytes]]]:
    """What must not depend on how the run went: records without their timings, episode arrays
    (as bytes: bit for bit; the .npz files themselves hold zip timestamps)."""
    records = [tuple(r[k] for k in RESULT_KEYS) for r in read_records(directory)]
    episodes = {}
    for path in sorted((directory / "episodes").glob("*.npz")):
        with np.load(path) as npz:
            episodes[path.name] = {k: npz[k].tobytes() for k in sorted(npz.files)}
    return records, episodes


pytestmark = pytest.mark.xdist_group("dataset")  # the tests of its module fixture in one worker (docs/testing.md)


@pytest.fixture(scope="module")
def clean(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("clean")
    generate(out, INSTANCES, seed=SEED, timeout=TIMEOUT, workers=2, progress=False)
    return out


@pytest.mark.slow
def test_dataset_files_records_summary_and_replay(clean):
    records = read_records(clean)
    assert [r["index"] for r in records] == list(range(INSTANCES))
    assert [r["seed"] for r in records] == [instance_seed(SEED, i) for i in range(INSTANCES)]
    summary = json.loads((clean / "summary.json").read_text())
    solved = [r for r in records if r["status"] == "solved"]
    assert summary["solved"] == len(solved) > 0 and summary["transitions"] == sum(r["steps"] for r in solved)
    assert json.loads((clean / "config.json").read_text())["seed"] == SEED
    assert len(load_dataset(clean)) == summary["transitions"]
    report = verify(clean)
    assert report["problems"] == [] and report["episodes"] == len(solved)


@pytest.mark.slow
def test_verify_catches_a_changed_action(clean, tmp_path):
    import shutil

    copy = tmp_path / "copy"
    shutil.copytree(clean, copy)
    path = next((copy / "episodes").glob("*.npz"))
    with np.load(path) as npz:
        arrays = {k: npz[k] for k in npz.files}
    arrays["actions"][0] = -arrays["actions"][0] if arrays["actions"][0].any() else 1.0
    np.savez(path, **arrays)
    assert verify(copy)["problems"]
    assert cli.main(["dataset", "--verify", str(copy)]) == 1


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_killed_run_resumes_to_the_clean_result(clean, tmp_path, sig):
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "learn.cli", "dataset", "--instances", str(INSTANCES), "--out", str(out),
           "--seed", str(SEED), "--timeout", str(TIMEOUT), "--workers", "1"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    records = out / "records.jsonl"
    deadline = time.monotonic() + 120
    while not (records.exists() and records.read_text().count("\n") >= 1) and time.monotonic() < deadline:
        time.sleep(0.1)
    os.killpg(proc.pid, sig)
    proc.wait()
    assert 1 <= records.read_text().count("\n") < INSTANCES, "the run was not killed mid-way"
    assert subprocess.run(cmd, capture_output=True).returncode == 0
    assert result(out) == result(clean)


@pytest.mark.slow
def test_ray_gives_the_local_result(clean, tmp_path):
    ray = pytest.importorskip("ray")
    try:
        out = tmp_path / "ray"  # `--ray local --workers 2`: a new local instance of 2 CPUs
        generate(out, INSTANCES, seed=SEED, timeout=TIMEOUT, workers=2, ray_address="local", progress=False)
        assert ray.cluster_resources()["CPU"] == 2
        check_ray_address(ray.get_runtime_context().gcs_address, 5.0)  # a real Ray server answers the check
    finally:
        ray.shutdown()
    assert result(out) == result(clean)


@pytest.mark.slow
def test_bad_input_exits_2(clean, tmp_path, capsys):
    with pytest.raises(SystemExit) as usage:
        cli.main(["dataset", "--instances", "0", "--out", str(tmp_path / "x")])
    assert usage.value.code == 2
    assert cli.main(["dataset", "--out", str(tmp_path / "x")]) == 2
    assert cli.main(["dataset", "--verify", str(tmp_path / "missing")]) == 2
    other_seed = ["dataset", "--instances", str(INSTANCES), "--out", str(clean), "--seed", str(SEED + 1),
                  "--timeout", str(TIMEOUT)]
    assert cli.main(other_seed) == 2
    assert "other parameters (seed)" in capsys.readouterr().err


def test_bad_margin_exits_2(tmp_path, capsys):
    assert cli.main(["dataset", "--instances", "1", "--out", str(tmp_path / "x"), "--margin", "1/1000"]) == 2
    assert "--margin must be at least 1/100" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exit_:
        cli.main(["dataset", "--instances", "1", "--out", str(tmp_path / "x"), "--margin", "wide"])
    assert exit_.value.code == 2 and "not a number: 'wide'" in capsys.readouterr().err
    for command in ("dataset", "dagger"):  # a fuzzer found these hanging on 10**999999999
        with pytest.raises(SystemExit) as exit_:
            cli.main([command, "--out", str(tmp_path / "x"), "--margin", "1e999999999"])
        assert exit_.value.code == 2 and "exponent" in capsys.readouterr().err


@pytest.mark.slow
def test_a_dataset_of_another_scenario_has_its_widths(tmp_path, capsys):
    # The crossing (2 cars): observations of 50 numbers, 2 actions; verified in its own env by default
    # (config.json names the scenario), refused with exit 2 against the paper's.
    crossing = str(Path(__file__).resolve().parent.parent / "models" / "traffic" / "crossing.yaml")
    out = tmp_path / "crossing"
    generate(out, 2, seed=0, timeout=60.0, scenario=crossing, progress=False)
    data = load_dataset(out)
    assert data.observations.shape[1:] == (50,) and data.actions.shape[1:] == (2,) and data.episodes == 2
    assert verify(out)["problems"] == [] and cli.main(["dataset", "--verify", str(out)]) == 0
    capsys.readouterr()
    assert cli.main(["--scenario", "models/traffic/paper.yaml", "dataset", "--verify", str(out)]) == 2
    assert "observations of 50 numbers and 2 actions, but the env of" in capsys.readouterr().err
    first = next((out / "episodes").glob("*.npz"))
    with np.load(first) as npz:
        arrays = {k: npz[k] for k in npz.files}
    arrays["observations"] = np.zeros((len(arrays["rewards"]), 720), np.float32)
    arrays["next_observations"] = np.zeros((len(arrays["rewards"]), 720), np.float32)
    np.savez(first, **arrays)  # one episode of other widths than the other
    with pytest.raises(DatasetError, match="observations is float32"):
        load_dataset(out)
