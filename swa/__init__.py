"""swa: a model checker for networks of stopwatch timed automata with handshakes and bounded
FIFO channels — reachability and exact time-optimal reachability.

Layers, as in TChecker: parsing (:mod:`swa.parser`) -> model (:mod:`swa.model`) -> semantics
(:mod:`swa.semantics`) -> search (:mod:`swa.search`) -> tools (:mod:`swa.check`, :mod:`swa.cli`).
"""

from swa.check import Result, Stats, check
from swa.errors import Diagnostic, ModelError
from swa.fmt import format_model
from swa.parser import load, parse, parse_goal, parse_with_warnings
from swa.trace import Move, Step, TraceError, replay

__all__ = [
    "Diagnostic",
    "ModelError",
    "Move",
    "Result",
    "Stats",
    "Step",
    "TraceError",
    "check",
    "format_model",
    "load",
    "parse",
    "parse_goal",
    "parse_with_warnings",
    "replay",
]
