"""The parser: the language's constructs become the frozen model, with exact numbers and positions."""

from __future__ import annotations

import re
from fractions import Fraction
from pathlib import Path

import pytest

from swa.errors import ModelError
from swa.model import Atom, BoundTerm, ChannelOp, GoalAtom, LocationSet, Pos, Remaining, Reset, Sync
from swa.parser import load, parse, parse_goal

EXAMPLE = """\
system jobshop;
clock t;                              // global clock
event go;                             /* handshake label */
channel q capacity 2 symbols a, b;
process P {
  location idle initial;
  location busy { invariant x <= 3; stop x; }
  location hurry urgent;
  edge idle -> busy { guard x >= 1 && x <= 2.5; sync go!; push q(a); reset x := 0; }
  clock x;                            // declared after use: still local
}
process Q {
  location wait initial;
  edge wait -> wait { sync go?; pop q(a); guard t == 1/3; reset t := 0.125; }
}
goal P.busy && Q.wait;
remaining >= max(10 - P.x, 4);
"""


def test_every_construct_becomes_the_model() -> None:
    model = parse(EXAMPLE)
    assert model.name == "jobshop"
    assert model.clocks == ("t",)
    assert model.events == ("go",)
    assert model.all_clocks == ("t", "P.x")
    (channel,) = model.channels
    assert (channel.name, channel.capacity, channel.symbols) == ("q", 2, ("a", "b"))
    p = model.process("P")
    assert p.clocks == ("P.x",)
    assert [loc.name for loc in p.locations] == ["idle", "busy", "hurry"]
    assert p.initial.name == "idle"
    assert p.location("hurry").urgent and not p.location("busy").urgent
    assert p.location("busy").invariant == (Atom("P.x", "<=", Fraction(3)),)
    assert p.location("busy").stopped == ("P.x",)
    (edge,) = p.edges
    assert (edge.source, edge.target) == ("idle", "busy")
    assert edge.guard == (Atom("P.x", ">=", Fraction(1)), Atom("P.x", "<=", Fraction(5, 2)))
    assert edge.sync == Sync("go", True)
    assert edge.channel_ops == (ChannelOp("q", True, "a"),)
    assert edge.resets == (Reset("P.x", Fraction(0)),)
    (back,) = model.process("Q").edges
    assert back.sync == Sync("go", False)
    assert back.channel_ops == (ChannelOp("q", False, "a"),)
    assert back.guard == (Atom("t", "==", Fraction(1, 3)),)
    assert back.resets == (Reset("t", Fraction(1, 8)),)
    assert model.goal == (GoalAtom("P", "busy"), GoalAtom("Q", "wait"))
    assert model.remaining == (Remaining((BoundTerm(Fraction(10), "P.x"), BoundTerm(Fraction(4)))),)


def _at(line: int, text: str, occurrence: int = 0) -> Pos:
    """The position of the ``occurrence``-th ``text`` on ``line`` of EXAMPLE."""
    source = EXAMPLE.splitlines()[line - 1]
    column = -1
    for _ in range(occurrence + 1):
        column = source.index(text, column + 1)
    return Pos(line, column + 1)


def test_positions_are_filled() -> None:
    model = parse(EXAMPLE)
    p = model.process("P")
    assert p.pos == _at(5, "P")
    assert p.location("busy").pos == _at(7, "busy")
    assert p.location("busy").invariant[0].pos == _at(7, "x <= 3")
    edge = p.edges[0]
    assert edge.pos == _at(9, "edge")
    assert edge.guard[1].pos == _at(9, "x <= 2.5")
    assert edge.sync.pos == _at(9, "sync")
    assert edge.channel_ops[0].pos == _at(9, "push")
    assert edge.resets[0].pos == _at(9, "x := 0")
    assert model.channels[0].pos == _at(4, "q")
    assert model.goal[1].pos == _at(16, "Q.wait")
    assert model.remaining[0].pos == _at(17, "remaining")
    assert model.remaining[0].terms[0].pos == _at(17, "10")
    assert model.remaining[0].terms[1].pos == _at(17, "4")


def test_equality_ignores_positions() -> None:
    assert parse(EXAMPLE) == parse("\n\n" + EXAMPLE.replace("  ", "\t"))


def test_numbers_are_exact() -> None:
    text = "clock x; process P { location a initial { invariant x <= 42.4264 && x <= 7/3 && x <= 0.1; } }"
    consts = [a.const for a in parse(text).process("P").location("a").invariant]
    assert consts == [Fraction("42.4264"), Fraction(7, 3), Fraction(1, 10)]
    assert all(type(c) is Fraction for c in consts)


def test_local_clock_shadows_global_and_qualified_names_stay() -> None:
    text = """clock x, y;
    process P { clock x; location a initial { invariant x <= 1 && y <= 2 && P.x <= 3; } }
    process Q { location b initial { invariant x <= 4; } }
    remaining >= 5 - x;"""
    model = parse(text)
    assert [a.clock for a in model.process("P").location("a").invariant] == ["P.x", "y", "P.x"]
    assert model.process("Q").location("b").invariant[0].clock == "x"
    assert model.remaining == (Remaining((BoundTerm(Fraction(5), "x"),)),)


def test_conditional_bounds_with_offsets() -> None:
    text = """clock t;
    process P { clock x; location a initial; location b; }
    process Q { location c initial; location d; }
    remaining >= 9 - P.x;
    remaining >= max(3 - P.x, 5 - t) + 2.5 when P in {a, b} && Q.d;"""
    first, second = parse(text).remaining
    assert first == Remaining((BoundTerm(Fraction(9), "P.x"),))
    assert second == Remaining((BoundTerm(Fraction(3), "P.x"), BoundTerm(Fraction(5), "t")), Fraction(5, 2),
                               (LocationSet("P", ("a", "b")), LocationSet("Q", ("d",))))


def test_keywords_may_be_used_as_names() -> None:
    model = parse("process stop { location initial initial; edge initial -> initial; }")
    assert model.process("stop").initial.name == "initial"


@pytest.mark.parametrize(
    ("filename", "name"),
    [("<string>", "model"), ("models/job-shop.swa", "job_shop"), ("3x.swa", "_3x"), ("dir/é.swa", "_")],
)
def test_default_model_name(filename: str, name: str) -> None:
    assert parse("process P { location a initial; }", filename).name == name


def test_load_uses_the_path_as_given(tmp_path: Path) -> None:
    path = tmp_path / "small.swa"
    path.write_text("process P { location a initial; edge a -> b; }", encoding="utf-8")
    with pytest.raises(ModelError) as info:
        load(path)
    assert str(info.value) == f"{path}:1:43: error: process P has no location 'b'"
    path.write_text("\ufeffprocess P { location a initial; }", encoding="utf-8")
    assert load(str(path)).name == "small"


def test_parse_goal() -> None:
    model = parse(EXAMPLE)
    assert parse_goal("Q.wait && P.idle", model) == (GoalAtom("Q", "wait"), GoalAtom("P", "idle"))
    with pytest.raises(ModelError) as info:
        parse_goal("P.idle && R.x && P.nowhere", model)
    assert [str(d) for d in info.value.diagnostics] == [
        "<goal>:1:11: error: unknown process 'R' in the goal (processes: P, Q)",
        "<goal>:1:18: error: process P has no location 'nowhere'",
    ]
    with pytest.raises(ModelError, match=r"<goal>:1:3: error: syntax error: unexpected end of file"):
        parse_goal("P.", model)


DOCS = Path(__file__).parent.parent / "docs" / "language.md"


@pytest.mark.parametrize("block", re.findall(r"```swa\n(.*?)```", DOCS.read_text(encoding="utf-8"), re.S))
def test_examples_in_the_language_docs_parse(block: str) -> None:
    parse(block, "docs/language.md")
