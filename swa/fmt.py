"""Canonical pretty-printing of a model in the swa language.

For every model ``M`` that the language can express, ``parse(format_model(M)) == M``.
A model built in Python that the language cannot express (a name that is not an identifier,
a negative constant, a global clock hidden by a local one where it is used) raises ValueError.
"""

from __future__ import annotations

from fractions import Fraction

from swa.model import Atom, BoundTerm, Channel, ChannelOp, Edge, Location, Model, Process, Remaining, Reset
from swa.parser import MAX_DIGITS, is_name

WIDTH = 100
"""Bodies that fit on one line of this width are printed on one line."""

INDENT = "    "


def format_number(value: Fraction | int) -> str:
    """An exact decimal when the denominator divides a power of ten (``42.4264``), else ``p/q``."""
    q = Fraction(value)
    if q < 0:
        raise ValueError(f"negative constant {q} cannot be written in the swa language")
    rest, places = q.denominator, 0
    for factor in (2, 5):
        count = 0
        while rest % factor == 0:
            rest, count = rest // factor, count + 1
        places = max(places, count)
    if rest == 1:
        digits = str(q.numerator * 10**places // q.denominator).rjust(places + 1, "0")
        if len(digits) <= MAX_DIGITS:
            return f"{digits[:-places]}.{digits[-places:]}" if places else digits
    if max(len(str(q.numerator)), len(str(q.denominator))) > MAX_DIGITS:
        raise ValueError(f"constant {q} has more than {MAX_DIGITS} digits")
    return f"{q.numerator}/{q.denominator}"


def _name(name: str) -> str:
    if not is_name(name):
        raise ValueError(f"{name!r} is not a valid name in the swa language (or is a keyword)")
    return name


def _clock(clock: str, proc: Process | None) -> str:
    """``clock`` as written inside ``proc`` (or at top level when ``proc`` is None)."""
    if proc is not None and clock in proc.clocks:
        return _name(clock.removeprefix(proc.name + "."))
    if proc is not None and f"{proc.name}.{clock}" in proc.clocks:
        raise ValueError(f"global clock {clock!r} is hidden by the local clock {proc.name}.{clock}")
    return ".".join(_name(part) for part in clock.split(".", 1))


def _atoms(atoms: tuple[Atom, ...], proc: Process) -> str:
    return " && ".join(f"{_clock(a.clock, proc)} {a.op} {format_number(a.const)}" for a in atoms)


def _resets(resets: tuple[Reset, ...], proc: Process) -> str:
    return ", ".join(f"{_clock(r.clock, proc)} := {format_number(r.value)}" for r in resets)


def _channel_op(op: ChannelOp) -> str:
    return f"{'push' if op.push else 'pop'} {_name(op.channel)}({_name(op.symbol)});"


def _block(head: str, attrs: list[str], depth: int) -> list[str]:
    """``head;``, ``head { a; b; }`` when it fits, else one attribute per line."""
    pad = INDENT * depth
    if not attrs:
        return [f"{pad}{head};"]
    one_line = f"{pad}{head} {{ {' '.join(attrs)} }}"
    if len(one_line) <= WIDTH:
        return [one_line]
    return [f"{pad}{head} {{", *(f"{pad}{INDENT}{a}" for a in attrs), f"{pad}}}"]


def _location(loc: Location, proc: Process) -> list[str]:
    flags = "".join(f" {flag}" for flag, on in (("initial", loc.initial), ("urgent", loc.urgent)) if on)
    attrs = []
    if loc.invariant:
        attrs.append(f"invariant {_atoms(loc.invariant, proc)};")
    if loc.stopped:
        attrs.append(f"stop {', '.join(_clock(c, proc) for c in loc.stopped)};")
    return _block(f"location {_name(loc.name)}{flags}", attrs, 1)


def _edge(edge: Edge, proc: Process) -> list[str]:
    attrs = []
    if edge.guard:
        attrs.append(f"guard {_atoms(edge.guard, proc)};")
    if edge.sync is not None:
        attrs.append(f"sync {_name(edge.sync.label)}{'!' if edge.sync.send else '?'};")
    attrs.extend(_channel_op(op) for op in edge.channel_ops)
    if edge.resets:
        attrs.append(f"reset {_resets(edge.resets, proc)};")
    return _block(f"edge {_name(edge.source)} -> {_name(edge.target)}", attrs, 1)


def _process(proc: Process) -> list[str]:
    lines = [f"process {_name(proc.name)} {{"]
    if proc.clocks:
        for clock in proc.clocks:
            if not clock.startswith(proc.name + "."):
                raise ValueError(f"local clock {clock!r} of process {proc.name} must be named {proc.name}.x")
        lines.append(f"{INDENT}clock {', '.join(_clock(c, proc) for c in proc.clocks)};")
    for loc in proc.locations:
        lines.extend(_location(loc, proc))
    for edge in proc.edges:
        lines.extend(_edge(edge, proc))
    return [*lines, "}"]


def _channel(channel: Channel) -> str:
    if not channel.symbols:
        raise ValueError(f"channel {channel.name!r} has no symbols")
    if channel.capacity < 0:
        raise ValueError(f"channel {channel.name!r} has a negative capacity")
    symbols = ", ".join(_name(s) for s in channel.symbols)
    return f"channel {_name(channel.name)} capacity {channel.capacity} symbols {symbols};"


def _term(t: BoundTerm) -> str:
    return format_number(t.const) + (f" - {_clock(t.clock, None)}" if t.clock is not None else "")


def _remaining(bound: Remaining) -> str:
    if bound.sum:
        text = "sum { " + ", ".join(f"{_name(e.process)}.{_name(e.location)}: {_term(e.term)}"
                                    for e in bound.sum) + " }"
    else:
        terms = [_term(t) for t in bound.terms]
        text = terms[0] if len(terms) == 1 else f"max({', '.join(terms)})"
    if bound.offset:
        text += f" + {format_number(bound.offset)}"
    if bound.when:
        conds = [
            f"{_name(c.process)}.{_name(c.locations[0])}" if len(c.locations) == 1
            else f"{_name(c.process)} in {{{', '.join(_name(n) for n in c.locations)}}}"
            for c in bound.when
        ]
        text += " when " + " && ".join(conds)
    return f"remaining >= {text};"


def format_model(model: Model) -> str:
    """The model as canonical swa text."""
    header = [f"system {_name(model.name)};"]
    declarations = []
    if model.clocks:
        declarations.append(f"clock {', '.join(_name(c) for c in model.clocks)};")
    if model.events:
        declarations.append(f"event {', '.join(_name(e) for e in model.events)};")
    declarations.extend(_channel(c) for c in model.channels)
    sections = [header] + ([declarations] if declarations else []) + [_process(p) for p in model.processes]
    footer = []
    if model.goal:
        atoms = " && ".join(f"{_name(a.process)}.{_name(a.location)}" for a in model.goal)
        footer.append(f"goal {atoms};")
    footer.extend(_remaining(r) for r in model.remaining)
    if footer:
        sections.append(footer)
    return "\n\n".join("\n".join(lines) for lines in sections) + "\n"
