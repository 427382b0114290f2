"""The table-driven parser (swa/lalr.py) accepts what lark accepts, token for token, and the shipped
tables (grammars/swa_lalr.json) are those of the grammar (swa/lalr_table.py)."""

from __future__ import annotations

import json
import random

import lark
import pytest
from swa.grammars import TABLES
from test_parser import EXAMPLE

from swa.lalr import Parser, Rejected
from swa.lalr_table import FORMAT, build_table, grammar_text, lark_parser, table
from swa.parser import _Builder


def test_shipped_tables_are_the_grammars():
    """Fails after an edit of grammars/swa.lark until `python -m swa.lalr_table` is run (the parser
    would still be right, rebuilding the tables on every start, but slow to start)."""
    shipped = json.loads(TABLES.read_text(encoding="utf-8"))
    assert (shipped["format"], shipped["grammar"], shipped["lark_version"]) == (FORMAT, grammar_text(),
                                                                                  lark.__version__)
    assert json.loads(json.dumps(build_table(grammar_text()))) == shipped  # lark computes them the same way each run
    assert table() == shipped


def test_tables_are_rebuilt_for_another_grammar():
    text = grammar_text().replace('"edge"', '"arc"')
    model = Parser(build_table(text)).parse("process P { location a initial; arc a -> a; }", "start",
                                            _Builder("<string>", ""), contextual=False)
    assert model.process("P").edges[0].source == "a"


def _outcome(parser: Parser, text: str, contextual: bool):
    try:
        return parser.parse(text, "start", _Builder("<string>", text), contextual)
    except Rejected:
        return None


def _mutants(text: str, count: int, seed: int) -> list[str]:
    """Texts one edit away from ``text``: a span deleted, or a word or sign put in or doubled."""
    rng = random.Random(seed)
    words = ["edge", "x", "initial", ";", "{", "}", ".", "1", "1.5", ">=", "->", ":=", "&&", "/", "-", "//",
             "/*", "*/", "stop", "in", "\ufeff", "é", "\t", "\n"]
    out = []
    for _ in range(count):
        at = rng.randrange(len(text))
        if rng.random() < 0.4:
            out.append(text[:at] + text[at + rng.randint(1, 4):])
        else:
            glue = rng.choice(["", " "])
            out.append(text[:at] + rng.choice(words) + glue + text[at:])
    return out


@pytest.mark.parametrize("seed", [1, 2])
def test_both_scannings_accept_exactly_what_lark_accepts(seed):
    parser, reference = Parser(table()), lark_parser()
    glued = ["process P { location a initial; location x; edgex -> a; }",
             "process P { location ainitial; }", "clock x; process P { location a initial { stopx; } }"]
    accepted = 0
    for text in _mutants(EXAMPLE, 60, seed) + glued:
        try:
            reference.parse(text, start="start")
            lark_accepts = True
        except lark.exceptions.UnexpectedInput:
            lark_accepts = False
        fast, contextual = _outcome(parser, text, False), _outcome(parser, text, True)
        assert (contextual is not None) == lark_accepts, text
        if fast is not None:
            assert fast == contextual, text
        accepted += lark_accepts
    assert 10 <= accepted
