"""A time limit on a whole command, for the parts that do not watch the clock themselves.

The search reads the clock as it goes (``swa.search.Limits``) and stops with its best answer.
Reading, checking and compiling a model do not; :func:`alarm` bounds them with the process's
real-time timer (``SIGALRM``): when it rings, :class:`TimeUp` is raised wherever the main thread
is. Only a command line uses it (one timer per process, main thread only); elsewhere, or where
the platform has no such timer, it does nothing.
"""

from __future__ import annotations

import signal
import sys
from collections.abc import Iterator
from contextlib import contextmanager

RETRY_SECONDS = 0.01
"""How soon the alarm rings again after a ring whose exception did not stop the block."""


def _in_unraisable_hook(frame) -> bool:
    """Whether ``frame`` or a caller of it runs ``sys.unraisablehook`` (a Python function or a
    ``functools.partial`` of one; the default hook is C and has no frame)."""
    hook = sys.unraisablehook
    code = getattr(getattr(hook, "func", hook), "__code__", None)
    while code is not None and frame is not None:
        if frame.f_code is code:
            return True
        frame = frame.f_back
    return False


class TimeUp(BaseException):
    """The time limit rang. A ``BaseException``, as ``KeyboardInterrupt`` is, so that no
    ``except Exception`` on the way mistakes it for a failure of the code it interrupts."""


@contextmanager
def alarm(seconds: float | None) -> Iterator[None]:
    """Raise :class:`TimeUp` in the main thread after ``seconds`` (None: never) until the block ends."""
    if seconds is None or not hasattr(signal, "setitimer"):
        yield
        return

    def ring(signum, frame) -> None:
        # Raised where the main thread happens to be: inside a garbage-collector callback or a
        # __del__, Python hands the exception to sys.unraisablehook and goes on. The timer is set
        # again first, so that a swallowed TimeUp rings again RETRY_SECONDS later, until one stops
        # the block; it does not ring inside a hook written in Python (pytest's), which would
        # lose it and report its own failure.
        signal.setitimer(signal.ITIMER_REAL, RETRY_SECONDS)
        if not _in_unraisable_hook(frame):
            raise TimeUp

    try:
        previous = signal.signal(signal.SIGALRM, ring)
    except ValueError:  # not the main thread: no timer
        yield
        return
    signal.setitimer(signal.ITIMER_REAL, max(seconds, 1e-6))
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
