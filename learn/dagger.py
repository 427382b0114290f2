"""DAgger with the solver as the expert (section 6; issue 13): ``learn dagger``.

Ross, Gordon and Bagnell's DAgger (2011) trains on the states the learner itself visits, labelled
by the expert. Here the expert is the layered solver (sections 4 and 5, ``learn.data.solver``) and a
label is a whole solver episode from the visited state, so it joins the dataset as one more
episode of the same format (docs/dataset-format.md). Round 0 trains a policy on a copy of a solver
dataset; every later round r (:func:`run_rounds` runs them, the command line is learn/cli/dagger.py)

a. **rollouts**: plays the policy of round r-1 (deterministic) from ``states`` fresh initial states
   ``reset(seed=rollout_seed(seed, r, i))``;
b. **plan** (:func:`states_to_label`): in each failed rollout the states ``before`` steps before
   the failure (a collision: its step; a stall, i.e. the step limit: the start of the final
   standstill, or the end if the cars never all stop), plus ``sample`` states drawn uniformly from
   all visited states (seeded); a state is a mid-episode one as an ``InitialState`` (cars on the
   road present, finished ones absent: the observation, the rewards and the success of the rest of
   the episode are the same, only the step limit counts afresh), rounded to 1/``GRID``
   (:func:`solver_state`);
c. **labels** (:func:`label`): solves each planned state (``learn.data.dataset.solve_state_task`` in
   ``learn.data.workers``: one fresh worker process per state, killed on overrun, ``workers`` at
   once; Ray tasks with ``--ray``);
d. **aggregate** (:func:`aggregate`): the solved labels join ``OUT/data``; their records carry ``state``, so
   ``learn dataset --verify OUT/data`` replays them from there;
e. **train** (:func:`train_round`): a new ``learn.algo.train.Trainer`` run on the aggregate, from
   scratch;
f. **eval** (:func:`evaluate_round`): the policy on the held-out states ``reset(seed=eval_seed + i)``
   (learn eval's convention): success with a Wilson interval, collisions, stalls.

Layout of ``OUT`` (docs/dagger.md)::

    config.json                     the parameters (checked on resume; ``rounds`` may grow)
    data/                           the aggregated dataset: the copy of --dataset, then the labels
    round-RRR/rollouts.json         (a) and (b): outcomes of the rollouts, the planned states
    round-RRR/labels/               (c) a dataset directory of the labels (records carry the state)
    round-RRR/aggregated.json       (d) done
    round-RRR/train/                (e) the Trainer's run directory (checkpoint.pt, policy.pt, ...)
    round-RRR/trained.json          (e) done
    round-RRR/eval.json             (f) the held-out evaluation
    summary.json                    one row per finished round

Every file is written atomically and each step is skipped when its output exists, so a killed run
continues with the same command (paths are stored absolute: from any directory) from the last
finished step: within labelling, from the last finished state; within training, from the Trainer's
last checkpoint (exact). Only measured seconds differ from an uninterrupted run.
"""

from __future__ import annotations

import json
import os
import shutil
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from learn.algo.bc import train_bc
from learn.algo.config import Config
from learn.algo.evaluate import run_episodes, summarize
from learn.algo.policy import load_torch_policy
from learn.algo.train import CHECKPOINT_FILE, Trainer
from learn.data.dataset import BUDGET, append_record, open_dataset_dir, solve_state_task
from learn.data.dataset import summarize as summarize_records
from learn.data.dataset_format import (
    DatasetError,
    atomic_write_json,
    episode_path,
    read_records,
    reopen_config,
    write_episode,
)
from learn.data.workers import connect_ray, run_local, run_ray
from learn.mdp.env import LayeredTrafficEnv
from learn.mdp.initial import InitialState
from learn.mdp.layout import Layout, resolve_layout
from learn.mdp.rollout import rollout as transitions
from learn.mdp.wrappers import wrapped
from swa.console import Progress, write_bytes_atomic

GRID = 1000
"""Labelled states are rounded to multiples of 1/GRID (:func:`solver_state`)."""
GENERATOR = "learn.dagger (a copy of a solver dataset, then DAgger labels)"


class Interrupted(Exception):
    """Training stopped on Ctrl-C/SIGTERM after writing its checkpoint."""


@dataclass(frozen=True)
class Settings:
    """What determines a DAgger run (workers, Ray and progress do not)."""

    dataset: str
    """The source dataset (absolute); copied once into OUT/data."""
    rounds: int
    states: int
    before: tuple[int, ...]
    sample: int
    timeout: float
    """CPU seconds of the solver per label (``learn.data.solver.solve_state``)."""
    margin: str
    episodes: str
    """Which solver solution becomes a label's episode (``learn.data.solver.EPISODES``)."""
    seed: int
    eval_episodes: int
    eval_seed: int
    scenario: str | None
    train: dict[str, Any]
    """The learn.algo.config.Config of every round's training (its dataset is OUT/data)."""

    def to_dict(self) -> dict[str, Any]:
        return asdict(self) | {"before": list(self.before), "budget": BUDGET, "command": "learn dagger"}


def rollout_seed(seed: int, round_: int, index: int) -> int:
    """The reset seed of rollout ``index`` of round ``round_`` (a stream apart from the dataset's)."""
    return int(np.random.SeedSequence([seed, 1, round_, index]).generate_state(1, np.uint32)[0])


# --- (a) and (b): rollouts and the states to label -------------------------------------------------


def rollout(policy, seed: int, scenario: str | None, config: Config) -> dict[str, Any]:
    """One deterministic episode of ``policy`` from ``reset(seed=seed)`` (with the config's
    observation features, behind the shield when it trains behind it): its outcome and the state
    (cars on the road, positions, speeds) before every step."""
    env = wrapped(LayeredTrafficEnv(scenario), config.features, config.shield)
    episode = list(transitions(env, policy.act, *env.reset(seed=seed)))
    states = [{"present": t.info["on_road"].tolist(), "position": t.info["position"].tolist(),
               "speed": t.info["speed"].tolist()} for t in episode]
    info = episode[-1].next_info
    outcome = "success" if info["success"] else "collision" if info["collision"] else "stall"
    return {"seed": seed, "outcome": outcome, "steps": len(states), "states": states}


def failure_step(episode: dict[str, Any]) -> int | None:
    """Where a failed rollout went wrong, as the index F of a state (``states[F - k]`` is k steps
    before it): a collision: F = ``steps``, the state the colliding step led to; a stall (the step
    limit): the first state of the final standstill (every car on the road at speed 0), or
    ``steps`` if the cars never all stop. None for a success."""
    if episode["outcome"] == "success":
        return None
    states, end = episode["states"], episode["steps"]
    if episode["outcome"] == "collision" or not _standing(states[-1]):
        return end
    t = end - 1
    while t > 0 and _standing(states[t - 1]):
        t -= 1
    return t


def _standing(state: dict[str, list]) -> bool:
    return all(v == 0 for v, here in zip(state["speed"], state["present"], strict=True) if here)


def solver_state(layout: Layout, state: dict[str, list]) -> dict[str, list] | None:
    """A visited state on the grid of 1/``GRID`` (positions, speeds), as the solver can take it;
    None if the rounding breaks the security distance. A mid-episode float such as
    61.68775957226753 is 6168775957226753/10^14 to the exact solver, whose plan search then exceeds
    its integer range (traffic.plan: at most 2**56 units); the label is an episode from the
    rounded state, which differs from the visited one by at most 1/(2 GRID)."""
    present = np.array(state["present"], dtype=bool)
    position = np.round(np.array(state["position"]) * GRID) / GRID
    position = np.where(present & (position >= layout.goal), position - 1 / GRID, position)
    speed = np.clip(np.round(np.array(state["speed"]) * GRID) / GRID, 0, layout.max_speed)
    rounded = {"present": present.tolist(), "position": np.where(present, position, 0.0).tolist(),
               "speed": np.where(present, speed, 0.0).tolist()}
    try:
        InitialState.coerce(layout, rounded)
    except ValueError:
        return None
    return rounded


def states_to_label(episodes: list[dict[str, Any]], before: tuple[int, ...], sample: int,
                    rng: np.random.Generator, layout: Layout) -> list[dict[str, Any]]:
    """The states to label, in rollout and step order, without duplicates: ``before`` steps before
    each failure (:func:`failure_step`; the first state at most), and ``sample`` visited states
    drawn uniformly without replacement from all rollouts; each as :func:`solver_state` (a state
    that rounding makes unsafe is left out)."""
    why: dict[tuple[int, int], str] = {}
    for i, episode in enumerate(episodes):
        t = failure_step(episode)
        for k in before if t is not None else ():
            why.setdefault((i, max(0, t - k)), f"{episode['outcome']}-{k}")
    visited = [(i, t) for i, episode in enumerate(episodes) for t in range(episode["steps"])]
    for j in rng.choice(len(visited), size=min(sample, len(visited)), replace=False):
        why.setdefault(visited[int(j)], "sample")
    picked = [{"rollout": i, "seed": episodes[i]["seed"], "step": t, "why": why[(i, t)],
               "state": solver_state(layout, episodes[i]["states"][t])} for i, t in sorted(why)]
    return [p for p in picked if p["state"] is not None]


# --- the dataset copy and the aggregation (d) ------------------------------------------------------


def _link(source: Path, target: Path) -> None:
    """``target`` as a hard link to ``source`` (a copy across file systems). Both sides only ever
    replace files (atomic writes), never rewrite them in place, so neither changes the other."""
    target.parent.mkdir(parents=True, exist_ok=True)
    target.unlink(missing_ok=True)
    try:
        os.link(source, target)
    except OSError:
        shutil.copyfile(source, target)


def copy_dataset(source: Path, data: Path) -> int:
    """Copy the finished instances of ``source`` (a dataset that may still be growing: complete
    lines of records.jsonl only) into ``data``, atomically (a temporary directory, then a rename);
    the number of records copied."""
    records_path = source / "records.jsonl"
    if not records_path.is_file():
        raise DatasetError(f"{records_path}: no such file (is {source} a dataset directory?)")
    text = records_path.read_bytes()
    tmp = data.with_name(f".{data.name}.tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    (tmp / "episodes").mkdir(parents=True)
    write_bytes_atomic(tmp / "records.jsonl", text[: text.rfind(b"\n") + 1], parents=True)
    records = sorted(read_records(tmp), key=lambda r: r["index"])
    if not any(r["status"] == "solved" for r in records):
        raise DatasetError(f"{source}: no solved instance yet (nothing to train on)")
    for record in records:
        if record["status"] == "solved":
            if not episode_path(source, record["index"]).is_file():
                raise DatasetError(f"{episode_path(source, record['index'])}: missing (record {record['index']}"
                                   " is solved)")
            _link(episode_path(source, record["index"]), episode_path(tmp, record["index"]))
    try:
        source_config = json.loads((source / "config.json").read_text())
    except (OSError, json.JSONDecodeError):
        source_config = None
    atomic_write_json(tmp / "config.json", {"generator": GENERATOR, "source": str(source),
                                            "source_config": source_config, "source_records": len(records)})
    _write_records(tmp, records)
    os.replace(tmp, data)
    return len(records)


def _write_records(directory: Path, records: list[dict[str, Any]]) -> None:
    records = sorted(records, key=lambda r: r["index"])
    write_bytes_atomic(directory / "records.jsonl",
                       "".join(json.dumps(r, sort_keys=True) + "\n" for r in records).encode(), parents=True)
    labels = sum("state" in r for r in records)
    atomic_write_json(directory / "summary.json", summarize_records(records, len(records)) | {"labels": labels})


def aggregate(data: Path, labels: Path, first_index: int) -> dict[str, Any]:
    """Put the solved labels of ``labels`` into ``data``: its records below ``first_index`` (the
    dataset before this round) plus the solved label records, their episode files linked. Redoing
    it gives the same directory."""
    solved = [r for r in read_records(labels) if r["status"] == "solved"]
    for record in solved:
        _link(episode_path(labels, record["index"]), episode_path(data, record["index"]))
    kept = [r for r in read_records(data) if r["index"] < first_index]
    _write_records(data, kept + solved)
    return {"labels": len(solved), "transitions": sum(r["steps"] for r in solved),
            "episodes": sum(r["status"] == "solved" for r in kept) + len(solved)}


# --- (c) labels ----------------------------------------------------------------------------------


def label(directory: Path, planned: list[dict[str, Any]], first_index: int, settings: Settings, workers: int,
          ray_address: str | None, progress: bool) -> dict[str, Any]:
    """Solve the planned states into the dataset directory ``directory`` (label j gets index
    ``first_index + j``); continues where a killed run stopped. Returns the labels' summary."""
    config = {"generator": "learn.dagger labels", "first_index": first_index, "states": len(planned),
              "timeout_seconds": settings.timeout, "budget": BUDGET, "margin": settings.margin,
              "episodes": settings.episodes,
              "scenario": settings.scenario}
    path = directory / "config.json"
    if path.exists() and _as_written_now(_load(path)) == config:  # labelling begun before --episodes
        atomic_write_json(path, config)
    done = open_dataset_dir(directory, config)
    tasks = [(first_index + j, p["seed"], p["state"], settings.timeout, settings.margin, settings.scenario,
              settings.episodes) for j, p in enumerate(planned) if first_index + j not in done]
    results = (run_ray(tasks, ray_address, settings.timeout, workers, solve_state_task) if ray_address
               else run_local(tasks, workers, settings.timeout, solve_state_task))
    with Progress(f"learn dagger: labels {directory}", total=len(planned), unit="states", enabled=progress) as bar:
        bar.update(len(planned) - len(tasks))
        for result in results:
            record = result["record"]
            j = record["index"] - first_index
            record |= {"state": planned[j]["state"], "rollout": planned[j]["rollout"], "step": planned[j]["step"],
                       "why": planned[j]["why"]}
            if result["arrays"] is not None:
                write_episode(directory, record["index"], result["arrays"])
            append_record(directory / "records.jsonl", record)
            bar.update(bar.done + 1)
    records = read_records(directory)
    _write_records(directory, records)
    return summarize_records(records, len(planned))


# --- (e) training and (f) evaluation --------------------------------------------------------------


def train_round(run: Path, config: Config, progress: bool) -> dict[str, Any]:
    """Train (or resume) the round's policy in ``run``; Interrupted after Ctrl-C (checkpoint saved).
    A config with ``algo`` ``bc`` is behaviour cloning (``learn.algo.bc``), trained again whole if killed."""
    if config.algo == "bc":
        return train_bc(run, config)
    trainer = Trainer.resume(run) if (run / CHECKPOINT_FILE).is_file() else Trainer(config, run)
    if trainer.train(progress=progress) == "interrupted":
        raise Interrupted(f"training in {run} interrupted at step {trainer.step} (checkpoint written)")
    return {"steps": trainer.step, "train_seconds": round(trainer.elapsed, 3), "expert_transitions":
            trainer.buffer.n_expert}


def evaluate_round(run: Path, settings: Settings, config: Config) -> dict[str, Any]:
    """The round's policy on ``reset(seed=eval_seed + i)``, i < eval_episodes (behind the shield
    when it trains behind it)."""
    policy, _ = load_torch_policy(run)
    outcomes = run_episodes(policy.act, settings.eval_seed, settings.eval_episodes, settings.scenario,
                            shield=config.shield, features=config.features)
    stalls = ~outcomes.success & ~outcomes.collision
    return asdict(summarize(outcomes)) | {"stall_rate": float(stalls.mean()), "first_reset_seed": settings.eval_seed}


# --- the rounds ----------------------------------------------------------------------------------


def _load(path: Path) -> dict[str, Any]:
    return json.loads(path.read_text())


def _say(progress: bool, text: str) -> None:
    if progress:
        print(f"learn dagger: {text}", file=sys.stderr, flush=True)


def _as_written_now(config: dict[str, Any]) -> dict[str, Any]:
    """A config written by an earlier version as it is written now: ``"greedy": true/false`` (before
    ``--episodes``) as ``episodes``, and the training config with the fields added since at their defaults."""
    if "greedy" in config and "episodes" not in config:
        config = {k: v for k, v in config.items() if k != "greedy"} | {"episodes": "greedy" if config["greedy"]
                                                                        else "first"}
    if isinstance(config.get("train"), dict):
        try:
            config = config | {"train": Config.from_dict(config["train"]).to_dict()}
        except (TypeError, ValueError):
            pass  # unknown or wrong fields: compared as written, and refused as different
    return config


def _prepare_out(out: Path, settings: Settings) -> None:
    reopen_config(out, settings.to_dict(), "rounds", "{out}: a DAgger run with other parameters ({fields}); rerun it"
                  " with its own (see its config.json) or use another --out", _as_written_now)


def run_rounds(out: Path, settings: Settings, workers: int = 1, ray_address: str | None = None,
               progress: bool = True) -> dict[str, Any]:
    """Run (or continue) the DAgger rounds 0 .. rounds - 1 in ``out``; the summary (also
    ``out/summary.json``). With ``ray_address`` the labels are Ray tasks there (joined first: an
    address where nothing answers is refused before anything is written)."""
    if ray_address:
        connect_ray(ray_address, workers)
    out = out.resolve()
    _prepare_out(out, settings)
    data = out / "data"
    if not data.is_dir():
        n = copy_dataset(Path(settings.dataset), data)
        _say(progress, f"copied {n} records of {settings.dataset} into {data}")
    config = Config.from_dict(settings.train)
    rows = []
    for r in range(settings.rounds):
        began = time.perf_counter()
        here = out / f"round-{r:03d}"
        row: dict[str, Any] = {"round": r}
        if r > 0:
            row |= _label_round(out, r, settings, config, workers, ray_address, progress)
        if not (here / "trained.json").exists():
            _say(progress, f"round {r}: training {config.steps} steps on {data}")
            atomic_write_json(here / "trained.json", train_round(here / "train", config, progress))
        row |= _load(here / "trained.json")
        if not (here / "eval.json").exists():
            atomic_write_json(here / "eval.json", evaluate_round(here / "train", settings, config))
        row["eval"] = _load(here / "eval.json")
        row["session_seconds"] = round(time.perf_counter() - began, 3)
        e = row["eval"]
        _say(progress, f"round {r}: held-out success {e['success_rate']:.3f} ({e['success_low']:.3f}-"
                       f"{e['success_high']:.3f}), collisions {e['collision_rate']:.3f}, stalls {e['stall_rate']:.3f}"
                       f" over {e['episodes']} states")
        rows.append(row)
    summary = {"out": str(out), "rounds": rows, "dataset": _load(data / "summary.json")}
    atomic_write_json(out / "summary.json", summary)
    return summary


def _label_round(out: Path, r: int, settings: Settings, config: Config, workers: int, ray_address: str | None,
                 progress: bool) -> dict[str, Any]:
    """Steps (a) to (d) of round ``r``: rollouts of round r-1's policy, plan, labels, aggregation."""
    here, data = out / f"round-{r:03d}", out / "data"
    if not (here / "rollouts.json").exists():
        policy, _ = load_torch_policy(out / f"round-{r - 1:03d}" / "train")
        episodes = [rollout(policy, rollout_seed(settings.seed, r, i), settings.scenario, config)
                    for i in range(settings.states)]
        rng = np.random.default_rng(np.random.SeedSequence([settings.seed, 2, r]))
        planned = states_to_label(episodes, settings.before, settings.sample, rng, resolve_layout(settings.scenario))
        first = 1 + max(rec["index"] for rec in read_records(data))
        outcomes = {k: sum(e["outcome"] == k for e in episodes) for k in ("success", "collision", "stall")}
        atomic_write_json(here / "rollouts.json", {
            "first_index": first, "outcomes": outcomes,
            "rollouts": [{k: e[k] for k in ("seed", "outcome", "steps")} for e in episodes], "planned": planned})
    plan_ = _load(here / "rollouts.json")
    _say(progress, f"round {r}: rollouts {plan_['outcomes']}; {len(plan_['planned'])} states to label")
    if not (here / "aggregated.json").exists():
        labels = label(here / "labels", plan_["planned"], plan_["first_index"], settings, workers, ray_address,
                       progress)
        atomic_write_json(here / "aggregated.json", aggregate(data, here / "labels", plan_["first_index"])
                          | {"label_summary": labels})
    done = _load(here / "aggregated.json")
    return {"rollouts": plan_["outcomes"], "planned": len(plan_["planned"]), "labelled": done["labels"],
            "label_transitions": done["transitions"], "label_statuses": done["label_summary"]["statuses"],
            "label_seconds_median": done["label_summary"]["seconds_median"]}
