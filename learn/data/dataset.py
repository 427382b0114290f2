"""The dataset of solver episodes on random instances (section 6): generation, resume, verify.

``generate`` draws instance ``i`` from the env's initial distribution with the seed
:func:`instance_seed` ``(seed, i)`` (``env.reset(seed=that)`` gives the same state), solves it with
:func:`learn.data.solver.solve_state` in a worker process that is killed when it overruns the
per-instance limit (:mod:`learn.data.workers`, or as a Ray task), and stores the result in the
format of :mod:`learn.data.dataset_format` (docs/dataset.md). Each episode file is written
atomically before its record is appended and fsynced, so a killed run loses at most the instances
in flight and rerunning the command continues; the records are rewritten in index order at the
end, so the result does not depend on the order in which instances finished (only the measured
``seconds`` differ between runs).
"""

from __future__ import annotations

import json
import os
from collections import Counter
from fractions import Fraction
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

from learn.data.dataset_format import (
    DatasetError,
    atomic_write_json,
    check_episode,
    episode_dims,
    episode_path,
    read_episode,
    read_records,
    reopen_config,
    write_episode,
)
from learn.data.solver import EPISODES, MARGIN, solve_state
from learn.data.workers import connect_ray, run_local, run_ray
from learn.mdp.initial import InitialState, sample_instance
from learn.mdp.layout import Layout, resolve_layout
from swa.console import Progress, write_bytes_atomic
from traffic.params import PARAM_NAMES

BUDGET = "cpu"
"""The kind of the solver's limit ``timeout_seconds`` in a dataset's config (docs/dataset-format.md):
``cpu``, CPU seconds of the worker's solving thread (:func:`learn.data.solver.solve_state`); a
config without the key was made with wall-clock seconds (``wall``, before issue 24)."""

RESULT_KEYS = ("index", "seed", "status", "steps")
"""The record keys that define a dataset's result (``seconds`` are measurements)."""


def instance_seed(seed: int, index: int) -> int:
    """The env seed of instance ``index`` of a dataset with seed ``seed`` (independent streams)."""
    return int(np.random.SeedSequence([seed, index]).generate_state(1, np.uint32)[0])


@cache
def _layout(scenario: str | None) -> Layout:
    return resolve_layout(scenario)


def solve_task(index: int, seed: int, timeout: float, margin: str, scenario: str | None,
               episodes: str = "first") -> dict[str, Any]:
    """Solve instance ``index`` (env seed ``seed``): its record, plus its episode's arrays if solved."""
    layout = _layout(scenario)
    state, _ = sample_instance(layout, np.random.default_rng(seed))
    return _result(index, seed, solve_state(state, timeout, layout, Fraction(margin), episodes))


def solve_state_task(index: int, seed: int, state: dict[str, list], timeout: float, margin: str,
                     scenario: str | None, episodes: str = "first") -> dict[str, Any]:
    """:func:`solve_task` from a given state (``present``, ``position``, ``speed``, one value per car;
    ``env.reset(options={"state": state})`` starts there), e.g. one visited mid-episode (learn.dagger)."""
    layout = _layout(scenario)
    outcome = solve_state(InitialState.coerce(layout, state), timeout, layout, Fraction(margin), episodes)
    return _result(index, seed, outcome)


def _result(index: int, seed: int, outcome) -> dict[str, Any]:
    episode = outcome.episode
    record = {"index": index, "seed": seed, "status": outcome.status, "seconds": round(outcome.seconds, 6),
              "cpu_seconds": round(outcome.cpu_seconds, 6), "steps": None if episode is None else len(episode)}
    if outcome.detail:
        record["detail"] = outcome.detail
    return {"record": record, "arrays": None if episode is None else episode_arrays(episode)}


def episode_arrays(episode) -> dict[str, np.ndarray]:
    """An :class:`learn.mdp.episode.Episode` as the arrays of an episode file (docs/dataset-format.md)."""
    return {"observations": episode.observations.astype(np.float32), "actions": episode.actions.astype(np.float32),
            "rewards": episode.rewards.astype(np.float32),
            "next_observations": episode.next_observations.astype(np.float32),
            "terminated": episode.terminated.astype(bool), "truncated": episode.truncated.astype(bool)}


def record_state(layout: Layout, record: dict[str, Any]) -> InitialState:
    """A record's initial state: its ``state`` (a DAgger label), else the instance of its reset seed."""
    if "state" in record:
        return InitialState.coerce(layout, record["state"])
    return sample_instance(layout, np.random.default_rng(record["seed"]))[0]


# --- the dataset directory -----------------------------------------------------------------------


def config_of(instances: int, seed: int, timeout: float, scenario: str | None,
              margin: Fraction = MARGIN, episodes: str = "first") -> dict[str, Any]:
    """The parameters that determine a dataset (workers and Ray do not), the scenario's physical
    parameters included: a dataset made with other defaults (docs/traffic.md) is not continued."""
    # "generator" is compared on resume: it keeps the name the module had when datasets were first made.
    params = _layout(scenario).scenario.params
    return {"generator": "learn.dataset (traffic.solve: plan + refinement + validation; learn.solver)",
            "instances": instances, "seed": seed, "timeout_seconds": timeout, "budget": BUDGET, "margin": str(margin),
            "episodes": episodes,
            "parameters": {name: str(getattr(params, name)) for name in PARAM_NAMES},
            "scenario": scenario, "instance_seed": "SeedSequence([seed, index]).generate_state(1, uint32)[0]"}


def open_dataset_dir(out: Path, config: dict[str, Any]) -> set[int]:
    """Create or reopen ``out``; the indices already finished. A reopened directory must have been
    made with the same parameters (``instances`` may grow)."""
    reopen_config(out, config, "instances", "{out}: made with other parameters ({fields}); use another --out")
    records = out / "records.jsonl"
    if records.exists():
        text = records.read_bytes()
        complete = text[: text.rfind(b"\n") + 1]  # a run killed in the middle of a line
        if complete != text:
            write_bytes_atomic(records, complete, parents=True)
    else:
        write_bytes_atomic(records, b"", parents=True)
    for tmp in (out / "episodes").glob(".*.tmp"):  # a run killed in the middle of an atomic write
        tmp.unlink()
    return {int(r["index"]) for r in read_records(out)}


def append_record(path: Path, record: dict[str, Any]) -> None:
    with open(path, "a") as f:
        f.write(json.dumps(record, sort_keys=True) + "\n")
        f.flush()
        os.fsync(f.fileno())


def summarize(records: list[dict[str, Any]], instances: int) -> dict[str, Any]:
    """Solve rate, per-instance seconds (median, p90; all and solved), transitions."""
    seconds = [r["seconds"] for r in records]
    solved = [r for r in records if r["status"] == "solved"]
    solved_s = [r["seconds"] for r in solved]

    def stat(values: list[float], q: float) -> float | None:
        return round(float(np.percentile(values, q)), 4) if values else None

    return {"instances": instances, "finished": len(records), "solved": len(solved),
            "solve_rate": round(len(solved) / len(records), 4) if records else None,
            "statuses": dict(sorted(Counter(r["status"] for r in records).items())),
            "seconds_median": stat(seconds, 50), "seconds_p90": stat(seconds, 90),
            "solved_seconds_median": stat(solved_s, 50), "solved_seconds_p90": stat(solved_s, 90),
            "solved_seconds_mean": round(float(np.mean(solved_s)), 4) if solved_s else None,
            "transitions": sum(r["steps"] for r in solved)}


def generate(out: str | Path, instances: int, *, seed: int = 0, timeout: float = 60.0, workers: int = 1,
             ray_address: str | None = None, scenario: str | None = None, progress: bool = True,
             margin: Fraction = MARGIN, episodes: str = "first") -> dict[str, Any]:
    """Generate (or continue) the dataset in ``out``; return its summary (also ``out/summary.json``).
    ``margin`` is added to the security distance of every episode, ``episodes`` picks its model
    (learn.data.solver.solve_state: one of ``EPISODES``). ``ray_address``: Ray tasks there
    (``learn.data.workers.connect_ray``: an address where nothing answers is refused first)."""
    if margin < MARGIN:
        raise ValueError(f"--margin must be at least {MARGIN} (the float-safety margin, docs/dataset.md)")
    if episodes not in EPISODES:
        raise ValueError(f"--episodes {episodes}: expected one of {', '.join(EPISODES)}")
    if ray_address:
        connect_ray(ray_address, workers)
    out = Path(out)
    done = open_dataset_dir(out, config_of(instances, seed, timeout, scenario, margin, episodes))
    tasks = [(i, instance_seed(seed, i), timeout, str(margin), scenario, episodes)
             for i in range(instances) if i not in done]
    results = (run_ray(tasks, ray_address, timeout, workers, solve_task) if ray_address
               else run_local(tasks, workers, timeout, solve_task))
    solved = total = 0
    with Progress(f"learn dataset {out}", total=instances, unit="instances", enabled=progress) as bar:
        bar.update(instances - len(tasks))
        for result in results:
            record = result["record"]
            if result["arrays"] is not None:
                write_episode(out, record["index"], result["arrays"])
            else:
                episode_path(out, record["index"]).unlink(missing_ok=True)
            append_record(out / "records.jsonl", record)
            total += 1
            solved += record["status"] == "solved"
            bar.update(bar.done + 1, f"{solved / total:.0%} of this session's solved")
    records = sorted(read_records(out), key=lambda r: r["index"])
    write_bytes_atomic(out / "records.jsonl", "".join(json.dumps(r, sort_keys=True) + "\n" for r in records).encode(),
                       parents=True)
    summary = summarize([r for r in records if r["index"] < instances], instances)
    atomic_write_json(out / "summary.json", summary)
    return summary


def verify(out: str | Path, scenario: str | None = None) -> dict[str, Any]:
    """Replay every stored episode in ``LayeredTraffic-v0`` from ``reset(seed=record's seed)`` (a record with a
    ``state``, a DAgger label: from that state):
    observations to 1e-6, rewards (float32) and ends exactly, a last reward of at least the success
    reward; and one episode file per solved record, of the recorded length. Returns the problems.
    ``scenario``: the env's (default: the one the dataset's config.json names, as ``--unpack`` does)."""
    from learn.mdp.env import LayeredTrafficEnv

    out = Path(out)
    records = read_records(out)
    made_on = _made_on(out)
    scenario = scenario if scenario is not None else made_on
    env = LayeredTrafficEnv(scenario)
    dims = (env.observation_space.shape[0], env.action_space.shape[0])
    problems: list[str] = []
    episodes = transitions = 0
    for record in records:
        path = episode_path(out, record["index"])
        if record["status"] != "solved":
            if path.exists():
                problems.append(f"{path}: an episode for an instance with status {record['status']}")
            continue
        if not path.exists():
            problems.append(f"{path}: missing (record {record['index']} is solved)")
            continue
        ep = read_episode(path)
        own = episode_dims(ep)
        if own not in (None, dims):
            raise DatasetError(f"{path}: observations of {own[0]} numbers and {own[1]} actions, but the env of"
                               f" {scenario or 'the paper example'} has {dims[0]} and {dims[1]}: verify with the"
                               f" scenario the dataset was made on (its config.json: {made_on or 'the paper example'})")
        check_episode(ep, str(path), dims)
        problems += [f"{path}: {p}" for p in _replay(env, record, ep)]
        episodes += 1
        transitions += len(ep["rewards"])
    return {"episodes": episodes, "transitions": transitions, "problems": problems}


def _made_on(out: Path) -> str | None:
    """The scenario a dataset's config.json names (None: the paper example, or no readable config)."""
    try:
        return json.loads((out / "config.json").read_text()).get("scenario")
    except (OSError, ValueError, AttributeError):
        return None


def _replay(env, record: dict[str, Any], ep: dict[str, np.ndarray]) -> list[str]:
    """A record with a ``state`` (a DAgger label, learn.dagger) starts there, any other from its seed."""
    obs, _ = env.reset(seed=record["seed"], options={"state": record["state"]} if "state" in record else None)
    if len(ep["rewards"]) != record["steps"]:
        return [f"{len(ep['rewards'])} transitions, record says {record['steps']}"]
    for t, action in enumerate(ep["actions"]):
        if np.abs(obs - ep["observations"][t]).max() > 1e-6:
            return [f"step {t}: observation differs from the env's"]
        obs, reward, terminated, truncated, _ = env.step(action)
        if (np.float32(reward) != ep["rewards"][t] or terminated != ep["terminated"][t]
                or truncated != ep["truncated"][t] or np.abs(obs - ep["next_observations"][t]).max() > 1e-6):
            return [f"step {t}: reward, end or next observation differs from the env's"]
    if not ep["terminated"][-1] or ep["rewards"][-1] < env.rewards.success:
        return ["does not end with the success reward"]
    return []
