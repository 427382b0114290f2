"""Parse the swa language (``grammars/swa.lark``) into the frozen model of :mod:`swa.model`.

Name resolution: inside process ``P`` an unqualified clock ``x`` is ``P``'s local clock ``P.x``
when ``P`` declares ``x`` (anywhere in its body), otherwise the global clock ``x``; ``Q.x`` is
kept as written. At top level (``remaining``) clocks are global names or qualified ``P.x``.
Whether the names exist is the job of :mod:`swa.wellformed`, which :func:`parse` runs.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, replace
from fractions import Fraction
from functools import cache
from importlib.resources import files
from pathlib import Path
from typing import Any

from lark import Lark, Token, Transformer, v_args
from lark.exceptions import UnexpectedCharacters, UnexpectedInput, UnexpectedToken
from lark.lexer import PatternStr

from swa.errors import Diagnostic, ModelError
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
def _lark() -> Lark:
    grammar = (files("swa.grammars") / "swa.lark").read_text(encoding="utf-8")
    return Lark(grammar, parser="lalr", propagate_positions=True, start=["start", "goal_expr"])


@cache
def keywords() -> frozenset[str]:
    """The keywords of the language (contextual: where only a name may follow, they are names)."""
    name = re.compile(_lark().get_terminal("NAME").pattern.to_regexp())
    return frozenset(
        t.pattern.value
        for t in _lark().terminals
        if isinstance(t.pattern, PatternStr) and name.fullmatch(t.pattern.value)
    )


def is_name(text: str) -> bool:
    """Whether ``text`` can be written as a NAME (keywords can: the lexer is contextual)."""
    return bool(re.fullmatch(_lark().get_terminal("NAME").pattern.to_regexp(), text))


# --- syntax errors ---------------------------------------------------------------------------


def _describe_terminal(name: str) -> str:
    if name in _TERMINAL_WORDS:
        return _TERMINAL_WORDS[name]
    pattern = _lark().get_terminal(name).pattern
    return f"'{pattern.value}'" if isinstance(pattern, PatternStr) else name


def _expected(exc: UnexpectedInput) -> str:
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


def _syntax_diagnostic(exc: UnexpectedInput, text: str, filename: str) -> Diagnostic:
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


# --- tree to model ---------------------------------------------------------------------------


@dataclass(frozen=True)
class _Ref:
    """A clock reference as written: ``x`` or ``Q.x``."""

    name: str
    pos: Pos


@dataclass(frozen=True)
class _Item:
    """A declaration or attribute, tagged with its kind, before it is placed in the model."""

    kind: str
    value: Any
    pos: Pos


def _pos(meta_or_token: object) -> Pos:
    return Pos(getattr(meta_or_token, "line", 0) or 0, getattr(meta_or_token, "column", 0) or 0)


@v_args(meta=True)
class _Builder(Transformer):
    """Builds the model bottom-up; records errors the model cannot represent."""

    def __init__(self, filename: str) -> None:
        super().__init__()
        self.filename = filename
        self.diagnostics: list[Diagnostic] = []
        self.source = SourceMap()
        self.processes = 0
        """Processes built so far (the transformer goes through the file in order)."""

    def _error(self, pos: Pos, message: str) -> None:
        self.diagnostics.append(Diagnostic(self.filename, pos.line, pos.column, message))

    # numbers
    def _int(self, token: Token) -> int | None:
        """The integer, or None (reported) when it has too many digits."""
        if len(token) > MAX_DIGITS:
            self._error(_pos(token), f"constant too long: {len(token)} digits (at most {MAX_DIGITS})")
            return None
        return int(token)

    def decimal(self, meta, children) -> Fraction:
        token = children[0]
        digits = len(token) - 1
        if digits > MAX_DIGITS:
            self._error(_pos(token), f"constant too long: {digits} digits (at most {MAX_DIGITS})")
            return Fraction(0)
        return Fraction(str(token))

    def rational(self, meta, children) -> Fraction:
        num, den = (self._int(t) for t in children)
        if num is None or den is None:
            return Fraction(0)
        if den == 0:
            self._error(_pos(children[1]), "denominator is zero")
            return Fraction(0)
        return Fraction(num, den)

    def integer(self, meta, children) -> Fraction:
        return Fraction(self._int(children[0]) or 0)

    # constraints
    def clock_ref(self, meta, children) -> _Ref:
        return _Ref(".".join(str(t) for t in children), _pos(meta))

    def clock_list(self, meta, children) -> list[_Ref]:
        return children

    def name_list(self, meta, children) -> list[Token]:
        return children

    def atom(self, meta, children) -> Atom:
        ref, op, const = children
        if op in ("<", ">"):
            weak = f"{op}="
            self._error(
                _pos(op),
                f"strict inequality '{ref.name} {op} ...' is not supported: under the non-lazy "
                f"(event-driven) semantics a strict bound has no earliest instant at which it "
                f"holds; use '{weak}' instead",
            )
            op = weak
        return Atom(ref.name, str(op), const, ref.pos)

    def conjunction(self, meta, children) -> tuple[Atom, ...]:
        return tuple(children)

    def assignment(self, meta, children) -> Reset:
        ref, value = children
        return Reset(ref.name, value, ref.pos)

    # items of bodies and of the model: tagged with their kind
    def invariant(self, meta, children) -> _Item:
        return _Item("invariant", children[0], _pos(meta))

    def stop(self, meta, children) -> _Item:
        return _Item("stop", children[0], _pos(meta))

    def guard(self, meta, children) -> _Item:
        return _Item("guard", children[0], _pos(meta))

    def sync(self, meta, children) -> _Item:
        label, direction = children
        return _Item("sync", Sync(str(label), direction == "!", _pos(meta)), _pos(meta))

    def push(self, meta, children) -> _Item:
        return _Item("op", ChannelOp(str(children[0]), True, str(children[1]), _pos(meta)), _pos(meta))

    def pop(self, meta, children) -> _Item:
        return _Item("op", ChannelOp(str(children[0]), False, str(children[1]), _pos(meta)), _pos(meta))

    def reset(self, meta, children) -> _Item:
        return _Item("reset", tuple(children), _pos(meta))

    def body(self, meta, children) -> list[_Item]:
        return children

    def no_body(self, meta, children) -> list[_Item]:
        return []

    def loc_flag(self, meta, children) -> Token:
        return children[0]

    def location(self, meta, children) -> _Item:
        name, *flags, attrs = children
        stops = [r for refs in _of(attrs, "stop") for r in refs]
        loc = Location(
            str(name),
            initial="initial" in flags,
            urgent="urgent" in flags,
            invariant=tuple(a for atoms in _of(attrs, "invariant") for a in atoms),
            stopped=tuple(r.name for r in stops),
            pos=_pos(name),
        )
        return _Item("location", (loc, stops), _pos(meta))

    def edge(self, meta, children) -> _Item:
        source, target, attrs = children
        syncs = _of(attrs, "sync")
        for extra in syncs[1:]:
            self._error(extra.pos, "an edge has at most one 'sync' (one handshake label)")
        edge = Edge(
            str(source),
            str(target),
            guard=tuple(a for atoms in _of(attrs, "guard") for a in atoms),
            sync=syncs[0] if syncs else None,
            channel_ops=tuple(_of(attrs, "op")),
            resets=tuple(r for resets in _of(attrs, "reset") for r in resets),
            pos=_pos(meta),
        )
        return _Item("edge", (edge, source, target), _pos(meta))

    def clock_decl(self, meta, children) -> _Item:
        return _Item("clock", children[0], _pos(meta))

    def event_decl(self, meta, children) -> _Item:
        return _Item("event", children[0], _pos(meta))

    def process(self, meta, children) -> _Item:
        name, *items = children
        proc = str(name)
        declared = [token for names in _of(items, "clock") for token in names]
        local = {str(token) for token in declared}

        def resolve(clock: str) -> str:
            return f"{proc}.{clock}" if clock in local else clock

        number, self.processes = self.processes, self.processes + 1
        self.source.extend(("clock", number), [_pos(token) for token in declared])
        locations = []
        for loc, stops in _of(items, "location"):
            self.source.extend(("stop", number, len(locations)), [r.pos for r in stops])
            locations.append(
                replace(
                    loc,
                    invariant=tuple(replace(a, clock=resolve(a.clock)) for a in loc.invariant),
                    stopped=tuple(resolve(c) for c in loc.stopped),
                )
            )
        edges = []
        for edge, source, target in _of(items, "edge"):
            self.source.extend(("edge", number, len(edges)), [_pos(source), _pos(target)])
            edges.append(
                replace(
                    edge,
                    guard=tuple(replace(a, clock=resolve(a.clock)) for a in edge.guard),
                    resets=tuple(replace(r, clock=resolve(r.clock)) for r in edge.resets),
                )
            )
        clocks = tuple(f"{proc}.{token}" for token in declared)
        return _Item("process", Process(proc, clocks, tuple(locations), tuple(edges), _pos(name)), _pos(meta))

    def channel_decl(self, meta, children) -> _Item:
        name, capacity, symbols = children
        size = self._int(capacity)
        channel = Channel(str(name), 1 if size is None else size, tuple(str(s) for s in symbols), _pos(name))
        return _Item("channel", (channel, symbols), _pos(meta))

    # goal and declared bound
    def goal_atom(self, meta, children) -> GoalAtom:
        return GoalAtom(str(children[0]), str(children[1]), _pos(meta))

    def goal_expr(self, meta, children) -> tuple[GoalAtom, ...]:
        return tuple(children)

    def goal(self, meta, children) -> _Item:
        return _Item("goal", children[0], _pos(meta))

    def bound_term(self, meta, children) -> BoundTerm:
        const, *ref = children
        return BoundTerm(const, ref[0].name if ref else None, _pos(meta))

    def bound_max(self, meta, children) -> tuple[BoundTerm, ...]:
        return tuple(children)

    def sum_entry(self, meta, children) -> SumEntry:
        process, location, term = children
        return SumEntry(str(process), str(location), term, _pos(meta))

    def bound_sum(self, meta, children) -> list[SumEntry]:
        return list(children)  # a list: `remaining` tells it from the max form's tuple

    def bound_offset(self, meta, children) -> Fraction:
        return children[0]

    def cond_in(self, meta, children) -> LocationSet:
        return LocationSet(str(children[0]), tuple(str(n) for n in children[1]), _pos(meta))

    def cond_at(self, meta, children) -> LocationSet:
        return LocationSet(str(children[0]), (str(children[1]),), _pos(meta))

    def bound_when(self, meta, children) -> tuple[LocationSet, ...]:
        return tuple(children)

    def remaining(self, meta, children) -> _Item:
        terms, *rest = children
        offset = next((c for c in rest if isinstance(c, Fraction)), Fraction(0))
        when = next((c for c in rest if isinstance(c, tuple)), ())
        entries: tuple[SumEntry, ...] = ()
        if isinstance(terms, list):
            terms, entries = (), tuple(terms)
        return _Item("remaining", Remaining(terms, offset, when, _pos(meta), sum=entries), _pos(meta))

    def system(self, meta, children) -> _Item:
        return _Item("system", str(children[0]), _pos(meta))

    def start(self, meta, children) -> Model:
        single: dict[str, object] = {}
        for kind, what in (("system", "system name"), ("goal", "goal")):
            found = [item for item in children if item.kind == kind]
            for item in found[1:]:
                self._error(item.pos, f"the {what} is given twice (at most one per model)")
            if found:
                single[kind] = found[0].value
        names = {}
        for kind in ("clock", "event"):
            declared = [token for tokens in _of(children, kind) for token in tokens]
            self.source.extend((kind,), [_pos(token) for token in declared])
            names[kind] = tuple(str(token) for token in declared)
        channels = []
        for channel, symbols in _of(children, "channel"):
            self.source.extend(("symbol", len(channels)), [_pos(s) for s in symbols])
            channels.append(channel)
        return Model(
            name=single.get("system") or _default_name(self.filename),
            clocks=names["clock"],
            events=names["event"],
            channels=tuple(channels),
            processes=tuple(_of(children, "process")),
            goal=single.get("goal", ()),
            remaining=tuple(_of(children, "remaining")),
            pos=Pos(1, 1),
        )


def _of(items: list[_Item], kind: str) -> list:
    return [item.value for item in items if item.kind == kind]


def _default_name(filename: str) -> str:
    stem = "" if filename.startswith("<") else Path(filename).stem
    name = re.sub(r"\W", "_", stem, flags=re.ASCII)
    if name[:1].isdigit():
        name = "_" + name
    return name if is_name(name) else "model"


# --- public API ------------------------------------------------------------------------------


def _tree(text: str, start: str, filename: str):
    try:
        return _lark().parse(text, start=start)
    except UnexpectedInput as exc:
        raise ModelError([_syntax_diagnostic(exc, text, filename)]) from None


def _split(diagnostics: list[Diagnostic]) -> tuple[list[Diagnostic], list[Diagnostic]]:
    ordered = sorted(diagnostics, key=lambda d: (d.line, d.column))
    return [d for d in ordered if d.severity == "error"], [d for d in ordered if d.severity == "warning"]


def parse_with_warnings(text: str, filename: str = "<string>") -> tuple[Model, list[Diagnostic]]:
    """Parse and check a model; raise :class:`ModelError` on errors, return the warnings."""
    builder = _Builder(filename)
    model = builder.transform(_tree(text, "start", filename))
    errors, warnings = _split(builder.diagnostics + check_model(model, filename, builder.source))
    if errors:
        raise ModelError(errors)
    return model, warnings


def parse(text: str, filename: str = "<string>") -> Model:
    """Parse and check a model written in the swa language."""
    return parse_with_warnings(text, filename)[0]


def read_source(path: str | Path) -> str:
    """The text of a model file; unreadable or non-UTF-8 files raise :class:`ModelError`."""
    name = str(path)
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise ModelError([Diagnostic(name, 0, 0, f"cannot read file: {exc.strerror or exc}")]) from None
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        column = exc.start - (data.rfind(b"\n", 0, exc.start) + 1) + 1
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
    builder = _Builder(filename)
    goal = builder.transform(_tree(text, "goal_expr", filename))
    errors, _ = _split(builder.diagnostics + check_goal(goal, model, filename))
    if errors:
        raise ModelError(errors)
    return goal
