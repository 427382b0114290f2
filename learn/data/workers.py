"""Solver tasks in worker processes (docs/dataset.md, "Determinism"): a killable local pool and Ray.

A *task* is a tuple whose first two items are an instance's index and reset seed; its function
(``learn.data.dataset.solve_task`` or ``solve_state_task``) returns ``{"record": ..., "arrays": ...}``
(docs/dataset-format.md). :func:`run_local` runs each task in a fresh process and ends one that
overruns its limit (CPU seconds) by :data:`GRACE_SECONDS` CPU seconds (the kernel's ``RLIMIT_CPU``,
which a loaded machine does not bring forward), or that runs :data:`WALL_FACTOR` times as many
wall-clock seconds; :func:`run_ray` runs the same tasks as Ray tasks, with the same limits. Both
yield the results in completion order, an ended task as a ``timeout`` record with ``detail``
:data:`CPU_KILLED` or :data:`WALL_KILLED`. ``learn dataset``, ``learn eval --solver`` and ``learn
dagger`` use them.

A Ray address (:func:`ray_endpoint`) is ``local`` (a new local instance), ``auto`` (Ray's own lookup:
``RAY_ADDRESS``, else the cluster ``ray start`` started here), ``HOST:PORT`` (a cluster's head) or
``ray://HOST:PORT`` (Ray Client). :func:`connect_ray` refuses one whose host does not resolve, or
does not answer the opening of a gRPC connection (the protocol of both Ray servers: HTTP/2, whose
server replies with a SETTINGS frame), within :data:`RAY_CONNECT_SECONDS`, before Ray is started:
``ray.init`` itself waits for minutes, also where a firewall or proxy accepts the TCP connection
and never answers.
"""

from __future__ import annotations

import math
import multiprocessing
import os
import re
import resource
import signal
import socket
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Iterable
from multiprocessing.connection import Connection, wait
from typing import Any

GRACE_SECONDS = 2.0
"""A worker process that has used this many CPU seconds more than its instance's limit is killed
(the limit itself, in CPU seconds of the solving thread, is enforced cooperatively by the plan
search and z3: learn.data.solver; the kill, the kernel's ``RLIMIT_CPU``, catches whatever overruns it)."""

WALL_FACTOR = 10.0
"""A worker still running after this many times its limit plus :data:`GRACE_SECONDS` in wall-clock
seconds is killed too: a backstop for one that waits without computing, far enough that a loaded
machine (which stretches the wall-clock time of a CPU budget) does not reach it."""

RAY_CONNECT_SECONDS = 10.0
"""A Ray address's host must resolve and answer the opening of a gRPC connection within this many seconds."""

_HTTP2_OPENING = b"PRI * HTTP/2.0\r\n\r\nSM\r\n\r\n" + bytes([0, 0, 0, 4, 0, 0, 0, 0, 0])
"""The client's connection preface of HTTP/2 (RFC 9113, section 3.4) and an empty SETTINGS frame."""

Task = Callable[..., dict[str, Any]]

_ENDPOINT = re.compile(r"(ray://)?(?P<host>[A-Za-z0-9._-]{1,253}|\[[0-9A-Fa-f:.]{2,45}\]):(?P<port>[0-9]{1,5})")


class RayUnreachable(ValueError):
    """A Ray address where nothing answers (the message names it)."""


def _timed_out(index: int, seed: int, seconds: float, detail: str) -> dict[str, Any]:
    return {"record": {"index": index, "seed": seed, "status": "timeout", "seconds": round(seconds, 6),
                       "cpu_seconds": None, "steps": None, "detail": detail}, "arrays": None}


CPU_KILLED = "killed: over its CPU limit"
WALL_KILLED = "killed: over the wall-clock backstop"


def _limit_cpu(seconds: float) -> None:
    """Let the kernel end this process (SIGXCPU) once it has used ``seconds`` more CPU seconds; no core file."""
    soft = math.ceil(time.process_time() + seconds)
    _, hard = resource.getrlimit(resource.RLIMIT_CPU)
    if hard != resource.RLIM_INFINITY:
        soft = min(soft, hard - 1)
    resource.setrlimit(resource.RLIMIT_CPU, (soft, soft + 1))
    resource.setrlimit(resource.RLIMIT_CORE, (0, resource.getrlimit(resource.RLIMIT_CORE)[1]))


def _cpu_limited(cpu_limit: float, function: Task, *task: Any) -> dict[str, Any]:
    """``function(*task)`` in a process that the kernel ends after ``cpu_limit`` more CPU seconds."""
    _limit_cpu(cpu_limit)
    return function(*task)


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


def _run_one(conn: Connection, task: tuple, function: Task, cpu_limit: float) -> None:
    try:
        conn.send(_cpu_limited(cpu_limit, function, *task))
    except BrokenPipeError:  # the parent is gone (killed): stop quietly
        pass


def run_local(tasks: Iterable[tuple], workers: int, timeout: float, function: Task) -> Iterable[dict[str, Any]]:
    """Results of ``function(*task)`` in completion order, ``workers`` processes at once; ``timeout``
    (CPU seconds) is each task's limit: its process is ended after ``timeout + GRACE_SECONDS`` CPU
    seconds, or that many wall-clock seconds times ``WALL_FACTOR``."""
    ctx = multiprocessing.get_context("forkserver")
    ctx.set_forkserver_preload(_loaded_modules())  # this module and the function's among them
    pending = deque(tasks)
    running: dict[Connection, tuple[Any, tuple, float]] = {}
    cpu_limit = timeout + GRACE_SECONDS
    wall_limit = WALL_FACTOR * cpu_limit
    try:
        while pending or running:
            while pending and len(running) < workers:
                task = pending.popleft()
                conn, child = ctx.Pipe(duplex=False)
                process = ctx.Process(target=_run_one, args=(child, task, function, cpu_limit), daemon=True)
                process.start()
                child.close()
                running[conn] = (process, task, time.monotonic())
            deadline = min(started for _, _, started in running.values()) + wall_limit
            for conn in wait(list(running), timeout=max(0.0, deadline - time.monotonic())):
                process, task, started = running.pop(conn)
                try:
                    message = conn.recv()
                except EOFError:  # the process died (its CPU limit, out of memory, a signal): not retried
                    process.join()
                    message = (_timed_out(task[0], task[1], time.monotonic() - started, CPU_KILLED)
                               if process.exitcode == -signal.SIGXCPU else
                               {"record": {"index": task[0], "seed": task[1], "status": "invalid", "steps": None,
                                           "seconds": round(time.monotonic() - started, 6), "cpu_seconds": None,
                                           "detail": f"worker died (exit code {process.exitcode})"},
                                "arrays": None})
                finally:
                    process.join()
                    conn.close()
                yield message
            now = time.monotonic()
            for conn, (process, task, started) in list(running.items()):
                # a result already in the pipe (sent while the caller handled another) is kept
                if now > started + wall_limit and not conn.poll():
                    process.kill()
                    process.join()
                    conn.close()
                    del running[conn]
                    yield _timed_out(task[0], task[1], now - started, WALL_KILLED)
    finally:
        for process, _, _ in running.values():
            process.kill()
            process.join()


# --- Ray: the same tasks as Ray tasks ------------------------------------------------------------


def run_ray(tasks: Iterable[tuple], address: str, timeout: float, workers: int,
            function: Task) -> Iterable[dict[str, Any]]:
    """Results of ``function(*task)`` as Ray tasks on ``address`` (:func:`connect_ray`), with the
    limits of :func:`run_local`: a task's worker process is ended by the kernel after ``timeout +
    GRACE_SECONDS`` CPU seconds, and cancelled (its worker killed) after ``WALL_FACTOR`` times that
    in wall-clock seconds. Every task gets a fresh worker process (``max_calls=1``), as locally, so
    the results are the same."""
    connect_ray(address, workers)
    import ray
    from ray.exceptions import WorkerCrashedError

    remote = ray.remote(max_retries=0, num_cpus=1, max_calls=1)(_cpu_limited)
    slots = max(1, int(ray.cluster_resources().get("CPU", 1)))
    cpu_limit = timeout + GRACE_SECONDS
    wall_limit = WALL_FACTOR * cpu_limit
    pending = deque(tasks)
    running: dict[Any, tuple[tuple, float]] = {}
    while pending or running:
        while pending and len(running) < slots:
            task = pending.popleft()
            running[remote.remote(cpu_limit, function, *task)] = (task, time.monotonic())
        deadline = min(started for _, started in running.values()) + wall_limit
        done, _ = ray.wait(list(running), num_returns=1, timeout=max(0.0, deadline - time.monotonic()))
        for ref in done:
            task, started = running.pop(ref)
            try:
                yield ray.get(ref)
            except WorkerCrashedError:  # the kernel ended it at its CPU limit
                yield _timed_out(task[0], task[1], time.monotonic() - started, CPU_KILLED)
        now = time.monotonic()
        for ref, (task, started) in list(running.items()):
            if now > started + wall_limit:
                ray.cancel(ref, force=True)
                running.pop(ref)
                yield _timed_out(task[0], task[1], now - started, WALL_KILLED)


def ray_endpoint(address: str) -> tuple[str, int] | None:
    """The host and port that a Ray address names; None for ``local`` and ``auto`` (no fixed one).
    ValueError for anything else than ``local``, ``auto``, ``HOST:PORT`` and ``ray://HOST:PORT``."""
    if address in ("local", "auto"):
        return None
    match = _ENDPOINT.fullmatch(address)
    if match is None or not 0 < int(match["port"]) < 65536:
        raise ValueError(f"{address!r}: expected local, auto, HOST:PORT or ray://HOST:PORT (e.g. 10.0.0.5:6379),"
                         " a port from 1 to 65535")
    return match["host"].strip("[]"), int(match["port"])


def check_ray_address(address: str, seconds: float = RAY_CONNECT_SECONDS) -> None:
    """Raise :class:`RayUnreachable` unless the host of ``address`` resolves and a server on its port
    answers the opening of an HTTP/2 connection with a SETTINGS frame, within ``seconds`` in all
    (``auto``: the address in ``RAY_ADDRESS``, if set; ``local``: nothing to check)."""
    shown, named = address, os.environ.get("RAY_ADDRESS", "")
    if address == "auto" and named not in ("", "auto", "local"):
        address, shown = named, f"auto (RAY_ADDRESS={named})"
    try:
        endpoint = ray_endpoint(address)
    except ValueError as error:
        raise RayUnreachable(f"Ray address {shown}: {error}") from None
    if endpoint is None:
        return
    host, port = endpoint
    deadline = time.monotonic() + seconds
    found: dict[str, Any] = {}

    def resolve() -> None:
        try:
            found["addresses"] = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
        except (OSError, UnicodeError) as error:
            found["error"] = error

    lookup = threading.Thread(target=resolve, daemon=True)  # getaddrinfo has no timeout of its own
    lookup.start()
    lookup.join(seconds)
    if "addresses" not in found:
        reason = found["error"] if "error" in found else f"no answer within {seconds:g} s"
        raise RayUnreachable(f"Ray address {shown}: the host {host} does not resolve ({reason})")
    reason = f"no answer within {seconds:g} s"
    for family, kind, proto, _, where in found["addresses"]:
        left = deadline - time.monotonic()
        if left <= 0:
            break
        try:
            with socket.socket(family, kind, proto) as probe:
                probe.settimeout(left)
                probe.connect(where)
                probe.sendall(_HTTP2_OPENING)
                header = b""
                while len(header) < 9:
                    probe.settimeout(max(deadline - time.monotonic(), 1e-3))
                    chunk = probe.recv(9 - len(header))
                    if not chunk:
                        break
                    header += chunk
            if len(header) == 9 and header[3] == 4:  # a frame of type SETTINGS: an HTTP/2 server
                return
            reason = (f"the server there is not a gRPC server (it answered {header[:9]!r})" if header
                      else "the connection closed without an answer")
        except TimeoutError:
            reason = f"no answer within {seconds:g} s"
        except OSError as error:
            reason = error.strerror or str(error)
    raise RayUnreachable(f"Ray address {shown}: no Ray server answers at {host}:{port} ({reason}); is the Ray"
                         " cluster running there?")


def connect_ray(address: str, workers: int) -> None:
    """Join the Ray cluster at ``address`` (``local``: start a new local instance with ``workers``
    CPUs) unless this process has already; :class:`RayUnreachable` (after at most
    :data:`RAY_CONNECT_SECONDS`) if nothing answers there."""
    if "ray" in sys.modules and sys.modules["ray"].is_initialized():
        return
    check_ray_address(address)
    import ray

    cpus = {"num_cpus": workers} if address == "local" else {}
    try:
        ray.init(address=address, include_dashboard=False, log_to_driver=False, **cpus)
    except ConnectionError as error:  # e.g. auto with no cluster running
        raise RayUnreachable(f"Ray address {address}: {error}") from None
