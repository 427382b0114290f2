"""A stand-in dataset in the solver's format (docs/dataset-format.md), from a scripted policy in the env.

Until ``learn dataset`` stores SWA-SMT solutions, tests and the reduced experiment need expert
episodes that really are episodes of ``LayeredTraffic-v0``: this module plays "full throttle"
(action +1 for every car at every step) from ``reset(seed=seed + i)`` and keeps the successful
episodes, exactly as the solver's dataset keeps solved instances only. It is a much weaker expert
than the solver (it never waits for another car); results obtained with it must say so.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import learn  # noqa: F401  (registers LayeredTraffic-v0)
from learn.data.dataset_format import FIELDS, atomic_write_json, write_episode
from learn.mdp.rollout import rollout
from learn.mdp.wrappers import wrapped
from swa.console import write_bytes_atomic

_STORED = ("obs", "action", "reward", "next_obs", "terminated", "truncated")
"""The fields of a :class:`learn.mdp.rollout.Transition` stored as the dataset's ``FIELDS``, in order."""


def write_scripted_dataset(directory: str | Path, instances: int, seed: int = 0,
                           scenario: str | None = None, shield: bool = False) -> dict:
    """Play full throttle (behind the shield if ``shield``) on ``instances`` initial states, store
    the successes; return the summary."""
    directory = Path(directory)
    env = wrapped(gym.make("LayeredTraffic-v0", scenario=scenario), shield=shield)
    throttle = np.ones(env.action_space.shape[0], dtype=np.float32)  # full throttle
    records, seconds = [], []
    for index in range(instances):
        start = time.perf_counter()
        obs, info = env.reset(seed=seed + index)
        episode = list(rollout(env, lambda _: throttle, obs, info))
        solved = bool(episode[-1].next_info["success"])
        if solved:
            write_episode(directory, index, {k: np.array([getattr(t, name) for t in episode], dtype=FIELDS[k][0])
                                             for k, name in zip(FIELDS, _STORED, strict=True)})
        seconds.append(time.perf_counter() - start)
        records.append({"index": index, "seed": seed + index, "status": "solved" if solved else "failed",
                        "seconds": round(seconds[-1], 6), "steps": len(episode) if solved else None})
    solved_steps = [r["steps"] for r in records if r["status"] == "solved"]
    summary = {"instances": instances, "solved": len(solved_steps), "solve_rate": len(solved_steps) / instances,
               "seconds_median": float(np.median(seconds)), "seconds_p90": float(np.percentile(seconds, 90)),
               "transitions": int(sum(solved_steps))}
    # "generator" keeps the name the module had when such datasets were first made (learn.data.dataset does too).
    generator = "learn.scripted (full throttle" + (" behind the shield" if shield else "") + ", not the solver)"
    atomic_write_json(directory / "config.json", {"generator": generator, "instances": instances, "seed": seed,
                                                  "scenario": scenario, "shield": shield})
    write_bytes_atomic(directory / "records.jsonl", "".join(_json_line(r) for r in records).encode(), parents=True)
    atomic_write_json(directory / "summary.json", summary)
    return summary


def _json_line(record: dict) -> str:
    return json.dumps(record, sort_keys=True) + "\n"
