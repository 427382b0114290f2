"""The swa grammar compiled to the plain tables that :mod:`swa.lalr` runs (docs/language.md, "Parsing").

lark computes everything from ``grammars/swa.lark``: the LALR(1) parse table, the rules with how
each one builds its value (kept children, inlined ``_helper`` rules, ``?rule`` single-child
expansion, ``-> alias`` names) and the contextual lexer (one scanner per parser state). This
module copies them out of lark into plain dicts, lists and strings, so that the shipped file
``grammars/swa_lalr.json`` (written by ``python -m swa.lalr_table``) loads them without importing
lark and without recomputing them. That file is a cache, never a second source: it records the
grammar it was made from, and :func:`table` rebuilds the tables from the grammar whenever that
differs from the grammar now (tests/test_lalr.py fails until the shipped copy is regenerated).
"""

from __future__ import annotations

import json
import re
import sys

from swa.grammars import GRAMMAR, TABLES
from swa.lalr import Table

FORMAT = 1
"""Version of the layout of the tables (:data:`swa.lalr.Table`); with the grammar, the key of the cache."""

STARTS = ("start", "goal_expr")
"""The start symbols: a whole model, and a goal alone (``--goal``)."""


def grammar_text() -> str:
    """The grammar of the language, ``grammars/swa.lark``."""
    return GRAMMAR.read_text(encoding="utf-8")


def lark_parser(text: str | None = None):
    """lark's own LALR parser of the grammar (tree-building: used for syntax diagnostics)."""
    from lark import Lark

    return Lark(grammar_text() if text is None else text, parser="lalr", lexer="contextual",
                propagate_positions=True, start=list(STARTS))


def build_table(text: str) -> Table:
    """The tables of grammar ``text``, computed by lark."""
    from lark import __version__ as lark_version
    from lark.lexer import PatternStr
    from lark.parsers.lalr_analysis import Shift

    lark = lark_parser(text)
    parse_table = lark.parser.parser.parser.parse_table
    rules = list(lark.rules)
    rule_index = {id(rule): i for i, rule in enumerate(rules)}
    order = _canonical_order(parse_table, Shift)
    number = {state: i for i, state in enumerate(order)}
    states: list[dict[str, int]] = []
    for state in order:
        actions = {}
        for symbol, (action, arg) in parse_table.states[state].items():
            actions[str(symbol)] = number[arg] if action is Shift else -1 - rule_index[id(arg)]
        states.append(actions)

    scanners: list[tuple[str, dict[str, dict[str, str]], list[str]]] = []
    scanner_of: dict[int, int] = {}
    lexer_of = []
    contextual = lark.parser.lexer
    skip = _skip_prefix({str(t.name): t.pattern.to_regexp() for t in lark.terminals}, list(lark.ignore_tokens))
    for state in order:
        basic = contextual.lexers[state]
        if id(basic) not in scanner_of:
            scanner = basic.scanner
            (regex,) = scanner._mres  # one compiled alternation (lark splits it only past 100 groups)
            # (the skipped white space before it is an optimisation: _skip_prefix shows it changes nothing)
            unless = {str(name): {str(t.pattern.value): str(t.name) for t in callback.scanner.terminals}
                      for name, callback in sorted(basic.callback.items())}
            scanner_of[id(basic)] = len(scanners)
            scanners.append((skip + "(?:" + regex.pattern + ")" if skip else regex.pattern, unless))
        lexer_of.append(scanner_of[id(basic)])

    root = contextual.root_lexer
    (regex,) = root.scanner._mres
    alternatives: dict[str, list[str]] = {}
    for terminal in root.terminals:  # lark's order of preference
        if terminal.name in root.callback:
            for word in root.callback[terminal.name].scanner.terminals:
                alternatives.setdefault(str(word.name), [str(word.name)]).append(str(terminal.name))
    unless = {str(name): {str(t.pattern.value): str(t.name) for t in callback.scanner.terminals}
              for name, callback in sorted(root.callback.items())}
    root_scanner = (skip + "(?:" + regex.pattern + ")" if skip else regex.pattern, unless)

    compiled_rules = []
    for rule in rules:
        assert not rule.options.keep_all_tokens and not rule.options.empty_indices, rule
        kept = tuple((i, not sym.is_term and sym.name.startswith("_")) for i, sym in enumerate(rule.expansion)
                     if not (sym.is_term and sym.filter_out))
        origin = str(rule.origin.name)
        name = str(rule.alias or origin)
        if origin.startswith("_"):
            action = "_inline"
        elif rule.options.expand1 and not rule.alias:
            action = "?" + name
        else:
            action = name
        compiled_rules.append((origin, len(rule.expansion), kept, action))

    terminals = {str(t.name): (t.pattern.to_regexp(), str(t.pattern.value) if isinstance(t.pattern, PatternStr)
                               else None) for t in lark.terminals}
    return {
        "format": FORMAT,
        "lark_version": lark_version,
        "grammar": text,
        "states": states,
        "lexer_of": lexer_of,
        "scanners": scanners,
        "scanner": root_scanner,
        "alternatives": alternatives,
        "ignore": sorted(str(name) for name in lark.ignore_tokens),
        "rules": compiled_rules,
        "start_states": {s: number[parse_table.start_states[s]] for s in STARTS},
        "end_states": {s: number[parse_table.end_states[s]] for s in STARTS},
        "terminals": terminals,
    }


def _skip_prefix(terminals: dict[str, str], ignore: list[str]) -> str:
    """A regular expression for the white space every scanner may skip before its alternatives
    (``""``: none). lark's scanner matches, at each position, the first of its terminals that
    matches there; so skipping a run of characters first is the same as scanning them as an
    ignored terminal exactly when that terminal matches every run of them and no other terminal
    can start with one of them (found by reading the terminals' regular expressions)."""
    for name in ignore:
        chars = _repeated_class(terminals[name])
        if chars and all(_first_chars(regex) is not None and not (_first_chars(regex) & chars)
                         for other, regex in terminals.items() if other != name):
            return "[" + "".join(re.escape(c) for c in sorted(chars)) + "]*"
    return ""


def _repeated_class(regex: str) -> set[str]:
    """The characters of ``regex`` when it is ``[chars]+`` (one or more of a set), else none."""
    from re import _parser

    items = list(_parser.parse(regex))
    if len(items) == 1 and items[0][0] == _parser.MAX_REPEAT and items[0][1][0] >= 1:
        (inner,) = items[0][1][2]
        if inner[0] == _parser.IN and all(op == _parser.LITERAL for op, _ in inner[1]):
            return {chr(c) for _, c in inner[1]}
        if inner[0] == _parser.LITERAL:
            return {chr(inner[1])}
    return set()


def _first_chars(regex: str) -> set[str] | None:
    """The characters a match of ``regex`` can start with (None: not sure, maybe any)."""
    from re import _parser

    def first(items) -> tuple[set[str] | None, bool]:
        """(first characters, whether the sequence can match the empty string)."""
        found: set[str] = set()
        for op, arg in items:
            if op == _parser.LITERAL:
                return found | {chr(arg)}, False
            if op == _parser.IN and all(o in (_parser.LITERAL, _parser.RANGE) for o, _ in arg):
                for o, a in arg:
                    found |= {chr(a)} if o == _parser.LITERAL else set(map(chr, range(a[0], a[1] + 1)))
                return found, False
            if op in (_parser.MAX_REPEAT, _parser.MIN_REPEAT, _parser.SUBPATTERN, _parser.BRANCH):
                if op == _parser.BRANCH:
                    parts = [first(branch) for branch in arg[1]]
                else:
                    parts = [first(arg[2] if op != _parser.SUBPATTERN else arg[3])]
                if any(chars is None for chars, _ in parts):
                    return None, True
                for chars, _ in parts:
                    found |= chars
                empty = any(e for _, e in parts) or (op != _parser.SUBPATTERN and op != _parser.BRANCH
                                                     and arg[0] == 0)
                if not empty:
                    return found, False
            else:
                return None, True
        return found, True

    return first(list(_parser.parse(regex)))[0]


def _canonical_order(parse_table, shift) -> list[int]:
    """lark's states in breadth-first order from the start states, symbols in sorted order: lark
    numbers them in set order, which varies from run to run; this order does not."""
    order = [parse_table.start_states[s] for s in STARTS]
    seen = set(order)
    for state in order:
        for _symbol, (action, arg) in sorted(parse_table.states[state].items()):
            if action is shift and arg not in seen:
                seen.add(arg)
                order.append(arg)
    assert len(order) == len(parse_table.states)
    return order


def table() -> Table:
    """The tables of the grammar: the shipped copy when it was made from this grammar, else rebuilt."""
    text = grammar_text()
    try:
        shipped: Table = json.loads(TABLES.read_text(encoding="utf-8"))
    except (OSError, ValueError):  # not generated yet, or damaged
        shipped = {}
    if shipped.get("format") == FORMAT and shipped.get("grammar") == text:
        return shipped
    return build_table(text)


def main() -> int:
    """Regenerate ``grammars/swa_lalr.json`` from ``grammars/swa.lark``."""
    from swa.console import write_text_atomic

    target = TABLES
    write_text_atomic(target, json.dumps(build_table(grammar_text()), sort_keys=True, separators=(",", ":")) + "\n")
    print(f"wrote {target}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
