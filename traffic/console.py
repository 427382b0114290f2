"""What the ``traffic`` and ``learn`` commands print about themselves: progress and exit status.

* :class:`Progress`: on a terminal one live line, redrawn in place; otherwise (a log file, a pipe)
  a plain line every :data:`LOG_INTERVAL` seconds and a last one at the end (none for a job shorter
  than that), never a carriage return. ``LAYERED_PROGRESS_SECONDS`` overrides the interval of plain lines.
* :class:`HelpFormatter` (defaults in ``--help``) and argument types that refuse what cannot be
  meant: a timeout that is not finite and positive, a count below 1, a negative seed;
* :func:`run_main`: the exit codes of docs/design.md around a command's ``main``. Bad input is
  handled by the commands (exit 2); whatever escapes them is a bug and exits 70, never 1 (1 is a
  proven negative answer). Ctrl-C exits 130.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
import traceback
from collections.abc import Callable
from typing import Any, TextIO

LOG_INTERVAL = 10.0
"""Seconds between plain progress lines when the output is not a terminal."""
LIVE_INTERVAL = 0.2
INTERNAL_ERROR = 70


class Progress:
    """``update`` as often as you like: the line is redrawn at most every interval."""

    def __init__(self, what: str, total: int | None = None, unit: str = "", stream: TextIO | None = None,
                 enabled: bool = True) -> None:
        self.what, self.total, self.unit = what, total, unit
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = enabled
        self.live = enabled and _isatty(self.stream)
        env = os.environ.get("LAYERED_PROGRESS_SECONDS")
        self.interval = LIVE_INTERVAL if self.live else float(env) if env else LOG_INTERVAL
        self.start = time.monotonic()
        self.next = self.start + (0.0 if self.live else self.interval)
        self.done: int | None = None
        self.note = ""
        self._width = 0
        self._shown = False

    def update(self, done: int | None = None, note: str | None = None, force: bool = False) -> None:
        """Record ``done`` (out of ``total``) and a note; show them if the interval has passed."""
        if done is not None:
            self.done = done
        if note is not None:
            self.note = note
        now = time.monotonic()
        if self.enabled and (force or now >= self.next):
            self.next = now + self.interval
            self._show(self.line())

    def due(self) -> bool:
        """Whether the next :meth:`update` would be shown (to skip work that only feeds the line)."""
        return self.enabled and time.monotonic() >= self.next

    def line(self) -> str:
        """``what: done/total unit (pct%), note, m:ss`` (the parts that are known)."""
        parts = []
        if self.done is not None:
            count = f"{self.done}" if self.total is None else f"{self.done}/{self.total}"
            parts.append(f"{count}{' ' + self.unit if self.unit else ''}"
                         + (f" ({100 * self.done / self.total:.0f}%)" if self.total else ""))
        if self.note:
            parts.append(self.note)
        parts.append(_clock(time.monotonic() - self.start))
        return f"{self.what}: {', '.join(parts)}"

    def _show(self, text: str) -> None:
        self._shown = True
        if self.live:
            self.stream.write("\r" + text.ljust(self._width))
            self._width = len(text)
        else:
            self.stream.write(text + "\n")
        self.stream.flush()

    def close(self, note: str | None = None) -> None:
        """Erase the live line; in a log that got progress lines, write the last state as one more."""
        if not self._shown:
            return
        if note is not None:
            self.note = note
        if self.live:
            self.stream.write("\r" + " " * self._width + "\r")
            self.stream.flush()
        else:
            self._show(self.line())

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def search_progress(what: str, enabled: bool = True) -> tuple[Progress, Callable[[Any], None]]:
    """A progress line for a plan search and the callback that feeds it ``swa.check``'s statistics."""
    line = Progress(what, unit="states explored", enabled=enabled)
    return line, lambda stats: line.update(stats.states_explored, f"{stats.states_stored} stored")


def _isatty(stream: TextIO) -> bool:
    try:
        return stream.isatty()
    except (AttributeError, ValueError):
        return False


def _clock(seconds: float) -> str:
    minutes, secs = divmod(int(seconds), 60)
    return f"{minutes}:{secs:02d}"


def run_main(prog: str, main: Callable[[list[str] | None], int], argv: list[str] | None = None) -> int:
    """``main(argv)`` with exit 70 for an internal error (a bug) and 130 for Ctrl-C."""
    try:
        return main(argv)
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # noqa: BLE001  (whatever escapes the command is a bug)
        print(f"{prog}: internal error (a bug, not an answer about the input): {type(exc).__name__}: {exc}",
              file=sys.stderr)
        print("".join(traceback.format_exception(exc)), end="", file=sys.stderr)
        return INTERNAL_ERROR


# --- command-line arguments ------------------------------------------------------------------


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """``--help`` shows each option's default, except for flags and options without one."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        default = action.default
        if default is None or default is False or default == argparse.SUPPRESS or "%(default)" in text \
                or not action.option_strings:
            return text
        return f"{text} (default: %(default)s)"


def positive_seconds(text: str) -> float:
    """An argparse type: a finite number of seconds above 0 (``--timeout``)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r} (expected seconds, e.g. 30 or 0.5)") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"{text}: expected a finite number of seconds above 0")
    return value


def positive_int(text: str) -> int:
    """An argparse type: a whole number of at least 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a whole number: {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text}: expected a whole number of at least 1")
    return value


def seed_number(text: str) -> int:
    """An argparse type: a reset seed, a whole number from 0 to 2**32 - 1 (numpy's and Gymnasium's range)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a whole number: {text!r}") from None
    if not 0 <= value < 2**32:
        raise argparse.ArgumentTypeError(f"{text}: expected a seed from 0 to {2**32 - 1}")
    return value
