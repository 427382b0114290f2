"""The model layer: a frozen, exact description of a network of stopwatch automata.

Built by the parser (``swa.parser``) from the language in ``grammars/swa.lark`` or directly in
Python (the ``traffic`` compiler does). Constants are :class:`fractions.Fraction`, never floats.

Clock names are *qualified*: a global clock is ``x``, a clock local to process ``P`` is ``P.x``.
Source positions (``pos``) are kept for error messages and never take part in equality, so a
model printed by ``swa fmt`` and parsed again compares equal to the original.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from fractions import Fraction
from typing import Literal

Op = Literal["==", "<=", ">="]


@dataclass(frozen=True)
class Pos:
    """A place in a source file (1-based line and column)."""

    line: int
    column: int


NOWHERE = Pos(0, 0)


def _pos() -> Pos:
    return field(default=NOWHERE, compare=False, repr=False)


@dataclass(frozen=True)
class Atom:
    """A clock constraint ``clock op const``."""

    clock: str
    op: Op
    const: Fraction
    pos: Pos = _pos()


@dataclass(frozen=True)
class Reset:
    """``clock := value`` on an edge."""

    clock: str
    value: Fraction
    pos: Pos = _pos()


@dataclass(frozen=True)
class Sync:
    """A handshake: ``label!`` (send) and ``label?`` (receive) move together."""

    label: str
    send: bool
    pos: Pos = _pos()


@dataclass(frozen=True)
class ChannelOp:
    """``push q(s)`` appends ``s`` to FIFO ``q``; ``pop q(s)`` removes ``s`` from its head."""

    channel: str
    push: bool
    symbol: str
    pos: Pos = _pos()


@dataclass(frozen=True)
class Location:
    name: str
    initial: bool = False
    urgent: bool = False
    invariant: tuple[Atom, ...] = ()
    stopped: tuple[str, ...] = ()
    pos: Pos = _pos()


@dataclass(frozen=True)
class Edge:
    source: str
    target: str
    guard: tuple[Atom, ...] = ()
    sync: Sync | None = None
    channel_ops: tuple[ChannelOp, ...] = ()
    resets: tuple[Reset, ...] = ()
    pos: Pos = _pos()


@dataclass(frozen=True)
class Process:
    name: str
    clocks: tuple[str, ...] = ()
    """Qualified names (``P.x``) of the clocks declared inside the process."""
    locations: tuple[Location, ...] = ()
    edges: tuple[Edge, ...] = ()
    pos: Pos = _pos()

    def location(self, name: str) -> Location:
        for loc in self.locations:
            if loc.name == name:
                return loc
        raise KeyError(name)

    @property
    def initial(self) -> Location:
        return next(loc for loc in self.locations if loc.initial)


@dataclass(frozen=True)
class Channel:
    """A bounded FIFO channel over a finite set of symbols."""

    name: str
    capacity: int
    symbols: tuple[str, ...]
    pos: Pos = _pos()


@dataclass(frozen=True)
class GoalAtom:
    """``Process.location``."""

    process: str
    location: str
    pos: Pos = _pos()


@dataclass(frozen=True)
class BoundTerm:
    """``const - clock`` (or ``const`` alone when ``clock`` is None)."""

    const: Fraction
    clock: str | None = None
    pos: Pos = _pos()


@dataclass(frozen=True)
class LocationSet:
    """``P in {l1, l2}`` (or ``P.l``): process ``P`` is in one of ``locations``."""

    process: str
    locations: tuple[str, ...]
    pos: Pos = _pos()


@dataclass(frozen=True)
class SumEntry:
    """``P.l: term`` in an additive bound: the term of process ``P`` while it is in ``l``."""

    process: str
    location: str
    term: BoundTerm
    pos: Pos = _pos()


@dataclass(frozen=True)
class Remaining:
    """``remaining >= max(t_1, ..., t_n) + offset when c_1 && ... && c_k``, or, additive,
    ``remaining >= sum { P.l: t, ... } + offset when ...``.

    A declared lower bound on the time still needed to reach the goal, trusted to be admissible:
    in every state where all conditions hold, ``max(0, t_1, ..., t_n) + offset``; for the
    additive form, the sum over the entries whose process is in their location of
    ``max(0, t)``, plus ``offset`` (``terms`` is then empty).
    """

    terms: tuple[BoundTerm, ...]
    offset: Fraction = Fraction(0)
    when: tuple[LocationSet, ...] = ()
    pos: Pos = _pos()
    sum: tuple[SumEntry, ...] = ()


@dataclass(frozen=True)
class Model:
    """A network of processes with its declarations, goal and declared lower bounds.

    ``remaining`` holds the declared lower bounds on the time still needed to reach the goal;
    the bound of a state is the largest of those whose conditions hold.
    """

    name: str
    clocks: tuple[str, ...] = ()
    events: tuple[str, ...] = ()
    channels: tuple[Channel, ...] = ()
    processes: tuple[Process, ...] = ()
    goal: tuple[GoalAtom, ...] = ()
    remaining: tuple[Remaining, ...] = ()
    pos: Pos = _pos()

    def process(self, name: str) -> Process:
        for proc in self.processes:
            if proc.name == name:
                return proc
        raise KeyError(name)

    @property
    def all_clocks(self) -> tuple[str, ...]:
        """Global clocks, then every process's local clocks, in declaration order."""
        return self.clocks + tuple(c for p in self.processes for c in p.clocks)
