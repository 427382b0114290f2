"""Solver tasks in worker processes (docs/dataset.md, "Determinism"): a killable local pool and Ray.

A *task* is a tuple whose first two items are an instance's index and reset seed; its function
(``learn.data.dataset.solve_task`` or ``solve_state_task``) returns ``{"record": ..., "arrays": ...}``
(docs/dataset-format.md). :func:`run_local` runs each task in a fresh process and kills one that
overruns its limit by :data:`GRACE_SECONDS`; :func:`run_ray` runs the same tasks as Ray tasks. Both
yield the results in completion order, a killed task as a ``timeout`` record with ``detail:
"killed"``. ``learn dataset``, ``learn eval --solver`` and ``learn dagger`` use them.
"""

from __future__ import annotations

import multiprocessing
import sys
import time
from collections import deque
from collections.abc import Callable, Iterable
from multiprocessing.connection import Connection, wait
from typing import Any

GRACE_SECONDS = 2.0
"""A worker still busy this long after its instance's limit is killed (the limit itself is
enforced cooperatively by the plan search and z3; the kill catches whatever overruns it)."""

Task = Callable[..., dict[str, Any]]


def _timed_out(index: int, seed: int, seconds: float) -> dict[str, Any]:
    return {"record": {"index": index, "seed": seed, "status": "timeout", "seconds": round(seconds, 6),
                       "steps": None, "detail": "killed"}, "arrays": None}


# --- local workers: a fresh process per instance, killed on overrun -------------------------------
#
# One process per instance, forked from a server that has imported everything: cheap, killable,
# and deterministic. z3's models depend on what the process solved before (its term table), so
# a long-lived worker would make an episode depend on which instances shared its process.


def _loaded_modules() -> list[str]:
    """The modules this process has loaded, in the order it loaded them: the fork server's preload.

    Each child of the server runs the caller's main script again (multiprocessing's main-module
    fix-up; the server's own ``"__main__"`` preload never happens in Python 3.11, which looks for
    a key its preparation data does not have), and unpickles its task's function, importing its
    module. With the caller's modules already in the server, both find them loaded: before, each
    child imported them again, about 2 s per instance for ``learn`` (docs/dataset.md)."""
    return [name for name, module in sys.modules.items()
            if name not in ("__main__", "__mp_main__") and getattr(module, "__spec__", None) is not None]


def _run_one(conn: Connection, task: tuple, function: Task) -> None:
    try:
        conn.send(function(*task))
    except BrokenPipeError:  # the parent is gone (killed): stop quietly
        pass


def run_local(tasks: Iterable[tuple], workers: int, timeout: float, function: Task) -> Iterable[dict[str, Any]]:
    """Results of ``function(*task)`` in completion order, ``workers`` processes at once."""
    ctx = multiprocessing.get_context("forkserver")
    ctx.set_forkserver_preload(_loaded_modules())  # this module and the function's among them
    pending = deque(tasks)
    running: dict[Connection, tuple[Any, tuple, float]] = {}
    try:
        while pending or running:
            while pending and len(running) < workers:
                task = pending.popleft()
                conn, child = ctx.Pipe(duplex=False)
                process = ctx.Process(target=_run_one, args=(child, task, function), daemon=True)
                process.start()
                child.close()
                running[conn] = (process, task, time.monotonic())
            deadline = min(started for _, _, started in running.values()) + timeout + GRACE_SECONDS
            for conn in wait(list(running), timeout=max(0.0, deadline - time.monotonic())):
                process, task, started = running.pop(conn)
                try:
                    message = conn.recv()
                except EOFError:  # the process died (out of memory, a signal): recorded, not retried
                    message = {"record": {"index": task[0], "seed": task[1], "status": "invalid", "steps": None,
                                          "seconds": round(time.monotonic() - started, 6),
                                          "detail": f"worker died (exit code {process.exitcode})"},
                               "arrays": None}
                finally:
                    process.join()
                    conn.close()
                yield message
            now = time.monotonic()
            for conn, (process, task, started) in list(running.items()):
                # a result already in the pipe (sent while the caller handled another) is kept
                if now > started + timeout + GRACE_SECONDS and not conn.poll():
                    process.kill()
                    process.join()
                    conn.close()
                    del running[conn]
                    yield _timed_out(task[0], task[1], now - started)
    finally:
        for process, _, _ in running.values():
            process.kill()
            process.join()


# --- Ray: the same tasks as Ray tasks ------------------------------------------------------------


def run_ray(tasks: Iterable[tuple], address: str, timeout: float, workers: int,
            function: Task) -> Iterable[dict[str, Any]]:
    """Results of ``function(*task)`` as Ray tasks; an overrunning task is cancelled (its worker
    killed). ``address`` ``local`` starts a local Ray instance with ``workers`` CPUs. Every task
    gets a fresh worker process (``max_calls=1``), as locally, so the results are the same."""
    import ray

    if not ray.is_initialized():
        if address == "local":
            ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
        else:
            ray.init(address=address, include_dashboard=False, log_to_driver=False)
    remote = ray.remote(max_retries=0, num_cpus=1, max_calls=1)(function)
    slots = max(1, int(ray.cluster_resources().get("CPU", 1)))
    pending = deque(tasks)
    running: dict[Any, tuple[tuple, float]] = {}
    while pending or running:
        while pending and len(running) < slots:
            task = pending.popleft()
            running[remote.remote(*task)] = (task, time.monotonic())
        deadline = min(started for _, started in running.values()) + timeout + GRACE_SECONDS
        done, _ = ray.wait(list(running), num_returns=1, timeout=max(0.0, deadline - time.monotonic()))
        for ref in done:
            running.pop(ref)
            yield ray.get(ref)
        now = time.monotonic()
        for ref, (task, started) in list(running.items()):
            if now > started + timeout + GRACE_SECONDS:
                ray.cancel(ref, force=True)
                running.pop(ref)
                yield _timed_out(task[0], task[1], now - started)
