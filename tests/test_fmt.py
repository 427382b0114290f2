"""The formatter: canonical text that parses back to the same model."""

from __future__ import annotations

from fractions import Fraction
from pathlib import Path

import pytest

from swa.fmt import format_model, format_number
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
    Process,
    Remaining,
    Reset,
    Sync,
)
from swa.parser import load, parse

MODELS = sorted((Path(__file__).parent.parent / "models").rglob("*.swa"))

INLINE = {
    "everything": """
        system all; // comments vanish
        clock t, u; event go, ack; channel q capacity 3 symbols a, b; channel r capacity 1 symbols z;
        process P {
          clock x, t;   /* P.t hides the global t inside P */
          location idle initial { invariant x <= 1/3 && P.t <= 2.5; }
          location busy urgent { stop x, u; }
          location both urgent;
          edge idle -> busy {
            guard x == 1/3 && u >= 0.0625; sync go!; push q(a); pop r(z); reset x := 0, u := 1;
          }
          edge busy -> idle { guard x <= 7 && x == 0; sync ack?; reset u := 0; }
          edge busy -> busy;
        }
        process Q { location s initial; edge s -> s { sync go?; } edge s -> s { sync ack!; push r(z); } }
        goal P.busy && Q.s;
        remaining >= max(10 - P.x, 4 - u, 1/7);
        remaining >= 3 - P.x + 1.5 when P in {idle, busy} && Q.s;
    """,
    "minimal": "process P { location l initial; }",
    "single bound": "clock c; process P { location l initial; } remaining >= 2.5 - c;",
    "long edge": "clock c; process P { location l initial; edge l -> l { "
    + " ".join(f"guard c <= {i};" for i in range(30))
    + " } }",
}


@pytest.mark.parametrize("path", MODELS, ids=lambda p: str(p.relative_to(p.parents[1])))
def test_round_trip_of_shipped_models(path: Path) -> None:
    model = load(path)
    assert parse(format_model(model)) == model


def _round_trip(model: Model) -> str:
    text = format_model(model)
    again = parse(text)
    assert again == model
    assert format_model(again) == text
    return text


@pytest.mark.parametrize("name", INLINE)
def test_round_trip_of_inline_models(name: str) -> None:
    _round_trip(parse(INLINE[name]))


def test_canonical_layout() -> None:
    text = """system s; clock t; event e; channel q capacity 2 symbols a, b;
    process P { clock x; location l initial { invariant x <= 3; stop t; } location m urgent;
    edge l -> m { guard x >= 1; sync e!; push q(a); reset x := 0, t := 0; } }
    process Q { location n initial; edge n -> n { sync e?; pop q(a); } }
    goal P.m; remaining >= 42.4264 - t;"""
    assert format_model(parse(text)) == (
        "system s;\n"
        "\n"
        "clock t;\n"
        "event e;\n"
        "channel q capacity 2 symbols a, b;\n"
        "\n"
        "process P {\n"
        "    clock x;\n"
        "    location l initial { invariant x <= 3; stop t; }\n"
        "    location m urgent;\n"
        "    edge l -> m { guard x >= 1; sync e!; push q(a); reset x := 0, t := 0; }\n"
        "}\n"
        "\n"
        "process Q {\n"
        "    location n initial;\n"
        "    edge n -> n { sync e?; pop q(a); }\n"
        "}\n"
        "\n"
        "goal P.m;\n"
        "remaining >= 42.4264 - t;\n"
    )


def test_long_bodies_are_split_one_attribute_per_line() -> None:
    lines = format_model(parse(INLINE["long edge"])).splitlines()
    edge = lines.index("    edge l -> l {")
    assert lines[edge + 1].startswith("        guard c <= 0 && c <= 1")
    assert lines[edge + 2] == "    }"
    assert all(len(line) <= 100 for line in lines if "guard" not in line)


@pytest.mark.parametrize(
    ("value", "text"),
    [
        (Fraction(0), "0"),
        (Fraction(7), "7"),
        (Fraction(1, 2), "0.5"),
        (Fraction("42.4264"), "42.4264"),
        (Fraction(1, 20), "0.05"),
        (Fraction(1, 3), "1/3"),
        (Fraction(22, 6), "11/3"),
        (Fraction(1, 2**100), f"1/{2**100}"),
        (3, "3"),
    ],
)
def test_format_number(value: Fraction, text: str) -> None:
    assert format_number(value) == text


def test_model_built_in_python_round_trips() -> None:
    root2 = Fraction("1.4142")
    a = Process(
        "A",
        clocks=("A.x",),
        locations=(
            Location("l0", initial=True, invariant=(Atom("A.x", "<=", 30 * root2),)),
            Location("l1", stopped=("A.x",)),
        ),
        edges=(
            Edge(
                "l0",
                "l1",
                guard=(Atom("A.x", "==", Fraction(1, 2**40)),),
                sync=Sync("e", True),
                channel_ops=(ChannelOp("q", True, "s"),),
            ),
            Edge("l1", "l0", resets=(Reset("A.x", Fraction(0)), Reset("g", Fraction(2, 3)))),
        ),
    )
    b = Process(
        "B",
        locations=(Location("m", initial=True),),
        edges=(Edge("m", "m", sync=Sync("e", False), channel_ops=(ChannelOp("q", False, "s"),)),),
    )
    model = Model(
        "built",
        clocks=("g",),
        events=("e",),
        channels=(Channel("q", 1, ("s",)),),
        processes=(a, b),
        goal=(GoalAtom("A", "l1"),),
        remaining=(Remaining((BoundTerm(Fraction(5), "A.x"), BoundTerm(Fraction(1)))),
                   Remaining((BoundTerm(Fraction(2), "g"),), Fraction(1, 3), (LocationSet("A", ("l1",)),))),
    )
    _round_trip(model)


def _one_location(location: Location, clocks: tuple[str, ...] = (), local: tuple[str, ...] = ()) -> Model:
    return Model("m", clocks=clocks, processes=(Process("P", clocks=local, locations=(location,)),))


@pytest.mark.parametrize(
    ("model", "message"),
    [
        (Model("bad name", processes=(Process("P"),)), "not a valid name"),
        (_one_location(Location("l", invariant=(Atom("x", "<=", Fraction(-1)),))), "negative constant"),
        (_one_location(Location("l", stopped=("x",)), ("x",), ("P.x",)), "hidden by the local clock"),
    ],
)
def test_unprintable_models_raise_value_error(model: Model, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        format_model(model)
