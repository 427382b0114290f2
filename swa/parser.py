"""Parse the swa language (``grammars/swa.lark``) into the frozen model of :mod:`swa.model`.

Name resolution: inside process ``P`` an unqualified clock ``x`` is ``P``'s local clock ``P.x``
when ``P`` declares ``x`` (anywhere in its body), otherwise the global clock ``x``; ``Q.x`` is
kept as written. At top level (``remaining``) clocks are global names or qualified ``P.x``.
Whether the names exist is the job of :mod:`swa.wellformed`, which :func:`parse` runs.
"""

from __future__ import annotations

import re
from bisect import bisect_right
from fractions import Fraction
from functools import cache
from pathlib import Path
from typing import Any

from swa.errors import Diagnostic, ModelError
from swa.lalr import Parser, Rejected, Token, line_starts
from swa.model import (
    Atom,
    BoundTerm,
    Channel,
    ChannelOp,
    Edge,
    GoalAtom,
    Location,
    LocationSet,
    Model,
    Pos,
    Process,
    Remaining,
    Reset,
    SumEntry,
    Sync,
)
from swa.wellformed import SourceMap, check_goal, check_model

BOM = "\ufeff"
"""The byte-order mark: not part of the text (a file's is dropped when it is read)."""

MAX_DIGITS = 50
"""Longest integer literal accepted (longer ones are almost surely mistakes)."""

_TERMINAL_WORDS = {
    "NAME": "a name",
    "INT": "an integer",
    "DECIMAL": "a decimal number",
    "CMP": "a comparison ('<=', '>=', '==')",
    "SYNC_DIR": "'!' or '?'",
    "$END": "end of file",
}


@cache
def _parser() -> Parser:
    """The parser of the language, on the tables of ``grammars/swa.lark`` (:mod:`swa.lalr_table`)."""
    from swa.lalr_table import table

    return Parser(table())


@cache
def _lark():
    """lark's own parser of the language: asked only for the diagnostic of a syntax error."""
    from swa.lalr_table import lark_parser

    return lark_parser()


@cache
def _name_pattern() -> re.Pattern[str]:
    return re.compile(_parser().table["terminals"]["NAME"][0])


@cache
def keywords() -> frozenset[str]:
    """The keywords of the language (contextual: where only a name may follow, they are names)."""
    literals = (literal for _, literal in _parser().table["terminals"].values() if literal is not None)
    return frozenset(word for word in literals if _name_pattern().fullmatch(word))


def is_name(text: str) -> bool:
    """Whether ``text`` can be written as a NAME (keywords can: the lexer is contextual)."""
    return bool(_name_pattern().fullmatch(text))


# --- syntax errors ---------------------------------------------------------------------------


def _describe_terminal(name: str) -> str:
    if name in _TERMINAL_WORDS:
        return _TERMINAL_WORDS[name]
    literal = _parser().table["terminals"][name][1]
    return name if literal is None else f"'{literal}'"


def _expected(exc) -> str:
    parser = getattr(exc, "interactive_parser", None)
    names = parser.accepts() if parser is not None else getattr(exc, "allowed", None) or set()
    words = sorted({_describe_terminal(n) for n in names})
    if not words:
        return ""
    return "; expected " + (words[0] if len(words) == 1 else "one of: " + ", ".join(words))


def _end_of(text: str) -> tuple[int, int]:
    """Line and column just after the last character that is not white space."""
    body = text.rstrip()
    return body.count("\n") + 1, len(body) - (body.rfind("\n") + 1) + 1


def _syntax_diagnostic(exc, text: str, filename: str) -> Diagnostic:
    """The diagnostic of lark's ``UnexpectedInput`` ``exc``."""
    from lark.exceptions import UnexpectedCharacters, UnexpectedToken

    if isinstance(exc, UnexpectedCharacters):
        line, column, offset = exc.line, exc.column, exc.pos_in_stream
        what = f"unexpected character {exc.char!r}"
    elif isinstance(exc, UnexpectedToken) and exc.token.type != "$END":
        token = exc.token
        line, column, offset = token.line, token.column, token.start_pos
        kind = "name" if token.type == "NAME" else "keyword" if token in keywords() else "symbol"
        what = f"unexpected {kind} '{token}'"
    else:
        token = getattr(exc, "token", None)
        line, column = (token.end_line, token.end_column) if token and token.end_line else _end_of(text)
        return Diagnostic(filename, line, column, f"syntax error: unexpected end of file{_expected(exc)}")
    if text.startswith("/*", offset):
        return Diagnostic(filename, line, column, "syntax error: unterminated comment '/*'")
    if text.startswith("*/", offset):
        what = "'*/' without a matching '/*' (block comments do not nest)"
    return Diagnostic(filename, line, column, f"syntax error: {what}{_expected(exc)}")


# --- values of the rules ---------------------------------------------------------------------

_Ref = tuple[str, Pos]
"""A clock reference as written (``x`` or ``Q.x``) and where."""

_Item = tuple[str, Any, int]
"""A declaration or attribute: its kind, its value and the offset where it starts, before it is
placed in the model."""


class _Builder:
    """Builds the model bottom-up as the parser reduces (one method per rule of the grammar, called
    by :mod:`swa.lalr` with the offset where the rule's text begins and the rule's children);
    records errors the model cannot represent. Clocks are resolved per process (a process may
    declare its clocks after their use), so locations and edges stay raw tuples until then."""

    def __init__(self, filename: str, text: str) -> None:
        self.filename = filename
        self.line_starts = line_starts(text)
        self.diagnostics: list[Diagnostic] = []
        self.source = SourceMap()
        self.processes = 0
        """Processes built so far (the parser goes through the file in order)."""
        self.constants: dict[str, Fraction] = {}
        """The value of each integer or decimal, by its text (models repeat a few constants)."""

    def at(self, offset: int | None) -> Pos:
        if offset is None:
            return Pos(1, 1)
        line = bisect_right(self.line_starts, offset)
        return Pos(line, offset - self.line_starts[line - 1] + 1)

    def _error(self, pos: Pos, message: str) -> None:
        self.diagnostics.append(Diagnostic(self.filename, pos.line, pos.column, message))

    # numbers
    def _int(self, token: Token) -> int | None:
        """The integer, or None (reported) when it has too many digits."""
        text, offset = token
        if len(text) > MAX_DIGITS:
            self._error(self.at(offset), f"constant too long: {len(text)} digits (at most {MAX_DIGITS})")
            return None
        return int(text)

    def decimal(self, begin: int, children: list) -> Fraction:
        ((text, offset),) = children
        value = self.constants.get(text)
        if value is None:
            if len(text) - 1 > MAX_DIGITS:
                self._error(self.at(offset), f"constant too long: {len(text) - 1} digits (at most {MAX_DIGITS})")
                return Fraction(0)
            value = self.constants[text] = Fraction(text)
        return value

    def rational(self, begin: int, children: list) -> Fraction:
        num, den = (self._int(t) for t in children)
        if num is None or den is None:
            return Fraction(0)
        if den == 0:
            self._error(self.at(children[1][1]), "denominator is zero")
            return Fraction(0)
        return Fraction(num, den)

    def integer(self, begin: int, children: list) -> Fraction:
        ((text, offset),) = children
        value = self.constants.get(text)
        if value is None:
            number = self._int((text, offset))
            if number is None:
                return Fraction(0)
            value = self.constants[text] = Fraction(number)
        return value

    # constraints
    def clock_ref(self, begin: int, children: list) -> _Ref:
        name = children[0][0] if len(children) == 1 else f"{children[0][0]}.{children[1][0]}"
        return name, self.at(begin)

    def clock_list(self, begin: int, children: list) -> list[_Ref]:
        return children

    def name_list(self, begin: int, children: list) -> list[Token]:
        return children

    def atom(self, begin: int, children: list) -> tuple[str, str, Fraction, Pos]:
        """``(clock as written, op, constant, pos)``: the clock is resolved by :meth:`process`."""
        (clock, pos), (op, op_offset), const = children
        if op in ("<", ">"):
            weak = f"{op}="
            self._error(
                self.at(op_offset),
                f"strict inequality '{clock} {op} ...' is not supported: under the non-lazy "
                f"(event-driven) semantics a strict bound has no earliest instant at which it "
                f"holds; use '{weak}' instead",
            )
            op = weak
        return clock, op, const, pos

    def conjunction(self, begin: int, children: list) -> list:
        return children

    def assignment(self, begin: int, children: list) -> tuple[str, Fraction, Pos]:
        (clock, pos), value = children
        return clock, value, pos

    # items of bodies and of the model: tagged with their kind
    def invariant(self, begin: int, children: list) -> _Item:
        return "invariant", children[0], begin

    def stop(self, begin: int, children: list) -> _Item:
        return "stop", children[0], begin

    def guard(self, begin: int, children: list) -> _Item:
        return "guard", children[0], begin

    def sync(self, begin: int, children: list) -> _Item:
        (label, _), (direction, _) = children
        return "sync", Sync(label, direction == "!", self.at(begin)), begin

    def push(self, begin: int, children: list) -> _Item:
        return "op", ChannelOp(children[0][0], True, children[1][0], self.at(begin)), begin

    def pop(self, begin: int, children: list) -> _Item:
        return "op", ChannelOp(children[0][0], False, children[1][0], self.at(begin)), begin

    def reset(self, begin: int, children: list) -> _Item:
        return "reset", children, begin

    def body(self, begin: int, children: list) -> list[_Item]:
        return children

    def no_body(self, begin: int, children: list) -> list[_Item]:
        return []

    def loc_flag(self, begin: int, children: list) -> str:
        return children[0][0]

    def location(self, begin: int, children: list) -> _Item:
        name, *flags, attrs = children
        invariant = [atom for kind, atoms, _ in attrs if kind == "invariant" for atom in atoms]
        stops = [ref for kind, refs, _ in attrs if kind == "stop" for ref in refs]
        return "location", (name, flags, invariant, stops), begin

    def edge(self, begin: int, children: list) -> _Item:
        source, target, attrs = children
        syncs = _of(attrs, "sync")
        for extra in syncs[1:]:
            self._error(extra.pos, "an edge has at most one 'sync' (one handshake label)")
        guard = [atom for kind, atoms, _ in attrs if kind == "guard" for atom in atoms]
        resets = [reset for kind, resets, _ in attrs if kind == "reset" for reset in resets]
        edge = (source, target, guard, syncs[0] if syncs else None, tuple(_of(attrs, "op")), resets, self.at(begin))
        return "edge", edge, begin

    def clock_decl(self, begin: int, children: list) -> _Item:
        return "clock", children[0], begin

    def event_decl(self, begin: int, children: list) -> _Item:
        return "event", children[0], begin

    def process(self, begin: int, children: list) -> _Item:
        (proc, name_offset), *items = children
        declared = [token for kind, names, _ in items if kind == "clock" for token in names]
        local = {text: f"{proc}.{text}" for text, _ in declared}
        """The process's own clocks, qualified (a clock not declared here is global)."""
        number, self.processes = self.processes, self.processes + 1
        at, source = self.at, self.source
        source.extend(("clock", number), [at(offset) for _, offset in declared])
        locations = []
        edges = []
        for kind, value, _ in items:
            if kind == "location":
                (name, offset), flags, invariant, stops = value
                source.extend(("stop", number, len(locations)), [pos for _, pos in stops])
                locations.append(Location(
                    name,
                    initial="initial" in flags,
                    urgent="urgent" in flags,
                    invariant=tuple([Atom(local.get(clock, clock), op, const, at_)
                                     for clock, op, const, at_ in invariant]),
                    stopped=tuple([local.get(clock, clock) for clock, _ in stops]),
                    pos=at(offset),
                ))
            elif kind == "edge":
                (source_name, source_at), (target, target_at), guard, sync, ops, resets, pos = value
                source.extend(("edge", number, len(edges)), [at(source_at), at(target_at)])
                edges.append(Edge(
                    source_name,
                    target,
                    guard=tuple([Atom(local.get(clock, clock), op, const, at_) for clock, op, const, at_ in guard]),
                    sync=sync,
                    channel_ops=ops,
                    resets=tuple([Reset(local.get(clock, clock), value, at_) for clock, value, at_ in resets]),
                    pos=pos,
                ))
        clocks = tuple([f"{proc}.{text}" for text, _ in declared])
        process = Process(proc, clocks, tuple(locations), tuple(edges), at(name_offset))
        return "process", process, begin

    def channel_decl(self, begin: int, children: list) -> _Item:
        (name, offset), capacity, symbols = children
        size = self._int(capacity)
        channel = Channel(name, 1 if size is None else size, tuple(s for s, _ in symbols), self.at(offset))
        return "channel", (channel, symbols), begin

    # goal and declared bound
    def goal_atom(self, begin: int, children: list) -> GoalAtom:
        return GoalAtom(children[0][0], children[1][0], self.at(begin))

    def goal_expr(self, begin: int, children: list) -> tuple[GoalAtom, ...]:
        return tuple(children)

    def goal(self, begin: int, children: list) -> _Item:
        return "goal", children[0], begin

    def bound_term(self, begin: int, children: list) -> BoundTerm:
        const, *ref = children
        return BoundTerm(const, ref[0][0] if ref else None, self.at(begin))

    def bound_max(self, begin: int, children: list) -> tuple[BoundTerm, ...]:
        return tuple(children)

    def sum_entry(self, begin: int, children: list) -> SumEntry:
        (process, _), (location, _), term = children
        return SumEntry(process, location, term, self.at(begin))

    def bound_sum(self, begin: int, children: list) -> list[SumEntry]:
        return list(children)  # a list: `remaining` tells it from the max form's tuple

    def bound_offset(self, begin: int, children: list) -> Fraction:
        return children[0]

    def cond_in(self, begin: int, children: list) -> LocationSet:
        return LocationSet(children[0][0], tuple(n for n, _ in children[1]), self.at(begin))

    def cond_at(self, begin: int, children: list) -> LocationSet:
        return LocationSet(children[0][0], (children[1][0],), self.at(begin))

    def bound_when(self, begin: int, children: list) -> tuple[LocationSet, ...]:
        return tuple(children)

    def remaining(self, begin: int, children: list) -> _Item:
        terms, *rest = children
        offset = next((c for c in rest if isinstance(c, Fraction)), Fraction(0))
        when = next((c for c in rest if isinstance(c, tuple)), ())
        entries: tuple[SumEntry, ...] = ()
        if isinstance(terms, list):
            terms, entries = (), tuple(terms)
        return "remaining", Remaining(terms, offset, when, self.at(begin), sum=entries), begin

    def system(self, begin: int, children: list) -> _Item:
        return "system", children[0][0], begin

    def start(self, begin: int | None, children: list) -> Model:
        single: dict[str, object] = {}
        for kind, what in (("system", "system name"), ("goal", "goal")):
            found = [item for item in children if item[0] == kind]
            for _, _, offset in found[1:]:
                self._error(self.at(offset), f"the {what} is given twice (at most one per model)")
            if found:
                single[kind] = found[0][1]
        names = {}
        for kind in ("clock", "event"):
            declared = [token for tokens in _of(children, kind) for token in tokens]
            self.source.extend((kind,), [self.at(offset) for _, offset in declared])
            names[kind] = tuple(text for text, _ in declared)
        channels = []
        for channel, symbols in _of(children, "channel"):
            self.source.extend(("symbol", len(channels)), [self.at(offset) for _, offset in symbols])
            channels.append(channel)
        return Model(
            name=single.get("system") or default_name(self.filename),
            clocks=names["clock"],
            events=names["event"],
            channels=tuple(channels),
            processes=tuple(_of(children, "process")),
            goal=single.get("goal", ()),
            remaining=tuple(_of(children, "remaining")),
            pos=Pos(1, 1),
        )


def _of(items: list[_Item], kind: str) -> list:
    return [value for kind_, value, _ in items if kind_ == kind]


def default_name(filename: str) -> str:
    """The name of a model read from ``filename`` that declares none: the file's stem made a NAME."""
    stem = "" if filename.startswith("<") else Path(filename).stem
    name = re.sub(r"\W", "_", stem, flags=re.ASCII)
    if name[:1].isdigit():
        name = "_" + name
    return name if is_name(name) else "model"


# --- public API ------------------------------------------------------------------------------


def _build(text: str, start: str, filename: str) -> tuple[Any, _Builder]:
    """The value of ``text`` derived from ``start`` and the builder that made it; a syntax error
    raises :class:`ModelError` with lark's diagnostic."""
    for contextual in (False, True):  # the fast scanning first (swa.lalr.Parser.parse)
        builder = _Builder(filename, text)
        try:
            return _parser().parse(text, start, builder, contextual), builder
        except Rejected:
            pass
    from lark.exceptions import UnexpectedInput

    try:
        _lark().parse(text, start=start)
    except UnexpectedInput as exc:
        raise ModelError([_syntax_diagnostic(exc, text, filename)]) from None
    raise AssertionError(f"{filename}: lark accepts the text that the table-driven parser rejects")


def _split(diagnostics: list[Diagnostic]) -> tuple[list[Diagnostic], list[Diagnostic]]:
    ordered = sorted(diagnostics, key=lambda d: (d.line, d.column))
    return [d for d in ordered if d.severity == "error"], [d for d in ordered if d.severity == "warning"]


def parse_with_warnings(text: str, filename: str = "<string>") -> tuple[Model, list[Diagnostic]]:
    """Parse and check a model; raise :class:`ModelError` on errors, return the warnings."""
    model, builder = _build(text.removeprefix(BOM), "start", filename)
    errors, warnings = _split(builder.diagnostics + check_model(model, filename, builder.source))
    if errors:
        raise ModelError(errors)
    return model, warnings


def parse(text: str, filename: str = "<string>") -> Model:
    """Parse and check a model written in the swa language."""
    return parse_with_warnings(text, filename)[0]


def read_source(path: str | Path) -> str:
    """The text of a model file, without its byte-order mark; unreadable or non-UTF-8 files raise
    :class:`ModelError` (the column of a bad byte counts characters, as every column does)."""
    name = str(path)
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise ModelError([Diagnostic(name, 0, 0, f"cannot read file: {exc.strerror or exc}")]) from None
    data = data.removeprefix(BOM.encode())
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        before = data[data.rfind(b"\n", 0, exc.start) + 1:exc.start]
        column = len(before.decode("utf-8")) + 1  # in characters, as every column (not bytes)
        message = f"file is not UTF-8 text (byte 0x{data[exc.start]:02x})"
        raise ModelError([Diagnostic(name, line, column, message)]) from None


def load_with_warnings(path: str | Path) -> tuple[Model, list[Diagnostic]]:
    """Read and parse a model file (the file name in diagnostics is ``path`` as given)."""
    return parse_with_warnings(read_source(path), str(path))


def load(path: str | Path) -> Model:
    """Read, parse and check a model file."""
    return load_with_warnings(path)[0]


def parse_goal(text: str, model: Model, filename: str = "<goal>") -> tuple[GoalAtom, ...]:
    """Parse a goal such as ``P.l && Q.m`` (the ``--goal`` override) against ``model``."""
    goal, builder = _build(text, "goal_expr", filename)
    errors, _ = _split(builder.diagnostics + check_goal(goal, model, filename))
    if errors:
        raise ModelError(errors)
    return goal
