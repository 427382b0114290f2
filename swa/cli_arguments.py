"""Argument types and the ``--help`` formatter shared by the ``swa``, ``traffic`` and ``learn`` command
lines (docs/design.md, "Exit codes"): they refuse what cannot be meant, quickly (limits that are not
finite and positive, counts below 1, seeds outside numpy's range, numbers too long to read: a huge
exponent is refused before it is expanded), so a bad argument exits 2 with a message, never hangs.
Only command-line modules import this one; the rest of the console kit is :mod:`swa.console`."""

from __future__ import annotations

import argparse
import math
import re
from fractions import Fraction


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


def positive_time(text: str) -> Fraction:
    """An argparse type: an exact time above 0 (``--below``)."""
    value = exact_number(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"{text}: expected a time above 0")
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
    """An argparse type: a finite number of at least 0."""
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
