"""``learn experiment``: the paper's comparison (section 6, figure "rl") in one command.

TD3 from scratch against TD3BC whose buffer starts with the dataset, ``--seeds`` seeds each, at a
chosen budget of ``--steps`` per run; then the learning curves (``curve.png``), each final policy
evaluated on ``--test-episodes`` held-out initial states, and ``results.json`` / ``results.md``.

The defaults are a reduced setting that takes about 30 minutes on a 2-core CPU (4 runs of 20,000
steps, 2 at a time: 19.0 to 25.9 min measured on solver data, README). The paper's setting (3 million
steps, 5 seeds, on a GPU):

    learn experiment --out EXP --dataset DATA --steps 3000000 --seeds 5 --start-steps 10000 \\
        --eval-interval 10000 --device cuda --jobs 5

Without ``--dataset`` the TD3BC runs use a stand-in dataset of full-throttle episodes written by
:mod:`learn.data.scripted` (much weaker than the solver); results.json says which data was used.
Running the same command again resumes interrupted runs and skips finished ones.
"""

from __future__ import annotations

import csv
import json
import os
import platform
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import torch

from learn.algo.config import ALGORITHMS, Config
from learn.algo.evaluate import TEST_SEED, run_episodes, summarize
from learn.algo.plot import plot
from learn.algo.policy import POLICY_FILE, load_torch_policy
from learn.algo.train import CHECKPOINT_FILE, versions
from learn.data.dataset_format import atomic_write_json, load_dataset
from learn.data.scripted import write_scripted_dataset
from swa.console import Progress, write_bytes_atomic


def _finished_step(run: Path) -> int:
    """The step of a run's last saved policy (0 if none)."""
    try:
        return int(torch.load(run / POLICY_FILE, map_location="cpu", weights_only=True)["step"])
    except (OSError, KeyError, RuntimeError):
        return 0


class RunFailed(RuntimeError):
    """A training run exited with an error; ``code`` is its exit status."""

    def __init__(self, code: int, message: str) -> None:
        super().__init__(message)
        self.code = code


def _last_eval_step(run: Path) -> int:
    """The step of a run's last evaluation row (0 before the first)."""
    try:
        last = (run / "eval.csv").read_text().strip().splitlines()[-1].split(",")[0]
        return int(last)
    except (OSError, IndexError, ValueError):
        return 0


def train_runs(runs: dict[Path, Config], jobs: int, progress: bool = True) -> None:
    """Train (or resume) every run to its ``steps`` with ``learn train``, ``jobs`` processes at a time.

    Each run is its own process (one torch thread), in its own session so that a Ctrl-C reaches it
    once, through this function: the running runs checkpoint and stop, no new one starts, and
    KeyboardInterrupt is raised. A run's output (with its progress lines) goes to ``RUN.log``; this
    function's progress line says which runs are at which step.
    """
    pending = [(run, config) for run, config in runs.items() if _finished_step(run) < config.steps]
    running: list[tuple[Path, subprocess.Popen]] = []
    line = Progress("learn experiment: runs", total=len(runs), unit="finished", enabled=progress)
    line.update(len(runs) - len(pending), force=progress)
    try:
        while pending or running:
            if line.due():
                line.update(len(runs) - len(pending) - len(running),
                            "; ".join(f"{run.name} at step {_last_eval_step(run)}/{runs[run].steps}"
                                      for run, _ in running))
            while pending and len(running) < jobs:
                run, config = pending.pop(0)
                run.parent.mkdir(parents=True, exist_ok=True)
                if (run / CHECKPOINT_FILE).is_file():
                    argv = ["--resume", "--out", str(run), "--steps", str(config.steps)]
                else:
                    write_bytes_atomic(run.with_suffix(".config.json"), config.to_json().encode(), parents=True)
                    argv = ["--config", str(run.with_suffix(".config.json")), "--out", str(run)]
                with open(run.with_suffix(".log"), "ab") as log:  # progress lines of learn train go there
                    running.append((run, subprocess.Popen(
                        [sys.executable, "-m", "learn.cli", "train", *argv], stdout=log,
                        stderr=subprocess.STDOUT, start_new_session=True)))
            for run, proc in list(running):
                if proc.poll() is not None:
                    running.remove((run, proc))
                    if proc.returncode != 0:
                        raise RunFailed(proc.returncode, f"{run}: learn train exited with {proc.returncode} (see"
                                                         f" {run}.log)")
            time.sleep(0.2)
        line.update(len(runs))
        line.close(note="all runs trained")
    except KeyboardInterrupt:
        for _, proc in running:
            proc.send_signal(signal.SIGINT)
        for _, proc in running:
            proc.wait()
        raise KeyboardInterrupt(f"runs checkpointed: {', '.join(str(r) for r, _ in running)}") from None


def run_experiment(out: Path, dataset: Path | None, steps: int, seeds: int, jobs: int, base: Config,
                   test_episodes: int, scripted_instances: int, progress: bool = True) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()

    def say(text: str) -> None:
        if progress:
            print(f"learn experiment: {text} ({(time.perf_counter() - started) / 60:.1f} min)", file=sys.stderr,
                  flush=True)

    if dataset is None:
        dataset = out / "scripted-data"
        if not (dataset / "summary.json").is_file():
            say(f"writing the scripted stand-in dataset ({scripted_instances} instances)")
            write_scripted_dataset(dataset, scripted_instances, seed=0, scenario=base.scenario)
        data_note = (f"stand-in: full-throttle episodes of learn.data.scripted ({scripted_instances} instances), "
                     "NOT solver data")
    else:
        data_note = f"solver dataset {dataset}"
    expert = load_dataset(dataset)
    summary = json.loads((dataset / "summary.json").read_text())
    runs = {(algo, seed): out / "runs" / f"{algo}-seed{seed}" for algo in ALGORITHMS for seed in range(seeds)}
    train_runs({path: base.replace(algo=algo, seed=seed, steps=steps,
                                   dataset=str(dataset.resolve()) if algo == "td3bc" else None)
                for (algo, seed), path in runs.items()}, jobs, progress)
    say(f"training done; testing each policy on {test_episodes} held-out states")
    scripted = dataset == out / "scripted-data"
    plot(list(runs.values()), out / "curve.png", summary.get("solve_rate"),
         "full-throttle script" if scripted else "solver",
         title=f"{steps} steps x {seeds} seeds ({'scripted stand-in data' if scripted else 'solver data'})")
    per_run = {}
    for (algo, seed), path in runs.items():
        policy, config = load_torch_policy(path)
        test = summarize(run_episodes(policy.act, TEST_SEED, test_episodes, config.scenario, features=config.features))
        rows = _eval_rows(path)
        per_run[f"{algo}-seed{seed}"] = {"algo": algo, "seed": seed, "final_eval": rows[-1],
                                         "best_eval_success": max(r["success_rate"] for r in rows),
                                         "test": test.__dict__}
    by_algo = {}
    for algo in ALGORITHMS:
        rates = [r["test"]["success_rate"] for r in per_run.values() if r["algo"] == algo]
        by_algo[algo] = {"test_success_mean": float(np.mean(rates)), "test_success_std": float(np.std(rates)),
                         "test_success_per_seed": rates}
    results = {"budget": {"steps_per_run": steps, "seeds": seeds, "jobs": jobs, "device": base.device},
               "data": {"note": data_note, "path": str(dataset), "transitions": len(expert),
                        "episodes": expert.episodes, "summary": summary},
               "test_states": f"reset(seed={TEST_SEED} + i), i < {test_episodes}",
               "by_algo": by_algo, "runs": per_run, "wall_seconds": round(time.perf_counter() - started, 1),
               "machine": {"processor": platform.processor() or platform.machine(),
                           "cpus": os.cpu_count()},
               "versions": versions(), "config": base.to_dict()}
    atomic_write_json(out / "results.json", results)
    write_bytes_atomic(out / "results.md", markdown(results).encode(), parents=True)
    return results


def _eval_rows(run: Path) -> list[dict]:
    with open(run / "eval.csv", newline="") as f:
        return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]


def markdown(results: dict) -> str:
    b = results["budget"]
    lines = [f"{b['steps_per_run']} steps per run, {b['seeds']} seeds, device {b['device']}; data: "
             f"{results['data']['note']} ({results['data']['transitions']} transitions); test states "
             f"{results['test_states']}; {results['wall_seconds'] / 60:.1f} min.", "",
             "| algo | test success (mean ± std over seeds) | per seed |", "|---|---|---|"]
    for algo, r in results["by_algo"].items():
        per_seed = ", ".join(f"{100 * x:.1f}%" for x in r["test_success_per_seed"])
        lines.append(f"| {algo} | {100 * r['test_success_mean']:.1f}% ± {100 * r['test_success_std']:.1f} | "
                     f"{per_seed} |")
    return "\n".join(lines) + "\n"
