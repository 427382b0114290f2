"""Static checks: every broken model in tests/broken/ gives exactly the diagnostics it expects.

Each file lists its expected diagnostics in comments ``// expect: LINE:COL: SEVERITY: TEXT``;
the test asserts that a diagnostic with that position and severity contains TEXT, and that
no other error (or, for a file that parses, no other warning) is reported.
"""

from __future__ import annotations

import re
from fractions import Fraction
from pathlib import Path

import pytest

from swa.errors import Diagnostic, ModelError
from swa.model import Atom, Channel, Edge, Location, Model, Process
from swa.parser import load, load_with_warnings, parse, parse_with_warnings
from swa.wellformed import check_model

BROKEN = Path(__file__).parent / "broken"
EXPECT = re.compile(r"// expect: (\d+):(\d+): (error|warning): (.*)")


def _expected(path: Path) -> list[tuple[int, int, str, str]]:
    found = EXPECT.findall(path.read_text(encoding="utf-8"))
    return [(int(line), int(col), severity, text.strip()) for line, col, severity, text in found]


def _diagnostics(path: Path) -> list[Diagnostic]:
    try:
        return load_with_warnings(path)[1]
    except ModelError as exc:
        return exc.diagnostics


@pytest.mark.parametrize("path", sorted(BROKEN.glob("*.swa")), ids=lambda p: p.stem)
def test_broken_model(path: Path) -> None:
    expected = _expected(path)
    assert expected, f"{path.name} lists no '// expect:' line"
    got = _diagnostics(path)
    for line, col, severity, text in expected:
        at = [d for d in got if (d.line, d.column, d.severity) == (line, col, severity)]
        assert any(text in d.message for d in at), (
            f"{path.name}: no {severity} at {line}:{col} containing {text!r}; got:\n"
            + "\n".join(map(str, got))
        )
    assert len(got) == len(expected), "\n".join(map(str, got))
    assert all(d.file == str(path) for d in got)


def test_model_error_lists_every_error_and_prints_file_line_col() -> None:
    with pytest.raises(ModelError) as info:
        load(BROKEN / "undeclared.swa")
    assert len(info.value.diagnostics) == 8
    first = str(info.value).splitlines()[0]
    assert first == (
        f"{BROKEN / 'undeclared.swa'}:9:39: error: undeclared clock 'y' "
        "(declare it with 'clock y;' at top level or inside process P)"
    )


def test_warnings_do_not_stop_parsing() -> None:
    model, warnings = parse_with_warnings("event e; process P { location l initial; }")
    assert model.events == ("e",)
    assert [str(w) for w in warnings] == ["<string>:1:7: warning: event 'e' is declared but never used"]
    assert parse("event e; process P { location l initial; }") == model


def test_iswa_equality_guard_or_reset_allows_start_and_stop() -> None:
    text = """clock x; process P { location a initial; location b { stop x; }
      edge a -> b { guard x == 2; } edge b -> a { reset x := 0; } edge a -> a; }"""
    assert parse(text).process("P").edges[0].guard[0].op == "=="


def test_iswa_applies_to_global_clocks_stopped_by_a_process() -> None:
    text = "clock t; process P { location a initial; location b { stop t; } edge a -> b; }"
    with pytest.raises(ModelError, match="clock 't' runs in a but is stopped in b"):
        parse(text)


def test_own_qualified_clock_is_allowed() -> None:
    model = parse("process P { clock x; location a initial { invariant P.x <= 1; } }")
    assert model.process("P").location("a").invariant[0].clock == "P.x"


def test_file_that_is_not_utf8(tmp_path: Path) -> None:
    path = tmp_path / "bad.swa"
    path.write_bytes(b"clock x;\nprocess \xff P { }")
    with pytest.raises(ModelError) as info:
        load(path)
    assert str(info.value) == f"{path}:2:9: error: file is not UTF-8 text (byte 0xff)"


def test_columns_after_a_byte_order_mark_count_characters(tmp_path: Path) -> None:
    path = tmp_path / "bom.swa"
    path.write_bytes("\ufeffclock é;".encode() + b" \xff")
    with pytest.raises(ModelError) as info:
        load(path)
    assert str(info.value) == f"{path}:1:10: error: file is not UTF-8 text (byte 0xff)"
    path.write_bytes("\ufeffclock $x;".encode())
    with pytest.raises(ModelError) as info:
        load(path)
    assert str(info.value).startswith(f"{path}:1:7: error: syntax error: unexpected character '$'")
    with pytest.raises(ModelError, match="^<string>:1:7: error: syntax error: unexpected character"):
        parse("\ufeffclock $x;")


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(ModelError, match="cannot read file"):
        load(tmp_path / "absent.swa")
    with pytest.raises(ModelError, match="cannot read file"):
        load(tmp_path)


@pytest.mark.parametrize(
    "text",
    ["", "\x00", "process", "}}}}", "clock " + "9" * 5000 + ";", "/*/", "\ufeff", "process P { " * 1000],
)
def test_garbage_gives_diagnostics_not_tracebacks(text: str) -> None:
    with pytest.raises(ModelError) as info:
        parse(text)
    assert info.value.diagnostics and all(d.line >= 1 for d in info.value.diagnostics)


def test_checks_work_on_models_built_in_python() -> None:
    model = Model(
        "m",
        processes=(Process("P", locations=(Location("a"),), edges=(Edge("a", "z"),)),),
    )
    messages = [d.message for d in check_model(model)]
    assert "process P has no initial location (mark exactly one with 'location NAME initial')" in messages
    assert "process P has no location 'z'" in messages


def test_negative_constants_and_empty_channels_of_models_built_in_python() -> None:
    location = Location("l", initial=True, invariant=(Atom("x", "<=", Fraction(-1)),))
    model = Model(
        "m", clocks=("x",), channels=(Channel("q", 1, ()),), processes=(Process("P", locations=(location,)),)
    )
    messages = [d.message for d in check_model(model)]
    assert messages == [
        "channel 'q' has no symbols",
        "negative constant -1: clock constraints use constants >= 0",
    ]


@pytest.mark.parametrize(
    "text",
    [
        "clock x; process P { location l initial { invariant x <= 1/" + "7" * 60 + "; } }",
        "channel q capacity " + "7" * 60 + " symbols a; process P { location l initial; }",
    ],
)
def test_a_too_long_constant_is_reported_once(text: str) -> None:
    with pytest.raises(ModelError) as info:
        parse(text)
    assert [d.message for d in info.value.diagnostics] == ["constant too long: 60 digits (at most 50)"]


def test_positions_inside_a_duplicate_process_are_its_own() -> None:
    text = "process P { location a initial; }\nprocess P { location b initial { stop y; } edge b -> c; }"
    with pytest.raises(ModelError) as info:
        parse(text)
    assert [str(d) for d in info.value.diagnostics] == [
        "<string>:2:9: error: duplicate process 'P' (first declared at 1:9)",
        "<string>:2:39: error: undeclared clock 'y' (declare it with 'clock y;' at top level or inside process P)",
        "<string>:2:54: error: process P has no location 'c'",
    ]
