"""learn.data.dataset.run_local: a worker is killed only when it overruns its limit, never when its
result is already waiting while the caller was busy with another one (regression: such a result
was recorded as a killed timeout)."""

from __future__ import annotations

import time

from learn.data import dataset
from learn.data.dataset import GRACE_SECONDS, run_local


def sleep_task(index: int, seed: int, seconds: float) -> dict:
    """A task of ``seconds`` that returns a record (module level: the worker imports it)."""
    time.sleep(seconds)
    return {"record": {"index": index, "seed": seed, "status": "solved", "steps": 1, "seconds": seconds},
            "arrays": None}


def test_a_finished_result_is_kept_while_the_caller_is_busy():
    timeout = 0.5
    tasks = [(0, 0, 0.2), (1, 0, 1.0)]  # the second ends within its limit plus grace
    out = []
    for message in run_local(tasks, 2, timeout, sleep_task):
        out.append(message["record"])
        if message["record"]["index"] == 0:  # busy past the second's deadline while it has finished
            time.sleep(timeout + GRACE_SECONDS + 0.5)
    assert [(r["index"], r["status"], r.get("detail")) for r in out] == [(0, "solved", None), (1, "solved", None)]


def test_an_overrunning_worker_is_still_killed(monkeypatch):
    monkeypatch.setattr(dataset, "GRACE_SECONDS", 0.2)
    began = time.monotonic()
    out = [m["record"] for m in run_local([(0, 7, 30.0)], 1, 0.3, sleep_task)]
    assert [(r["index"], r["seed"], r["status"], r["detail"]) for r in out] == [(0, 7, "timeout", "killed")]
    assert time.monotonic() - began < 10
