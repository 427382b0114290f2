"""The bad-input message of ``learn env``, ``render`` and ``rollout``: exit 2, the file or YAML key named."""

from __future__ import annotations

import sys

from swa.console import EXIT_BAD_INPUT
from traffic.scenario import ScenarioError

BAD_INPUT = (OSError, ValueError, ScenarioError)
"""Files that cannot be read or written, bad values, a scenario that does not load."""


def bad_input(command: str, error: Exception) -> int:
    """Print ``learn COMMAND: error: ...`` for ``error`` (one of :data:`BAD_INPUT`); the exit code 2."""
    print(f"learn {command}: error: {_diagnostics(error)}", file=sys.stderr)
    return EXIT_BAD_INPUT


def _diagnostics(error: Exception) -> str:
    if isinstance(error, ScenarioError):
        return "\n".join(map(str, error.diagnostics))
    if isinstance(error, OSError) and error.filename is not None and error.strerror:
        return f"{error.filename}: {error.strerror}"
    return str(error)
