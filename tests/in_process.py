"""A command line run in the test's own process, seen as a finished process is (docs/testing.md).

Starting ``python -m swa.cli`` costs an interpreter and its imports for every call; the tests that
are about what a command prints and returns call its ``main`` here instead. The few that are about
the process itself (exit status, ``--help``, a closed pipe, the installed entry points) still start one.
"""

from __future__ import annotations

import contextlib
import io
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class Done:
    """What a finished command left: the fields of :class:`subprocess.CompletedProcess` that tests read."""

    returncode: int
    stdout: str
    stderr: str


def run_command(main: Callable[[list[str]], int], argv: Sequence[str], cwd: Path) -> Done:
    """``main(argv)`` in the folder ``cwd`` with stdout and stderr captured (neither is a terminal, as
    in a pipe); a ``SystemExit`` (argparse's usage errors, ``--help``) gives its code."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.chdir(cwd), contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(list(argv))
        except SystemExit as exc:
            code = 0 if exc.code is None else exc.code
    return Done(code, out.getvalue(), err.getvalue())
