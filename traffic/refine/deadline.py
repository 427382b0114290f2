"""Deadlines of the solver in wall-clock or in CPU seconds, and z3 held to them (docs/traffic.md,
"Time limits").

A :class:`Deadline` is a point on one of two clocks: ``time.monotonic`` (wall-clock seconds, the
``--timeout`` of the ``traffic`` and ``swa`` commands) or ``time.thread_time`` (CPU seconds of the
thread that solves: a budget that does not depend on the machine's load, which ``learn`` uses;
each solve runs in the main thread of its own worker process, and z3 solves in the calling thread,
so the thread's CPU time is the solve's, without the threads of a Ray worker's runtime).

z3's own ``timeout`` is wall-clock, and on a loaded machine a check then stops after fewer CPU
seconds than it was given; its ``rlimit`` does not depend on the load, but its units are z3's
internal operations, whose rate differs from problem to problem, so no number of them is a number
of seconds. :func:`bounded` therefore gives a check on the CPU clock no z3 timeout at all and a
watchdog thread instead, which reads the solving thread's CPU clock
(``time.pthread_getcpuclockid``) and interrupts z3 (``Context.interrupt``: the check returns
``unknown``) when it passes the deadline.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass

import z3


@dataclass(frozen=True)
class Deadline:
    at: float
    """The deadline, in seconds of :attr:`clock`."""
    cpu: bool = False
    """True: CPU seconds of the thread that made the deadline (``time.thread_time``); False: wall-clock
    seconds (``time.monotonic``)."""

    @classmethod
    def after(cls, seconds: float | None, cpu: bool = False) -> Deadline | None:
        """``seconds`` from now on the chosen clock; None (no deadline) for None."""
        return None if seconds is None else cls(_clock(cpu)() + seconds, cpu)

    @property
    def clock(self) -> Callable[[], float]:
        return _clock(self.cpu)

    def left(self) -> float:
        """Seconds of :attr:`clock` until the deadline (negative once it has passed)."""
        return self.at - self.clock()


def _clock(cpu: bool) -> Callable[[], float]:
    return time.thread_time if cpu else time.monotonic


@contextmanager
def bounded(solver: z3.Solver | z3.Optimize, deadline: Deadline | None) -> Iterator[None]:
    """Hold the checks of ``solver`` made inside the block to ``deadline`` (the caller returns
    ``unknown`` without checking once ``deadline.left() <= 0``): z3's wall-clock timeout for a
    wall-clock deadline, a watchdog on this thread's CPU clock for a CPU one."""
    if deadline is None:
        yield
        return
    if not deadline.cpu:
        solver.set(timeout=max(1, int(deadline.left() * 1000)))
        yield
        return
    cpu_clock = time.pthread_getcpuclockid(threading.get_ident())
    finished, lock = threading.Event(), threading.Lock()

    def watch() -> None:
        # a thread's CPU time grows at most as fast as the wall clock: sleeping the time left is safe
        while not finished.wait(max(0.001, deadline.at - time.clock_gettime(cpu_clock))):
            if time.clock_gettime(cpu_clock) >= deadline.at:
                with lock:
                    if not finished.is_set():  # z3 ignores an interrupt outside a check
                        solver.ctx.interrupt()
                return

    watchdog = threading.Thread(target=watch, name="cpu-deadline", daemon=True)
    watchdog.start()
    try:
        yield
    finally:
        with lock:
            finished.set()
        watchdog.join()
