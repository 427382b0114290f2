"""The console kit of the ``swa``, ``traffic`` and ``learn`` commands (docs/design.md, "Exit codes").

It lives in ``swa``, the package every other one depends on, so that all three commands print,
exit and write files the same way:

* exit codes (:data:`EXIT_OK` ... :data:`EXIT_INTERRUPTED`) and :func:`run_main`, which turns what
  escapes a command into them: an exception is a bug and exits 70, never 1 (1 is a proven negative
  answer); Ctrl-C exits 130; a reader that went away (``| head``) exits 141 quietly;
* :class:`Progress`: on a terminal one live line, redrawn in place; otherwise (a log file, a pipe) a
  plain line every :data:`LOG_INTERVAL` seconds and a last one at the end (none for a job shorter
  than that), never a carriage return. ``LAYERED_PROGRESS_SECONDS`` overrides the interval;
* the argument types and ``--help`` formatter of the command lines are :mod:`swa.cli_arguments`;
* :func:`write_atomic`: every output file is written to a temporary file in the target's folder,
  flushed to disk (fsync) and renamed over the target, keeping the mode of a file it replaces
  (a new file gets the usual mode, 0666 less the umask): a killed job never leaves half a file.

"""

from __future__ import annotations

import gc
import os
import stat
import sys
import time
from collections.abc import Callable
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
    ``traceback_shown`` is false), 130 for Ctrl-C, 141 quietly for a closed output pipe.

    What the first command of a process has imported lives as long as the process, so it is moved out
    of the cyclic garbage collector's generations first (``gc.freeze``, once: a process that runs
    several commands, a test session, keeps collecting what they leave): the collections during the
    command then walk only what it creates (``traffic plan models/traffic/paper.yaml``: 0.015 CPU s)."""
    if not gc.get_freeze_count():
        gc.freeze()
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
            import traceback  # only for a bug: with tempfile below, 8 ms of every command's start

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


# --- output files ----------------------------------------------------------------------------


def write_atomic(target: str | Path, write: Callable[[Path], None], *, parents: bool = False) -> None:
    """Call ``write(tmp)`` on a temporary file in the target's folder (same suffix, so that writers
    that go by it still can), fsync it, give it the mode of the file it replaces (a new file: 0666
    less the umask) and rename it to ``target``. On any error the temporary file is removed and
    ``target`` is untouched. ``parents``: create the missing folders of ``target`` first."""
    import tempfile  # only when writing a file (it imports shutil, random and the compressors)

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
