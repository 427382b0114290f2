"""SMT-LIB 2 terms of the refinement's encoding (paper, section 5): exact numerals, the comparisons
and implications the rules are written with (decided at once where a term is a numeral, the step-0
values), and the distance the rules keep (:class:`Gap`). The encoding is text: building it is far
faster than z3's Python objects (docs/traffic.md, "Refinement")."""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from functools import cache


@cache
def num(value: Fraction) -> str:
    """An exact SMT-LIB real numeral."""
    if value < 0:
        return f"(- {num(-value)})"
    return f"{value.numerator}.0" if value.denominator == 1 else f"(/ {value.numerator}.0 {value.denominator}.0)"


SLACK = "slack"
"""The real variable of a slack encoding: what every safety distance from step 2 on exceeds ``gap`` by."""


@dataclass(frozen=True)
class Gap:
    """The distance the rules keep (section 5, rules 1 and 2): ``base`` = security distance + margin,
    plus, in a slack encoding (``largest`` set), the variable :data:`SLACK` (0 <= slack <=
    ``largest``) at every step from 2 on. Steps 0 and 1 are fixed by the initial state (``p[1] =
    p[0] + dt * v[0]``): they keep ``base`` only, so that a tight initial state leaves the rest free."""

    base: Fraction
    largest: Fraction | None = None

    @property
    def widest(self) -> Fraction:
        """The largest distance any constraint can ask for (what decides which steps get one)."""
        return self.base + (self.largest or 0)

    def slack(self, step: int) -> str | None:
        """The slack term added at ``step`` (None: ``base`` alone)."""
        return SLACK if self.largest is not None and step >= 2 else None


def lt(term: str, bound: Fraction, text: str | None = None) -> str:
    """``term < bound`` (decided at once when ``term`` is a numeral: the step-0 position); ``text``
    is ``num(bound)`` when the caller has it (the encodings' inner loops: hashing a Fraction for
    :func:`num`'s cache costs more than the rest)."""
    if term[0].isalpha():
        return f"(< {term} {text or num(bound)})"
    return "true" if numeral(term) < bound else "false"


def ge(term: str, bound: Fraction, text: str | None = None) -> str:
    """``term >= bound`` (decided at once for a numeral); ``text`` as for :func:`lt`."""
    if term[0].isalpha():
        return f"(>= {term} {text or num(bound)})"
    return "true" if numeral(term) >= bound else "false"


def numeral(term: str) -> Fraction:
    """The value of a numeral written by :func:`num`."""
    if term.startswith("(- "):
        return -numeral(term[3:-1])
    if term.startswith("(/ "):
        a, b = term[3:-1].split()
        return Fraction(int(a[:-2]), int(b[:-2]))
    return Fraction(int(term[:-2]))


def implies(conditions: list[str], consequences: list[str]) -> str | None:
    """``(=> (and conditions) (and consequences))`` with constant conditions folded (None: vacuous)."""
    if "false" in conditions:
        return None
    live = [c for c in conditions if c != "true"]
    goal = consequences[0] if len(consequences) == 1 else "(and " + " ".join(consequences) + ")"
    if not live:
        return goal
    return f"(=> {live[0] if len(live) == 1 else '(and ' + ' '.join(live) + ')'} {goal})"


def ahead(f: str, s: str, shift: Fraction, text: str | None = None, slack: str | None = None) -> str:
    """``f - s >= shift`` (+ ``slack``) for two position terms (the first car ``shift`` ahead in
    path coordinates); ``text`` as for :func:`lt`."""
    return at_least(f"(- {f} {s})", text or num(shift), slack)


def at_least(term: str, text: str, slack: str | None) -> str:
    """``term >= text``, or ``term - slack >= text`` with a slack term (:meth:`Gap.slack`)."""
    return f"(>= {term} {text})" if slack is None else f"(>= (- {term} {slack}) {text})"
