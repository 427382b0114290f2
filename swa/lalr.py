"""A table-driven LALR(1) parser: lark's contextual lexer and parse loop, run on the tables that
:mod:`swa.lalr_table` copied out of lark, building values as it reduces (no parse tree).

It accepts exactly what lark's LALR parser of the same grammar accepts, token for token: in each
parser state it scans with that state's regular expression (the terminals the state accepts plus
the ignored ones, in lark's order, keywords folded into the name terminal as lark's ``unless``
callbacks do), and it shifts and reduces as lark's ``ParserState.feed_token`` does. It does not
explain rejections: :class:`Rejected` says only where it stopped, and the caller asks lark itself
for the diagnostic (:mod:`swa.parser`), so error messages are lark's.

A rule's value is ``builder.NAME(begin, children)`` (NAME: the rule's alias or name): ``begin`` is
the offset in the text of the first token the rule spans (lark's ``propagate_positions``; None
for an empty rule), ``children`` the values of the symbols lark keeps, a token as its
``(text, offset)``. A ``?rule`` with one child is that child; ``_helper`` rules (lark's
expansions of ``x*``) are spliced into their parent. :func:`line_starts` turns offsets into
lines and columns.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from typing import Any

Table = dict[str, Any]
"""``states``: per parser state, symbol -> action (``>= 0`` shift/goto that state, ``< 0`` reduce
rule ``-1 - action``); ``lexer_of``: per state, its scanner's index; ``scanners``: per scanner,
``(regex, unless)`` where ``unless`` maps a regex terminal to ``{text: keyword}``; ``scanner``:
the scanner of every terminal (lark's root lexer), ``alternatives``: per terminal it can return
that a regex terminal also matches (a keyword, matched by NAME), the kinds it may stand for, in
lark's order of preference (the keyword, then the regex terminals);
``ignore``: the ignored terminals; ``rules``: per rule, ``(origin, size, kept, action)`` with
``kept`` the ``(index, inline)`` pairs of the children kept and ``action`` the callback name,
``"_inline"`` (a helper rule, spliced into its parent) or ``"?name"`` (a ``?rule``: its single
child itself, else callback ``name``); ``start_states``/``end_states`` per start symbol;
``terminals``: terminal -> ``(regex, literal text or None)``; ``grammar``: the text they were made
from; ``format`` (``swa.lalr_table.FORMAT``) and ``lark_version`` (of the lark that computed them)."""

Token = tuple[str, int]
"""A terminal as read: its text and the offset of its first character."""


class Rejected(Exception):
    """The text is not in the language (lark gives the diagnostic); ``offset``: where it stopped."""

    def __init__(self, offset: int) -> None:
        super().__init__(offset)
        self.offset = offset


def line_starts(text: str) -> list[int]:
    """The offset where each line of ``text`` starts: offset ``o`` is on line
    ``bisect_right(starts, o)``, column ``o - starts[line - 1] + 1`` (lark's convention)."""
    return [0] + [m.end() for m in re.finditer("\n", text)]


_CALL, _PASS, _PICK, _SPLICE, _HELPER = range(5)
"""How a reduction makes its value: call the builder on all children, pass the one kept child
on (a ``?rule``), call it on the kept children, splice helper lists then call (or pass), or make
a helper list."""


class Parser:
    """The parser of one grammar's tables; :meth:`parse` may be called again and again."""

    def __init__(self, table: Table) -> None:
        self.table = table
        self.states: list[dict[str, int]] = table["states"]
        self.ignore = frozenset(table["ignore"])
        self._scanners: list[tuple[Callable, dict[str, dict[str, str]]] | None] = [None] * len(self.states)
        """Per parser state, its scanner (compiled when first used): ``match`` and ``unless`` keywords."""
        self._compiled: dict[int, tuple[Callable, dict[str, dict[str, str]]]] = {}
        self._root: tuple[Callable, dict[str, dict[str, str]]] | None = None

    def _scanner(self, state: int) -> tuple[Callable, dict[str, dict[str, str]]]:
        index = self.table["lexer_of"][state]
        if index not in self._compiled:
            pattern, unless = self.table["scanners"][index]
            self._compiled[index] = (re.compile(pattern).match, unless)
        scanner = self._scanners[state] = self._compiled[index]
        return scanner

    def parse(self, text: str, start: str, builder: object, contextual: bool = True) -> Any:
        """The value of ``text`` derived from ``start``; raises :class:`Rejected`.

        ``contextual=False`` scans with one scanner of every terminal instead, lark's root
        lexer, and gives each token the first of its possible kinds that the state accepts
        (``alternatives``: a keyword, else the name). That is faster (one regular expression
        to compile, not one per state) and accepts only what the contextual scanning accepts,
        token for token: the first terminal matching at a place among all of them, when the
        state accepts it, is the first among the state's. It rejects a few texts lark accepts
        (a keyword glued to a name, as in ``edgex -> a``, read by lark as ``edge x -> a``):
        parse those again with ``contextual=True``."""
        states, ignore, scanners = self.states, self.ignore, self._scanners
        alternatives = self.table["alternatives"]
        if not contextual:
            if self._root is None:
                pattern, unless = self.table["scanner"]
                self._root = (re.compile(pattern).match, unless)
            match, unless = self._root
        rules = [_reduction(rule, builder) for rule in self.table["rules"]]
        end_state = self.table["end_states"][start]
        state = self.table["start_states"][start]
        stack: list[Any] = [state]
        """The start state, then per symbol shifted: its value, its begin offset, the state after it."""
        pos, end = 0, len(text)
        while True:
            # the next token, scanned by the current state's scanner (kind $END at the end)
            kind, token = "$END", None
            while pos < end:
                if contextual:
                    match, unless = scanners[state] or self._scanner(state)
                m = match(text, pos)
                if m is None:
                    raise Rejected(pos)
                kind = m.lastgroup
                if kind in ignore:
                    pos = m.end()
                    kind = "$END"
                    continue
                begin, pos = m.span(kind)
                token = (text[begin:pos], begin)
                if unless and kind in unless:
                    kind = unless[kind].get(token[0], kind)
                if not contextual and kind in alternatives and kind not in states[state]:
                    for other in alternatives[kind]:
                        if other in states[state]:
                            kind = other
                            break
                break
            # the reductions it calls for, then its shift
            actions = states[state]
            while True:
                action = actions.get(kind)
                if action is None:
                    raise Rejected(end if token is None else token[1])
                if action >= 0:
                    if token is None:
                        raise Rejected(end)  # lark never shifts the end marker either
                    state = action
                    stack += (token, token[1], state)
                    break
                origin, size, mode, arg, callback = rules[-1 - action]
                if size == 1:  # the most frequent case: replace the top value and state in place
                    if mode != _PASS:
                        children = [stack[-3]]
                        stack[-3] = (callback(stack[-2], children) if mode == _CALL
                                     else callback(stack[-2], [children[i] for i in arg]) if mode == _PICK
                                     else _splice(children, arg) if mode == _HELPER
                                     else callback(stack[-2], _splice(children, arg)))
                    state = stack[-1] = states[stack[-4]][origin]
                else:
                    if size:
                        children = stack[-3 * size::3]
                        begin = stack[1 - 3 * size]
                        if begin is None:
                            begin = next((b for b in stack[1 - 3 * size::3] if b is not None), None)
                        del stack[-3 * size:]
                    else:
                        children, begin = [], None
                    if mode == _PASS:
                        value = children[arg]
                    elif mode == _CALL:
                        value = callback(begin, children)
                    elif mode == _PICK:
                        value = callback(begin, [children[i] for i in arg])
                    else:
                        value = _splice(children, arg)
                        if mode == _SPLICE:
                            value = callback(begin, value)
                    state = states[stack[-1]][origin]
                    stack += (value, begin, state)
                if token is None and state == end_state:
                    return stack[-3]
                actions = states[state]


class _Helper(list):
    """The children of a ``_helper`` rule (lark's ``item*`` expansions), spliced into the parent."""


def _splice(children: list, kept: tuple[tuple[int, bool], ...]) -> _Helper:
    out = _Helper()
    for i, inline in kept:
        if not inline:
            out.append(children[i])
        elif out:
            out += children[i]
        else:  # left recursion: grow the helper's list in place (as lark does)
            out = children[i]
    return out


def _list(begin: int | None, children: list) -> list:
    return list(children)


def _reduction(rule: list, builder: object) -> tuple[str, int, int, Any, Callable | None]:
    """``(origin, size, mode, arg, callback)`` of a rule of the table (see :data:`_CALL`)."""
    origin, size, kept, action = rule
    name = action.lstrip("?")
    callback = getattr(builder, name, None)
    picks = tuple(i for i, _ in kept)
    if action == "_inline":
        return origin, size, _HELPER, kept, None
    if any(inline for _, inline in kept):
        build = callback or _list
        if action.startswith("?"):  # a single child is passed on, as lark's ExpandSingleChild does
            def build(begin: int | None, children: list, call: Callable = build) -> Any:
                return children[0] if len(children) == 1 else call(begin, children)
        return origin, size, _SPLICE, kept, build
    if action.startswith("?") and len(picks) == 1:
        return origin, size, _PASS, picks[0], None
    if picks == tuple(range(size)):
        return origin, size, _CALL, None, callback or _list
    return origin, size, _PICK, picks, callback or _list
