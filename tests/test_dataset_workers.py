"""learn.data.workers.run_local: a worker is killed only when it overruns its limit, never when its
result is already waiting while the caller was busy with another one (regression: such a result
was recorded as a killed timeout); a worker is ended at its CPU limit, and one that waits at the
wall-clock backstop; workers start with the caller's modules already loaded
(regression: each re-imported them). A Ray address where no Ray server answers is refused within
RAY_CONNECT_SECONDS, exit 2 (regression: ``learn dataset --ray nonsense:1`` hung)."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager

import pytest

from learn.cli import main
from learn.data import workers
from learn.data.workers import (
    CPU_KILLED,
    GRACE_SECONDS,
    RAY_CONNECT_SECONDS,
    WALL_KILLED,
    RayUnreachable,
    check_ray_address,
    run_local,
)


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


def burn_task(index: int, seed: int, seconds: float) -> dict:
    """A task of ``seconds`` CPU seconds."""
    end = time.process_time() + seconds
    while time.process_time() < end:
        pass
    return {"record": {"index": index, "seed": seed, "status": "solved", "steps": 1, "seconds": seconds},
            "arrays": None}


@pytest.mark.slow
def test_a_waiting_worker_is_killed_by_the_wall_clock_backstop(monkeypatch):
    monkeypatch.setattr(workers, "GRACE_SECONDS", 0.2)
    monkeypatch.setattr(workers, "WALL_FACTOR", 1.0)
    list(run_local([(1, 0, 0.0)], 1, 30.0, sleep_task))  # the fork server started (its imports are not timed)
    began = time.monotonic()
    out = [m["record"] for m in run_local([(0, 7, 30.0)], 1, 0.3, sleep_task)]
    assert [(r["index"], r["seed"], r["status"], r["detail"]) for r in out] == [(0, 7, "timeout", WALL_KILLED)]
    assert time.monotonic() - began < 10


def test_a_computing_worker_is_ended_at_its_cpu_limit(monkeypatch):
    """The limit is CPU seconds (learn's budgets do not depend on the load): the kernel ends the
    worker after timeout + GRACE_SECONDS CPU seconds (rounded up to a whole second)."""
    monkeypatch.setattr(workers, "GRACE_SECONDS", 0.2)
    out = [m["record"] for m in run_local([(0, 7, 30.0)], 1, 0.3, burn_task)]
    assert [(r["index"], r["seed"], r["status"], r["detail"]) for r in out] == [(0, 7, "timeout", CPU_KILLED)]
    assert out[0]["seconds"] < 10


PROBE = '''
import os
with open(os.environ["PROBE_LOG"], "a") as log:
    log.write(f"{os.getpid()}\\n")

def task(index, seed):
    return {"record": {"index": index, "seed": seed, "pid": os.getpid()}, "arrays": None}
'''

CALLER = '''
import probe
from learn.data.workers import run_local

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


def closed_port() -> int:
    """A port of 127.0.0.1 where nothing listens (bound, then released)."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


@contextmanager
def server(reply: bytes) -> Iterator[int]:
    """A real TCP server on 127.0.0.1 that sends ``reply`` (b"": nothing) to every connection and
    keeps it open; its port."""
    listener = socket.create_server(("127.0.0.1", 0))
    listener.settimeout(0.05)
    stop, held = threading.Event(), []

    def serve() -> None:
        while not stop.is_set():
            try:
                conn, _ = listener.accept()
            except TimeoutError:
                continue
            held.append(conn)
            conn.sendall(reply)

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    try:
        yield listener.getsockname()[1]
    finally:
        stop.set()
        thread.join()
        for conn in held:
            conn.close()
        listener.close()


def test_an_address_where_nothing_answers_exits_2_in_time(tmp_path, capsys):
    port = closed_port()
    reasons = {"nonsense:1": "the host nonsense does not resolve", f"127.0.0.1:{port}": "(Connection refused)",
               f"ray://127.0.0.1:{port}": "(Connection refused)"}
    for address, reason in reasons.items():
        began = time.monotonic()
        assert main(["dataset", "--ray", address, "--instances", "1", "--out", str(tmp_path / "d"),
                     "--no-progress"]) == 2
        assert time.monotonic() - began < RAY_CONNECT_SECONDS + 5
        err = capsys.readouterr().err
        assert err.startswith(f"learn dataset: Ray address {address}: ") and reason in err, err
        assert not (tmp_path / "d").exists()  # refused before anything is written


def test_auto_checks_the_address_in_ray_address(tmp_path, capsys, monkeypatch):
    port = closed_port()
    monkeypatch.setenv("RAY_ADDRESS", f"127.0.0.1:{port}")
    assert main(["dataset", "--ray", "auto", "--instances", "1", "--out", str(tmp_path / "d")]) == 2
    assert (f"learn dataset: Ray address auto (RAY_ADDRESS=127.0.0.1:{port}): no Ray server answers at "
            f"127.0.0.1:{port} (Connection refused)") in capsys.readouterr().err


def test_a_server_that_is_not_ray_is_refused_within_the_limit():
    for reply, reason in ((b"", "no answer within 0.5 s"),  # accepts, never answers (a firewall, a proxy)
                          (b"HTTP/1.1 400 Bad Request\r\n\r\n", "is not a gRPC server")):
        with server(reply) as port:
            began = time.monotonic()
            with pytest.raises(RayUnreachable, match=reason):
                check_ray_address(f"127.0.0.1:{port}", 0.5)
            assert time.monotonic() - began < 2


@pytest.mark.parametrize("address", ["nonsense", "h:0", "h:65536", "http://h:1", "ray://h", "h:1:2", ""])
def test_a_malformed_ray_address_is_a_usage_error(address, tmp_path, capsys):
    with pytest.raises(SystemExit) as usage:
        main(["dataset", "--ray", address, "--instances", "1", "--out", str(tmp_path / "d")])
    assert usage.value.code == 2
    assert "expected local, auto, HOST:PORT or ray://HOST:PORT" in capsys.readouterr().err
