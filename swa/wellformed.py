"""Is a model well formed? Static checks: names, initial locations, invariants, handshakes, the ISWA condition.

:func:`check_model` works on any :class:`~swa.model.Model` (parsed or built in Python) and
returns every problem found, errors and warnings, each with file, line and column. Names the
model keeps as plain strings (clock, event and symbol declarations, stopped clocks, edge
endpoints) get their positions from a :class:`SourceMap` filled by the parser.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from fractions import Fraction

from swa.errors import Diagnostic, Severity
from swa.model import NOWHERE, Atom, Edge, GoalAtom, Location, LocationSet, Model, Pos, Process

Key = tuple[object, ...]


@dataclass(frozen=True)
class SourceMap:
    """Positions of names stored as strings, per key, in the order of the model's tuples.

    Keys: ``("clock",)`` global clocks, ``("clock", k)`` local clocks of the k-th process,
    ``("event",)``, ``("symbol", channel_index)``, ``("stop", k, location_index)`` and
    ``("edge", k, edge_index)`` (source then target).
    """

    positions: dict[Key, list[Pos]] = field(default_factory=dict)

    def extend(self, key: Key, positions: Iterable[Pos]) -> None:
        self.positions.setdefault(key, []).extend(positions)

    def at(self, key: Key, index: int = 0) -> Pos:
        found = self.positions.get(key, [])
        return found[index] if index < len(found) else NOWHERE


class _Report:
    """Collects diagnostics for one file."""

    def __init__(self, filename: str) -> None:
        self.filename = filename
        self.items: list[Diagnostic] = []

    def add(self, pos: Pos, message: str, severity: Severity = "error") -> None:
        self.items.append(Diagnostic(self.filename, pos.line, pos.column, message, severity))

    def warn(self, pos: Pos, message: str) -> None:
        self.add(pos, message, "warning")


def _line(pos: Pos, what: str = "first declared at") -> str:
    return f" ({what} {pos.line}:{pos.column})" if pos.line else ""


def _duplicates(
    report: _Report, names: Iterable[str], positions: list[Pos], what: str, scope: str = ""
) -> None:
    first: dict[str, Pos] = {}
    for name, pos in zip(names, positions, strict=True):
        if name in first:
            report.add(pos, f"duplicate {what} '{name}'{scope}{_line(first[name])}")
        else:
            first[name] = pos


def _show(clock: str, proc: Process | None) -> str:
    """A clock as written inside ``proc``: its own clocks without the prefix."""
    if proc is not None and clock in proc.clocks:
        return clock.removeprefix(proc.name + ".")
    return clock


class _Checker:
    def __init__(self, model: Model, filename: str, source: SourceMap) -> None:
        self.model = model
        self.source = source
        self.report = _Report(filename)
        self.globals = set(model.clocks)
        self.all_clocks = set(model.all_clocks)
        self.processes = {p.name: p for p in reversed(model.processes)}  # the first declaration wins
        self.channels = {c.name: c for c in reversed(model.channels)}
        self.events = set(model.events)

    def run(self) -> list[Diagnostic]:
        model = self.model
        if not model.processes:
            self.report.add(model.pos, "the model declares no process (expected 'process NAME { ... }')")
        self.declarations()
        for number, proc in enumerate(model.processes):
            self.process(number, proc)
        self.handshakes()
        self.report.items.extend(check_goal(model.goal, model, self.report.filename))
        for bound in model.remaining:
            self.constant(bound.offset, bound.pos)
            for term in bound.terms:
                self.constant(term.const, term.pos)
                if term.clock is not None:
                    self.clock_at_top(term.clock, term.pos)
            for cond in bound.when:
                self.location_set(cond)
            seen: set[tuple[str, str]] = set()
            for entry in bound.sum:
                self.location_set(LocationSet(entry.process, (entry.location,), entry.pos), "a 'sum' bound")
                self.constant(entry.term.const, entry.term.pos)
                if entry.term.clock is not None:
                    self.clock_at_top(entry.term.clock, entry.term.pos)
                if (entry.process, entry.location) in seen:
                    self.report.add(entry.pos, f"'{entry.process}.{entry.location}' is given twice in one 'sum' "
                                               "(at most one term per location)")
                seen.add((entry.process, entry.location))
        return self.report.items

    # declarations
    def declarations(self) -> None:
        model, report = self.model, self.report
        _duplicates(report, model.clocks, self.positions(("clock",), len(model.clocks)), "clock")
        _duplicates(report, model.events, self.positions(("event",), len(model.events)), "event")
        _duplicates(report, (c.name for c in model.channels), [c.pos for c in model.channels], "channel")
        _duplicates(report, (p.name for p in model.processes), [p.pos for p in model.processes], "process")
        for index, channel in enumerate(model.channels):
            symbols = self.positions(("symbol", index), len(channel.symbols))
            _duplicates(report, channel.symbols, symbols, "symbol", f" in channel '{channel.name}'")
            if channel.capacity < 1:
                report.add(
                    channel.pos,
                    f"channel '{channel.name}' has capacity {channel.capacity}; "
                    "a FIFO channel needs capacity >= 1",
                )
            if not channel.symbols:
                report.add(channel.pos, f"channel '{channel.name}' has no symbols")
        for number, proc in enumerate(model.processes):
            positions = self.positions(("clock", number), len(proc.clocks))
            short_names = [_show(c, proc) for c in proc.clocks]
            _duplicates(report, short_names, positions, "local clock", f" in process {proc.name}")
            for clock, pos in zip(proc.clocks, positions, strict=True):
                short = clock.removeprefix(proc.name + ".")
                if short == clock:
                    report.add(pos, f"local clock '{clock}' of process {proc.name} must be named "
                                    f"'{proc.name}.<name>'")
                elif short in self.globals:
                    report.warn(pos, f"local clock '{short}' of process {proc.name} hides the global "
                                     f"clock '{short}' inside {proc.name}")

    def positions(self, key: Key, count: int) -> list[Pos]:
        return [self.source.at(key, i) for i in range(count)]

    # clocks and constants
    def constant(self, value: Fraction, pos: Pos) -> None:
        if value < 0:
            self.report.add(pos, f"negative constant {value}: clock constraints use constants >= 0")

    def clock_in(self, clock: str, proc: Process, pos: Pos) -> None:
        """``clock`` used in a guard, invariant, reset or stop set of ``proc``."""
        if clock in self.globals or clock in proc.clocks:
            return
        owner, dot, short = clock.partition(".")
        if not dot:
            self.report.add(pos, f"undeclared clock '{clock}' (declare it with 'clock {clock};' at top "
                                 f"level or inside process {proc.name})")
        elif owner not in self.processes:
            self.report.add(pos, f"unknown process '{owner}' in clock reference '{clock}'")
        elif clock in self.all_clocks:
            self.report.add(pos, f"clock '{clock}' is local to process {owner}: process {proc.name} may "
                                 "only use its own clocks and global ones")
        else:
            self.report.add(pos, f"process {owner} declares no clock '{short}'")

    def location_set(self, cond: LocationSet, where: str = "the condition of a 'remaining' bound") -> None:
        """``P in {l, ...}`` in a declared bound (``where``): P and its locations exist."""
        proc = next((p for p in self.model.processes if p.name == cond.process), None)
        if proc is None:
            self.report.add(cond.pos, f"unknown process '{cond.process}' in {where}")
            return
        names = {loc.name for loc in proc.locations}
        for loc in cond.locations:
            if loc not in names:
                self.report.add(cond.pos, f"process {proc.name} has no location '{loc}' (in {where})")

    def clock_at_top(self, clock: str, pos: Pos) -> None:
        """``clock`` used outside processes: a global name or a qualified ``P.x``."""
        if clock in self.all_clocks:
            return
        owner, dot, short = clock.partition(".")
        if not dot:
            owners = [p.name for p in self.model.processes if f"{p.name}.{clock}" in p.clocks]
            hint = f"; write {owners[0]}.{clock} for the local clock of process {owners[0]}" if owners else ""
            self.report.add(pos, f"undeclared global clock '{clock}'{hint}")
        elif owner not in self.processes:
            self.report.add(pos, f"unknown process '{owner}' in clock reference '{clock}'")
        else:
            self.report.add(pos, f"process {owner} declares no clock '{short}'")

    def atoms(self, atoms: Iterable[Atom], proc: Process) -> None:
        for atom in atoms:
            self.clock_in(atom.clock, proc, atom.pos)
            self.constant(atom.const, atom.pos)

    # processes
    def process(self, number: int, proc: Process) -> None:
        report = self.report
        _duplicates(report, (loc.name for loc in proc.locations), [loc.pos for loc in proc.locations],
                    "location", f" in process {proc.name}")
        initials = [loc for loc in proc.locations if loc.initial]
        if not initials:
            report.add(proc.pos, f"process {proc.name} has no initial location "
                                 "(mark exactly one with 'location NAME initial')")
        for extra in initials[1:]:
            report.add(extra.pos, f"process {proc.name} has several initial locations: "
                                  f"'{initials[0].name}'{_line(initials[0].pos, 'at')} and '{extra.name}'; "
                                  "exactly one is allowed")
        for index, loc in enumerate(proc.locations):
            self.location(number, proc, index, loc)
        names = {loc.name: loc for loc in reversed(proc.locations)}
        for index, edge in enumerate(proc.edges):
            self.edge(number, proc, index, edge, names)

    def location(self, number: int, proc: Process, index: int, loc: Location) -> None:
        self.atoms(loc.invariant, proc)
        for atom in loc.invariant:
            if atom.op != "<=":
                self.report.add(
                    atom.pos,
                    f"invariant '{_show(atom.clock, proc)} {atom.op} {atom.const}' is not an upper bound: "
                    "invariants may only use '<=' (put lower bounds and equalities in the guards "
                    "of outgoing edges)",
                )
        for i, clock in enumerate(loc.stopped):
            pos = self.source.at(("stop", number, index), i)
            self.clock_in(clock, proc, pos if pos.line else loc.pos)

    def edge(self, number: int, proc: Process, index: int, edge: Edge, names: dict[str, Location]) -> None:
        report = self.report
        ends = []
        for i, end in enumerate((edge.source, edge.target)):
            if end in names:
                ends.append(names[end])
            else:
                pos = self.source.at(("edge", number, index), i)
                report.add(pos if pos.line else edge.pos, f"process {proc.name} has no location '{end}'")
        self.atoms(edge.guard, proc)
        seen: set[str] = set()
        for reset in edge.resets:
            self.clock_in(reset.clock, proc, reset.pos)
            self.constant(reset.value, reset.pos)
            if reset.clock in seen:
                report.add(reset.pos, f"clock '{_show(reset.clock, proc)}' is reset twice on one edge")
            seen.add(reset.clock)
        if edge.sync is not None and edge.sync.label not in self.events:
            report.add(edge.sync.pos, f"undeclared event '{edge.sync.label}' "
                                      f"(declare it with 'event {edge.sync.label};')")
        for op in edge.channel_ops:
            channel = self.channels.get(op.channel)
            if channel is None:
                report.add(op.pos, f"undeclared channel '{op.channel}'")
            elif op.symbol not in channel.symbols:
                report.add(op.pos, f"channel '{op.channel}' has no symbol '{op.symbol}' "
                                   f"(its symbols: {', '.join(channel.symbols)})")
        if len(ends) == 2:
            self.iswa(proc, edge, *ends)

    def iswa(self, proc: Process, edge: Edge, source: Location, target: Location) -> None:
        """Initialized stopwatch automata: a clock that starts or stops must be reset (or pinned)."""
        reset = {r.clock for r in edge.resets}
        pinned = {a.clock for a in edge.guard if a.op == "=="}
        for clock in dict.fromkeys(source.stopped + target.stopped):
            if (clock in source.stopped) == (clock in target.stopped) or clock in reset | pinned:
                continue
            name = _show(clock, proc)
            change = (f"is stopped in {source.name} but runs in {target.name}" if clock in source.stopped
                      else f"runs in {source.name} but is stopped in {target.name}")
            self.report.add(
                edge.pos,
                f"ISWA condition violated on edge {source.name} -> {target.name} of process {proc.name}: "
                f"clock '{name}' {change}, so this edge "
                f"must reset it ('reset {name} := <constant>;') or pin it with an equality guard "
                f"('guard {name} == <constant>;'). A clock may only start or stop when its value is known: "
                "otherwise the model is not an initialized stopwatch automaton and reachability "
                "is undecidable in general",
            )

    # handshakes
    def handshakes(self) -> None:
        senders: dict[str, list[tuple[str, Pos]]] = {}
        receivers: dict[str, list[tuple[str, Pos]]] = {}
        for proc in self.model.processes:
            for edge in proc.edges:
                if edge.sync is not None:
                    side = senders if edge.sync.send else receivers
                    side.setdefault(edge.sync.label, []).append((proc.name, edge.sync.pos))
        seen: set[str] = set()
        for index, event in enumerate(self.model.events):
            if event in seen:
                continue
            seen.add(event)
            send, receive = senders.get(event, []), receivers.get(event, [])
            where = {p for p, _ in send + receive}
            if not send and not receive:
                message, pos = "is declared but never used", self.source.at(("event",), index)
            elif not receive:
                message = f"is sent ({event}!) but no process receives it ({event}?): these edges never fire"
                pos = send[0][1]
            elif not send:
                message = f"is received ({event}?) but no process sends it ({event}!): these edges never fire"
                pos = receive[0][1]
            elif len(where) == 1:
                message = f"is used only within process {send[0][0]}: a handshake needs two processes"
                pos = send[0][1]
            else:
                continue
            self.report.warn(pos, f"event '{event}' {message}")


def check_model(model: Model, filename: str = "<model>", source: SourceMap | None = None) -> list[Diagnostic]:
    """Every error and warning of ``model`` (positions from ``source`` where the model has none)."""
    return _Checker(model, filename, source or SourceMap()).run()


def check_goal(goal: Iterable[GoalAtom], model: Model, filename: str = "<goal>") -> list[Diagnostic]:
    """Check that the goal's processes and locations exist and can hold together."""
    report = _Report(filename)
    processes = {p.name: p for p in reversed(model.processes)}
    wanted: dict[str, GoalAtom] = {}
    for atom in goal:
        proc = processes.get(atom.process)
        if proc is None:
            known = ", ".join(dict.fromkeys(p.name for p in model.processes)) or "none"
            report.add(atom.pos, f"unknown process '{atom.process}' in the goal (processes: {known})")
        elif atom.location not in {loc.name for loc in proc.locations}:
            report.add(atom.pos, f"process {atom.process} has no location '{atom.location}'")
        elif atom.process in wanted and wanted[atom.process].location != atom.location:
            first = wanted[atom.process].location
            report.warn(atom.pos, f"the goal asks process {atom.process} to be in both '{first}' and "
                                  f"'{atom.location}': it can never hold")
        else:
            wanted[atom.process] = atom
    return report.items
