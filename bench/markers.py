"""Benchmark scripts write their tables into Markdown files between two marker comments."""

from __future__ import annotations

from pathlib import Path

from swa.console import write_text_atomic


def update_block(path: Path, start: str, end: str, text: str) -> None:
    """Replace what lies between ``start`` and ``end`` in ``path`` by ``text`` (append the marked
    block when the markers are missing); the file is written atomically."""
    old = path.read_text(encoding="utf-8") if path.exists() else ""
    block = f"{start}\n{text}{end}"
    if start in old and end in old:
        new = old[: old.index(start)] + block + old[old.index(end) + len(end):]
    else:
        new = old.rstrip("\n") + ("\n\n" if old else "") + block + "\n"
    write_text_atomic(path, new)
