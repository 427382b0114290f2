"""The console kit of the ``swa``, ``traffic`` and ``learn`` commands (docs/design.md, "Exit codes").

It lives in ``swa``, the package every other one depends on, so that all three commands print,
exit and write files the same way:

* exit codes (:data:`EXIT_OK` ... :data:`EXIT_INTERRUPTED`) and :func:`run_main`, which turns what
  escapes a command into them: an exception is a bug and exits 70, never 1 (1 is a proven negative
  answer); Ctrl-C exits 130; a reader that went away (``| head``) exits 141 quietly;
* :class:`Progress`: on a terminal one live line, redrawn in place; otherwise (a log file, a pipe) a
  plain line every :data:`LOG_INTERVAL` seconds and a last one at the end (none for a job shorter
  than that), never a carriage return. ``LAYERED_PROGRESS_SECONDS`` overrides the interval;
* :class:`HelpFormatter` (defaults in ``--help``) and argument types that refuse what cannot be
  meant, quickly: limits that are not finite and positive, counts below 1, seeds outside numpy's
  range, numbers too long to read (a huge exponent is refused before it is expanded);
* :func:`write_atomic`: every output file is written to a temporary file in the target's folder,
  flushed to disk (fsync) and renamed over the target, keeping the mode of a file it replaces
  (a new file gets the usual mode, 0666 less the umask): a killed job never leaves half a file.

Argument parsing stays in the command-line modules; this module only gives them types.
"""

from __future__ import annotations

import argparse
import math
import os
import re
import stat
import sys
import tempfile
import time
import traceback
from collections.abc import Callable
from fractions import Fraction
from pathlib import Path
from typing import Any, TextIO

EXIT_OK = 0
EXIT_NEGATIVE = 1
"""A proven negative answer and nothing else."""
EXIT_BAD_INPUT = 2
EXIT_LIMIT = 3
EXIT_INTERNAL = 70
"""EX_SOFTWARE of sysexits.h: an internal error (a bug), never a verdict."""
EXIT_INTERRUPTED = 130
EXIT_BROKEN_PIPE = 141

LOG_INTERVAL = 10.0
"""Seconds between plain progress lines when the output is not a terminal."""
LIVE_INTERVAL = 0.2


# --- running a command -----------------------------------------------------------------------


def run_main(prog: str, main: Callable[[], int], *, traceback_shown: bool = True) -> int:
    """``main()`` with the exit codes of docs/design.md for what escapes it: 70 for an exception
    (a bug: one line naming it, then the traceback, or a hint to rerun with ``--debug`` when
    ``traceback_shown`` is false), 130 for Ctrl-C, 141 quietly for a closed output pipe."""
    try:
        return main()
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        # The reader (e.g. `| head`) went away: stop quietly, as a program killed by SIGPIPE would.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_BROKEN_PIPE
    except Exception as exc:  # noqa: BLE001  (whatever escapes the command is a bug)
        detail = str(exc).splitlines()[0] if str(exc) else ""
        hint = "" if traceback_shown else "; rerun with --debug for the traceback"
        print(f"{prog}: internal error (a bug, not an answer about the input{hint}): {type(exc).__name__}"
              f"{': ' + detail if detail else ''}", file=sys.stderr)
        if traceback_shown:
            print("".join(traceback.format_exception(exc)), end="", file=sys.stderr)
        return EXIT_INTERNAL


# --- progress --------------------------------------------------------------------------------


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
    """A progress line for a search and the callback that feeds it ``swa.check``'s statistics."""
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


MAX_NUMBER_CHARS = 100
"""Longest number accepted on a command line (digits, sign, point, exponent)."""
MAX_EXPONENT = 100
"""Largest decimal exponent accepted: ``1e999999999`` is refused before 10**999999999 is built."""
_DECIMAL = re.compile(r"[+-]?(\d+(\.\d*)?|\.\d+)([eE](?P<exp>[+-]?\d+))?")
_RATIO = re.compile(r"[+-]?\d+/\d+")


def exact_number(text: str) -> Fraction:
    """An argparse type: an exact rational written as a decimal (``0.5``, ``1e-3``) or a ratio (``3/2``),
    at most :data:`MAX_NUMBER_CHARS` long with an exponent of at most :data:`MAX_EXPONENT`."""
    s = text.strip()
    match = _DECIMAL.fullmatch(s)
    if len(s) > MAX_NUMBER_CHARS or not (match or _RATIO.fullmatch(s)):
        raise argparse.ArgumentTypeError(f"not a number: {text!r} (expected e.g. 1, 0.5, 1e-3 or 3/2)")
    if match and match["exp"] is not None and abs(int(match["exp"])) > MAX_EXPONENT:
        raise argparse.ArgumentTypeError(f"{text}: exponent beyond ±{MAX_EXPONENT} (expected e.g. 1, 0.5 or 3/2)")
    try:
        return Fraction(s)
    except ZeroDivisionError:
        raise argparse.ArgumentTypeError(f"{text}: division by zero (expected e.g. 1, 0.5 or 3/2)") from None


def exact_margin(text: str) -> Fraction:
    """An argparse type: an exact number of at least 0 (a distance added to a safety margin)."""
    value = exact_number(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"{text}: expected a number of at least 0 (a margin cannot be negative)")
    return value


def _float(text: str, expected: str) -> float:
    """``float(text)`` (``inf`` and ``nan`` included, for the caller's range check to refuse)."""
    try:
        if len(text) > MAX_NUMBER_CHARS:
            raise ValueError(text)
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r} (expected {expected})") from None


def positive_seconds(text: str) -> float:
    """An argparse type: a finite number of seconds above 0 (``--timeout``)."""
    value = _float(text, "seconds, e.g. 30 or 0.5")
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"{text}: expected a finite number of seconds above 0")
    return value


def positive_number(text: str) -> float:
    """An argparse type: a finite number above 0."""
    value = _float(text, "a finite number above 0")
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"{text}: expected a finite number above 0")
    return value


def nonnegative_number(text: str) -> float:
    """An argparse type: a finite number of at least 0 (``inf``, ``nan`` and negatives are refused)."""
    value = _float(text, "a finite number of at least 0")
    if not (math.isfinite(value) and value >= 0):
        raise argparse.ArgumentTypeError(f"{text}: expected a finite number of at least 0")
    return value


def rate(text: str) -> float:
    """An argparse type: a rate in [0, 1] (0.7 for 70%)."""
    value = _float(text, "a rate in [0, 1]")
    if not 0 <= value <= 1:
        raise argparse.ArgumentTypeError(f"{text}: expected a rate in [0, 1] (0.7 for 70%)")
    return value


def open_fraction(text: str) -> float:
    """An argparse type: a fraction strictly between 0 and 1."""
    value = _float(text, "a fraction strictly between 0 and 1")
    if not 0 < value < 1:
        raise argparse.ArgumentTypeError(f"expected a fraction strictly between 0 and 1, got {text!r}")
    return value


def _whole(text: str) -> int:
    s = text.strip()
    if len(s) > MAX_NUMBER_CHARS or not re.fullmatch(r"[+-]?\d+", s):
        raise argparse.ArgumentTypeError(f"not a whole number: {text!r}")
    return int(s)


def positive_int(text: str) -> int:
    """An argparse type: a whole number of at least 1."""
    value = _whole(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text}: expected a whole number of at least 1")
    return value


def nonnegative_int(text: str) -> int:
    """An argparse type: a whole number of at least 0."""
    value = _whole(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"{text}: expected a whole number of at least 0")
    return value


def seed_number(text: str) -> int:
    """An argparse type: a reset seed, a whole number from 0 to 2**32 - 1 (numpy's and Gymnasium's range)."""
    value = _whole(text)
    if not 0 <= value < 2**32:
        raise argparse.ArgumentTypeError(f"{text}: expected a seed from 0 to {2**32 - 1}")
    return value


# --- output files ----------------------------------------------------------------------------


def write_atomic(target: str | Path, write: Callable[[Path], None], *, parents: bool = False) -> None:
    """Call ``write(tmp)`` on a temporary file in the target's folder (same suffix, so that writers
    that go by it still can), fsync it, give it the mode of the file it replaces (a new file: 0666
    less the umask) and rename it to ``target``. On any error the temporary file is removed and
    ``target`` is untouched. ``parents``: create the missing folders of ``target`` first."""
    target = Path(target)
    if parents:
        target.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=target.suffix or ".tmp")
    os.close(fd)
    tmp = Path(name)
    try:
        write(tmp)
        with open(tmp, "rb+") as f:
            os.fsync(f.fileno())
        tmp.chmod(_mode_for(target))
        os.replace(tmp, target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_bytes_atomic(target: str | Path, data: bytes, *, parents: bool = False) -> None:
    write_atomic(target, lambda tmp: tmp.write_bytes(data), parents=parents)


def write_text_atomic(target: str | Path, text: str, *, parents: bool = False) -> None:
    write_atomic(target, lambda tmp: tmp.write_text(text, encoding="utf-8"), parents=parents)


def _mode_for(target: Path) -> int:
    try:
        return stat.S_IMODE(target.stat().st_mode)
    except FileNotFoundError:
        mask = os.umask(0)
        os.umask(mask)
        return 0o666 & ~mask
