"""learn.data.dataset.run_local: a worker is killed only when it overruns its limit, never when its
result is already waiting while the caller was busy with another one (regression: such a result
was recorded as a killed timeout); workers start with the caller's modules already loaded
(regression: each re-imported them)."""

from __future__ import annotations

import os
import subprocess
import sys
import time

import pytest

from learn.data import dataset
from learn.data.dataset import GRACE_SECONDS, run_local


def sleep_task(index: int, seed: int, seconds: float) -> dict:
    """A task of ``seconds`` that returns a record (module level: the worker imports it)."""
    time.sleep(seconds)
    return {"record": {"index": index, "seed": seed, "status": "solved", "steps": 1, "seconds": seconds},
            "arrays": None}


@pytest.mark.slow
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
    list(run_local([(1, 0, 0.0)], 1, 30.0, sleep_task))  # the fork server started (its imports are not timed)
    began = time.monotonic()
    out = [m["record"] for m in run_local([(0, 7, 30.0)], 1, 0.3, sleep_task)]
    assert [(r["index"], r["seed"], r["status"], r["detail"]) for r in out] == [(0, 7, "timeout", "killed")]
    assert time.monotonic() - began < 10


PROBE = '''
import os
with open(os.environ["PROBE_LOG"], "a") as log:
    log.write(f"{os.getpid()}\\n")

def task(index, seed):
    return {"record": {"index": index, "seed": seed, "pid": os.getpid()}, "arrays": None}
'''

CALLER = '''
import probe
from learn.data.dataset import run_local

if __name__ == "__main__":
    print(sorted(m["record"]["index"] for m in run_local([(i, 0) for i in range(3)], 2, 30.0, probe.task)))
'''


@pytest.mark.slow
def test_workers_start_with_the_callers_modules_loaded(tmp_path):
    """The fork server imports what the caller has imported, once; a child does not import it again
    (each child re-importing the caller's modules cost about 2 s per instance for `learn`)."""
    (tmp_path / "probe.py").write_text(PROBE)
    (tmp_path / "caller.py").write_text(CALLER)
    log = tmp_path / "imports.log"
    env = {**os.environ, "PROBE_LOG": str(log), "PYTHONPATH": os.pathsep.join([str(tmp_path), *sys.path])}
    done = subprocess.run([sys.executable, str(tmp_path / "caller.py")], env=env, capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[0, 1, 2]"
    assert len(log.read_text().split()) == 2  # the caller and the fork server, no child
