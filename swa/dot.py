"""Graphviz drawing of a model: one cluster per process (``swa dot``).

Locations show their invariant, stopped clocks and ``urgent``; the initial location has a
double border and an incoming arrow from a dot. Edges show guard, handshake, channel
operations and resets, one per line. Clocks local to the drawn process are written without
their ``P.`` prefix.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

from swa.console import write_atomic, write_text_atomic
from swa.model import Atom, Edge, Location, Model, Process

FORMATS = {".svg": "svg", ".png": "png"}


class DotError(Exception):
    """Graphviz is missing or failed to render."""


def _quote(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'


def _clock(name: str, proc: Process) -> str:
    prefix = f"{proc.name}."
    return name[len(prefix):] if name.startswith(prefix) else name


def _atoms(atoms: tuple[Atom, ...], proc: Process) -> str:
    return " && ".join(f"{_clock(a.clock, proc)} {a.op} {a.const}" for a in atoms)


def _location_label(loc: Location, proc: Process) -> str:
    lines = [loc.name + (" (urgent)" if loc.urgent else "")]
    if loc.invariant:
        lines.append(_atoms(loc.invariant, proc))
    if loc.stopped:
        lines.append("stop " + ", ".join(_clock(c, proc) for c in loc.stopped))
    return "\n".join(lines)


def _edge_label(edge: Edge, proc: Process) -> str:
    lines = []
    if edge.guard:
        lines.append(_atoms(edge.guard, proc))
    if edge.sync is not None:
        lines.append(edge.sync.label + ("!" if edge.sync.send else "?"))
    for op in edge.channel_ops:
        lines.append(f"{'push' if op.push else 'pop'} {op.channel}({op.symbol})")
    if edge.resets:
        lines.append(", ".join(f"{_clock(r.clock, proc)} := {r.value}" for r in edge.resets))
    return "\n".join(lines)


def _process(proc: Process) -> list[str]:
    node = {loc.name: _quote(f"{proc.name}.{loc.name}") for loc in proc.locations}
    out = [f"  subgraph {_quote('cluster_' + proc.name)} {{", f"    label={_quote(proc.name)};"]
    for loc in proc.locations:
        attrs = [f"label={_quote(_location_label(loc, proc))}"]
        if loc.initial:
            attrs.append("peripheries=2")
        if loc.urgent:
            attrs.append("style=dashed")
        out.append(f"    {node[loc.name]} [{', '.join(attrs)}];")
    start = _quote(f"{proc.name}.__initial")
    out.append(f"    {start} [shape=point, label=\"\"];")
    out.append(f"    {start} -> {node[proc.initial.name]};")
    for edge in proc.edges:
        label = _quote(_edge_label(edge, proc))
        out.append(f"    {node[edge.source]} -> {node[edge.target]} [label={label}];")
    out.append("  }")
    return out


def to_dot(model: Model) -> str:
    """The Graphviz ``dot`` text of every process of ``model``."""
    lines = [f"digraph {_quote(model.name)} {{", "  rankdir=LR;", "  node [shape=ellipse, fontsize=11];",
             "  edge [fontsize=10];"]
    for proc in model.processes:
        lines += _process(proc)
    lines.append("}")
    return "\n".join(lines) + "\n"


def render(dot_text: str, path: Path) -> None:
    """Write ``dot_text`` to ``path``: as is for ``.dot``, rendered by Graphviz for ``.svg``/``.png``;
    atomically (:func:`swa.console.write_atomic`)."""
    suffix = path.suffix.lower()
    if suffix == ".dot":
        write_text_atomic(path, dot_text)
        return
    if suffix not in FORMATS:
        raise DotError(f"{path}: unknown output format {suffix!r}; use .dot, .svg or .png")
    exe = shutil.which("dot")
    if exe is None:
        raise DotError("Graphviz's 'dot' program was not found on PATH; install Graphviz "
                       "(e.g. apt-get install graphviz) or write a .dot file instead")

    def draw(tmp: Path) -> None:
        done = subprocess.run([exe, f"-T{FORMATS[suffix]}", "-o", str(tmp)], input=dot_text.encode(),
                              capture_output=True, check=False)
        if done.returncode != 0:
            raise DotError(f"dot failed (exit {done.returncode}): {done.stderr.decode(errors='replace').strip()}")

    write_atomic(path, draw)
