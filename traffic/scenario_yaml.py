"""Reading a scenario (:mod:`traffic.scenario`) from YAML; the format is documented in docs/traffic.md.

Numbers are read from the source text of the YAML scalars (``yaml.compose``), so ``42.4264`` is
the exact rational 424264/10000, never a float. Every problem is reported as a
:class:`swa.errors.Diagnostic` naming the file, the line and column of the YAML node and its key
path; :func:`load` raises :class:`traffic.scenario.ScenarioError` with all of them.
"""

from __future__ import annotations

import re
from dataclasses import fields
from fractions import Fraction
from pathlib import Path

import yaml

from swa.errors import Diagnostic
from traffic.params import PARAM_NAMES, Params
from traffic.scenario import Car, Node, Route, Scenario, ScenarioError, Section, Step, spacing_conflicts

IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
CAR_ID = re.compile(r"[A-Za-z0-9_]+\Z")
MAX_DIGITS = 40
"""Most digits in a number literal (integer and fraction part together, or numerator and denominator)."""
MAX_EXPONENT = 40
"""Largest exponent magnitude of a literal such as ``1e-6``. Both limits are checked on the text, before
any conversion, so a literal like ``1e1000000000`` is refused at once instead of taking minutes to convert."""
MAX_DEPTH = 20
"""Deepest nesting of YAML collections accepted (a scenario needs 4)."""
_DECIMAL = re.compile(r"[+-]?(?P<int>[0-9]*)(?:\.(?P<frac>[0-9]*))?(?:[eE](?P<exp>[+-]?[0-9]+))?\Z")
_RATIO = re.compile(r"[+-]?(?P<num>[0-9]+)/(?P<den>[0-9]+)\Z")


class _Reader:
    """Walks composed YAML nodes, collecting diagnostics instead of raising."""

    def __init__(self, source: str) -> None:
        self.source = source
        self.errors: list[Diagnostic] = []

    def error(self, node: yaml.Node | None, where: str, message: str) -> None:
        line, col = (node.start_mark.line + 1, node.start_mark.column + 1) if node is not None else (0, 0)
        self.errors.append(Diagnostic(self.source, line, col, f"{where}: {message}"))

    def mapping(self, node: yaml.Node, where: str) -> dict[str, tuple[yaml.Node, yaml.Node]] | None:
        """Key text -> (key node, value node); reports non-mappings and duplicate keys."""
        if not isinstance(node, yaml.MappingNode):
            self.error(node, where, "expected a mapping (key: value lines)")
            return None
        out: dict[str, tuple[yaml.Node, yaml.Node]] = {}
        for key, value in node.value:
            if not isinstance(key, yaml.ScalarNode):
                self.error(key, where, "expected a plain key")
                continue
            if key.value in out:
                self.error(key, f"{where}.{key.value}", "duplicate key")
                continue
            out[key.value] = (key, value)
        return out

    def keys(self, entries: dict, allowed: tuple[str, ...], required: tuple[str, ...], node, where) -> bool:
        ok = True
        for name, (key, _) in entries.items():
            if name not in allowed:
                self.error(key, f"{where}.{name}", f"unknown key (expected one of: {', '.join(allowed)})")
                ok = False
        for name in required:
            if name not in entries:
                self.error(node, where, f"missing key `{name}`")
                ok = False
        return ok

    def sequence(self, node: yaml.Node, where: str) -> list[yaml.Node] | None:
        if not isinstance(node, yaml.SequenceNode):
            self.error(node, where, "expected a list")
            return None
        return list(node.value)

    def text(self, node: yaml.Node, where: str, pattern: re.Pattern[str] = IDENT) -> str | None:
        if not isinstance(node, yaml.ScalarNode) or not pattern.match(str(node.value)):
            shown = node.value if isinstance(node, yaml.ScalarNode) else "a collection"
            expected = "letters, digits, _" if pattern is CAR_ID else "a letter or _, then letters, digits, _"
            self.error(node, where, f"bad name {shown!r} (expected {expected})")
            return None
        return str(node.value)

    def number(self, node: yaml.Node, where: str) -> Fraction | None:
        """An exact rational from the scalar's source text (``30``, ``42.4264``, ``1/3``, ``1e-6``)."""
        if isinstance(node, yaml.ScalarNode):
            text = node.value.replace("_", "")
            too_big = literal_size_problem(text)
            if too_big is not None:
                self.error(node, where, too_big)
                return None
            try:
                return Fraction(text)
            except (ValueError, ZeroDivisionError):
                pass
        shown = node.value if isinstance(node, yaml.ScalarNode) else "a collection"
        if len(shown) > 60:
            shown = shown[:60] + "..."
        self.error(node, where, f"expected an exact number such as 30, 42.4264 or 1/3, got {shown!r}")
        return None

    def positive(self, node: yaml.Node, where: str, zero_ok: bool = False) -> Fraction | None:
        value = self.number(node, where)
        if value is not None and (value < 0 or (value == 0 and not zero_ok)):
            self.error(node, where, f"must be {'non-negative' if zero_ok else 'positive'}, got {value}")
            return None
        return value


def literal_size_problem(text: str) -> str | None:
    """Why a number literal is too large to read (limits :data:`MAX_DIGITS`, :data:`MAX_EXPONENT`), or None.

    Only the text is looked at: nothing is converted, whatever its size."""
    decimal, ratio = _DECIMAL.match(text), _RATIO.match(text)
    if decimal is not None:
        digits = len(decimal["int"]) + len(decimal["frac"] or "")
        exponent = (decimal["exp"] or "0").lstrip("+-").lstrip("0")
        if len(exponent) > len(str(MAX_EXPONENT)) or int(exponent or 0) > MAX_EXPONENT:
            shown = exponent if len(exponent) <= 12 else f"of {len(exponent)} digits"
            return f"exponent {shown} is too large (expected at most {MAX_EXPONENT} in magnitude)"
    elif ratio is not None:
        digits = max(len(ratio["num"]), len(ratio["den"]))
    else:
        return None
    if digits > MAX_DIGITS:
        return f"a number of {digits} digits is too long (expected at most {MAX_DIGITS} digits)"
    return None


def _identifier(stem: str) -> str:
    """A model name from a file name: ``my-merge`` -> ``my_merge``, ``2x`` -> ``_2x``."""
    name = re.sub(r"[^A-Za-z0-9_]", "_", stem) or "scenario"
    return name if IDENT.match(name) else "_" + name


TOP_KEYS = ("name", "params", "nodes", "sections", "paths", "cars")


def load(path: str | Path) -> Scenario:
    """Read and validate a scenario file."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ScenarioError([Diagnostic(str(path), 0, 0, f"cannot read the file: {exc.strerror}")]) from exc
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line, col = _line_col(data, exc.start)
        raise ScenarioError([Diagnostic(str(path), line, col, f"not UTF-8: byte 0x{data[exc.start]:02x}"
                                        " (expected a UTF-8 text file)")]) from None
    return parse(text, str(path))


def _line_col(text: str | bytes, position: int) -> tuple[int, int]:
    newline = "\n" if isinstance(text, str) else b"\n"
    line_start = text.rfind(newline, 0, position) + 1
    return text.count(newline, 0, position) + 1, position - line_start + 1


def _too_deep(source: str, event: yaml.Event) -> ScenarioError:
    mark = event.start_mark
    return ScenarioError([Diagnostic(source, mark.line + 1, mark.column + 1,
                                     f"nested too deeply (expected at most {MAX_DEPTH} levels)")])


class _Composer(yaml.Loader):
    """PyYAML's composer, refusing a collection nested deeper than :data:`MAX_DEPTH` before composing
    it (PyYAML's composer recurses once per level)."""

    def __init__(self, text: str, source: str) -> None:
        super().__init__(text)
        self.source, self.depth = source, 0

    def compose_node(self, parent: yaml.Node | None, index: object) -> yaml.Node:
        if not self.check_event(yaml.SequenceStartEvent, yaml.MappingStartEvent):
            return super().compose_node(parent, index)
        self.depth += 1
        if self.depth > MAX_DEPTH:
            raise _too_deep(self.source, self.peek_event())
        node = super().compose_node(parent, index)
        self.depth -= 1
        return node


def _scan(text: str, source: str) -> None:
    """Every event of ``text``: its first malformed or too deeply nested part raises."""
    depth = 0
    for event in yaml.parse(text):
        if isinstance(event, (yaml.SequenceStartEvent, yaml.MappingStartEvent)):
            depth += 1
            if depth > MAX_DEPTH:
                raise _too_deep(source, event)
        elif isinstance(event, (yaml.SequenceEndEvent, yaml.MappingEndEvent)):
            depth -= 1


def _compose(text: str, source: str) -> yaml.Node | None:
    """The YAML node tree, in one pass; nesting deeper than :data:`MAX_DEPTH` is refused before it is
    built. The stream's first malformed or too deeply nested part is reported before any error of
    composition (an unknown alias, a second document) that comes earlier: those are reported only
    once :func:`_scan` has read the whole stream."""
    try:
        composer = _Composer(text, source)
        try:
            return composer.get_single_node()
        except yaml.composer.ComposerError:
            _scan(text, source)
            raise
        finally:
            composer.dispose()
    except yaml.reader.ReaderError as exc:  # a character YAML does not allow (NUL, other controls)
        line, col = _line_col(text, exc.position)
        raise ScenarioError([Diagnostic(source, line, col, f"character {exc.character:#04x} is not allowed"
                                        " in YAML (expected printable text)")]) from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line, col = (mark.line + 1, mark.column + 1) if mark is not None else (0, 0)
        problem = getattr(exc, "problem", None) or str(exc)
        raise ScenarioError([Diagnostic(source, line, col, f"malformed YAML: {problem}")]) from None


def parse(text: str, source: str = "<string>") -> Scenario:
    """Parse and validate scenario YAML text; raise :class:`ScenarioError` on any problem."""
    root = _compose(text, source)
    r = _Reader(source)
    if root is None:
        raise ScenarioError([Diagnostic(source, 1, 1, "empty file (expected nodes, sections, paths, cars)")])
    top = r.mapping(root, "scenario")
    if top is None or not r.keys(top, TOP_KEYS, ("nodes", "sections", "paths", "cars"), root, "scenario"):
        raise ScenarioError(r.errors)
    name = _identifier(Path(source).stem)
    if "name" in top:
        name = r.text(top["name"][1], "name") or name
    params = _params(r, top["params"][1]) if "params" in top else Params()
    nodes = _nodes(r, top["nodes"][1])
    sections = _sections(r, top["sections"][1], {n.name for n in nodes})
    if r.errors:
        raise ScenarioError(r.errors)
    paths = _paths(r, top["paths"][1], sections)
    if r.errors:
        raise ScenarioError(r.errors)
    partial = Scenario(name, source, params, nodes, sections, paths, ())
    cars, car_nodes = _cars(r, top["cars"][1], partial)
    if r.errors:
        raise ScenarioError(r.errors)
    scenario = Scenario(name, source, params, nodes, sections, paths, cars)
    _check_spacing(r, scenario, car_nodes)
    if r.errors:
        raise ScenarioError(r.errors)
    return scenario


def _params(r: _Reader, node: yaml.Node) -> Params:
    entries = r.mapping(node, "params")
    if entries is None:
        return Params()
    r.keys(entries, PARAM_NAMES, (), node, "params")
    values: dict[str, object] = {}
    for f in fields(Params):
        if f.name not in entries:
            continue
        value_node = entries[f.name][1]
        where = f"params.{f.name}"
        if f.name == "episode_steps":
            value = r.positive(value_node, where)
            if value is not None and value.denominator != 1:
                r.error(value_node, where, f"expected a whole number of steps, got {value}")
            elif value is not None:
                values[f.name] = int(value)
        else:
            value = r.positive(value_node, where, zero_ok=f.name == "timing_tolerance")
            if value is not None:
                values[f.name] = value
    params = Params(**values)  # type: ignore[arg-type]
    if params.max_speed < params.nominal_speed:
        r.error(node, "params.max_speed", f"must be at least nominal_speed ({params.nominal_speed})")
    return params


def _nodes(r: _Reader, node: yaml.Node) -> tuple[Node, ...]:
    entries = r.mapping(node, "nodes")
    if entries is None:
        return ()
    out = []
    for name, (key, value) in entries.items():
        where = f"nodes.{name}"
        if r.text(key, where) is None:
            continue
        x = y = None
        if not (isinstance(value, yaml.ScalarNode) and value.value in ("", "~", "null")):
            coords = r.mapping(value, where)
            if coords is not None and r.keys(coords, ("x", "y"), ("x", "y"), value, where):
                x = r.number(coords["x"][1], f"{where}.x")
                y = r.number(coords["y"][1], f"{where}.y")
        out.append(Node(name, x, y))
    if not out and not r.errors:
        r.error(node, "nodes", "no nodes (expected at least two)")
    return tuple(out)


def _sections(r: _Reader, node: yaml.Node, nodes: set[str]) -> tuple[Section, ...]:
    items = r.sequence(node, "sections")
    if items is None:
        return ()
    out: list[Section] = []
    seen: dict[str, str] = {}
    for i, item in enumerate(items):
        where = f"sections[{i}]"
        entries = r.mapping(item, where)
        required = ("from", "to", "length")
        if entries is None or not r.keys(entries, ("name", *required), required, item, where):
            continue
        ends = []
        for key in ("from", "to"):
            end_node = entries[key][1]
            end = r.text(end_node, f"{where}.{key}")
            if end is not None and end not in nodes:
                r.error(end_node, f"{where}.{key}", f"unknown node {end!r} (expected one of the nodes)")
                end = None
            ends.append(end)
        if ends[0] is not None and ends[0] == ends[1]:
            r.error(item, where, f"a section must join two different nodes, got {ends[0]!r} twice")
            continue
        length = r.positive(entries["length"][1], f"{where}.length")
        name = r.text(entries["name"][1], f"{where}.name") if "name" in entries else f"{ends[0]}_{ends[1]}"
        if None in ends or length is None or name is None:
            continue
        if name in seen:
            at = entries["name"][1] if "name" in entries else item
            r.error(at, f"{where}.name", f"duplicate section name {name!r} (first used by {seen[name]})")
            continue
        seen[name] = where
        out.append(Section(name, ends[0], ends[1], length))  # type: ignore[arg-type]
    return tuple(out)


def _paths(r: _Reader, node: yaml.Node, sections: tuple[Section, ...]) -> tuple[Route, ...]:
    entries = r.mapping(node, "paths")
    if entries is None:
        return ()
    by_name = {s.name: s for s in sections}
    out = []
    for name, (key, value) in entries.items():
        where = f"paths.{name}"
        if r.text(key, where) is None:
            continue
        steps = _path_steps(r, value, where, sections, by_name)
        if steps is not None:
            out.append(Route(name, steps))
    return tuple(out)


def _path_steps(r, value, where, sections, by_name) -> tuple[Step, ...] | None:
    """A path is a list of nodes, or ``{sections: [...]}`` (directions follow from the nodes)."""
    if isinstance(value, yaml.MappingNode):
        entries = r.mapping(value, where)
        if entries is None or not r.keys(entries, ("sections",), ("sections",), value, where):
            return None
        items = r.sequence(entries["sections"][1], f"{where}.sections")
        if items is None:
            return None
        secs = []
        for i, item in enumerate(items):
            sec_name = r.text(item, f"{where}.sections[{i}]")
            if sec_name is not None and sec_name not in by_name:
                r.error(item, f"{where}.sections[{i}]", f"unknown section {sec_name!r}")
                return None
            secs.append((item, by_name.get(sec_name)))
        if not secs or any(s is None for _, s in secs):
            if not secs:
                r.error(value, where, "empty path (expected at least one section)")
            return None
        return _orient(r, secs, where)
    items = r.sequence(value, where)
    if items is None:
        return None
    names = [r.text(item, f"{where}[{i}]") for i, item in enumerate(items)]
    if None in names:
        return None
    if len(names) < 2:
        r.error(value, where, "a path needs at least two nodes")
        return None
    steps = []
    for i, (a, b) in enumerate(zip(names, names[1:], strict=False)):
        joining = [s for s in sections if {s.start, s.end} == {a, b}]
        if not joining:
            known = {n for s in sections for n in (s.start, s.end)}
            unknown = [n for n in (a, b) if n not in known]
            what = f"unknown node {unknown[0]!r}" if unknown else f"no section joins {a} and {b}"
            r.error(items[i + 1], f"{where}[{i + 1}]", f"path not connected: {what}")
            return None
        if len(joining) > 1:
            r.error(items[i + 1], f"{where}[{i + 1}]",
                    f"ambiguous: sections {', '.join(s.name for s in joining)} all join {a} and {b}"
                    " (write the path as {sections: [...]})")
            return None
        steps.append(Step(joining[0].name, joining[0].start == a))
    return _no_repeat(r, tuple(steps), value, where)


def _orient(r, secs, where) -> tuple[Step, ...] | None:
    """Directions of a section list: each section must share its entry node with the previous exit."""
    if len(secs) == 1:
        return (Step(secs[0][1].name, True),)
    first, second = secs[0][1], secs[1][1]
    exit_node = first.end if first.end in (second.start, second.end) else first.start
    steps = [Step(first.name, exit_node == first.end)]
    for i, (item, sec) in enumerate(secs[1:], start=1):
        if exit_node not in (sec.start, sec.end):
            r.error(item, f"{where}.sections[{i}]",
                    f"path not connected: {sec.name} does not touch node {exit_node} where the path is")
            return None
        forward = sec.start == exit_node
        steps.append(Step(sec.name, forward))
        exit_node = sec.end if forward else sec.start
    if not any(step.forward for step in steps):
        nodes = [secs[0][1].end] + [sec.start for _, sec in secs]
        listed = ", ".join(sec.name for _, sec in secs)
        reverse = ", ".join(sec.name for _, sec in reversed(secs))
        r.error(secs[0][0], f"{where}.sections",
                f"the sections are listed against their direction: [{listed}] drives every one of them"
                f" backward ({' -> '.join(nodes)}); expected them in driving order, e.g. [{reverse}], or"
                f" the path as a node list [{', '.join(nodes)}] if backward is meant")
        return None
    return _no_repeat(r, tuple(steps), secs[0][0], where)


def _no_repeat(r, steps, node, where) -> tuple[Step, ...] | None:
    names = [s.section for s in steps]
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        r.error(node, where, f"the path uses section {repeated[0]} twice (expected a simple path)")
        return None
    return steps


def _cars(r: _Reader, node: yaml.Node, scenario: Scenario) -> tuple[tuple[Car, ...], dict[str, yaml.Node]]:
    items = r.sequence(node, "cars")
    if items is None:
        return (), {}
    paths = {p.name for p in scenario.paths}
    out: list[Car] = []
    nodes: dict[str, yaml.Node] = {}
    for i, item in enumerate(items):
        where = f"cars[{i}]"
        entries = r.mapping(item, where)
        allowed = ("id", "path", "start", "goal", "speed")
        if entries is None or not r.keys(entries, allowed, ("id", "path", "start", "goal"), item, where):
            continue
        car_id = r.text(entries["id"][1], f"{where}.id", CAR_ID)
        path = r.text(entries["path"][1], f"{where}.path")
        if path is not None and path not in paths:
            known = ", ".join(sorted(paths))
            r.error(entries["path"][1], f"{where}.path", f"unknown path {path!r} (expected one of: {known})")
            path = None
        if car_id is not None and car_id in nodes:
            r.error(entries["id"][1], f"{where}.id", f"duplicate car id {car_id!r}")
            car_id = None
        speed = None
        if "speed" in entries:
            speed = r.positive(entries["speed"][1], f"{where}.speed", zero_ok=True)
        if speed is not None and speed > scenario.params.max_speed:
            r.error(entries["speed"][1], f"{where}.speed", f"above max_speed {scenario.params.max_speed}")
        if car_id is None or path is None:
            continue
        start = _position(r, entries["start"][1], f"{where}.start", scenario, path)
        goal = _position(r, entries["goal"][1], f"{where}.goal", scenario, path)
        if start is None or goal is None:
            continue
        if goal <= start:
            r.error(entries["goal"][1], f"{where}.goal",
                    f"goal {goal} is not ahead of the start {start} (expected a position further on {path})")
            continue
        out.append(Car(car_id, path, start, goal, speed))
        nodes[car_id] = entries["start"][1]
    if not out and not r.errors:
        r.error(node, "cars", "no cars (expected at least one)")
    return tuple(out), nodes


def _position(r: _Reader, node: yaml.Node, where: str, scenario: Scenario, path: str) -> Fraction | None:
    """A number (distance from the path's first node) or ``{node: n, offset: d}``."""
    length = scenario.path_length(path)
    if isinstance(node, yaml.MappingNode):
        entries = r.mapping(node, where)
        if entries is None or not r.keys(entries, ("node", "offset"), ("node",), node, where):
            return None
        name = r.text(entries["node"][1], f"{where}.node")
        if name is None:
            return None
        if name not in scenario.path_nodes(path):
            r.error(entries["node"][1], f"{where}.node", f"node {name!r} is not on path {path}")
            return None
        offset = Fraction(0)
        if "offset" in entries:
            offset = r.positive(entries["offset"][1], f"{where}.offset", zero_ok=True)
            if offset is None:
                return None
        value = scenario.node_offset(path, name) + offset
    else:
        value = r.number(node, where)
        if value is None:
            return None
    if not 0 <= value <= length:
        r.error(node, where, f"position {value} is outside path {path} (expected 0 to {length})")
        return None
    return value


def _check_spacing(r: _Reader, scenario: Scenario, car_nodes: dict[str, yaml.Node]) -> None:
    for _, b, message in spacing_conflicts(scenario):
        r.error(car_nodes[b.id], f"cars (id {b.id}).start", message)
