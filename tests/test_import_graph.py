"""The packages import one way (learn -> traffic -> swa), no modules import each other in a cycle,
lazy imports inside functions included (issue 25, point 3), and only command lines use argparse."""

from __future__ import annotations

import pytest
from import_graph import cycles, graph, imported, modules

ORDER = ("swa", "traffic", "learn")
"""A package may import only the packages before it."""


def test_packages_import_one_way():
    bad = []
    for name, targets in graph().items():
        allowed = ORDER[: ORDER.index(name.split(".")[0]) + 1]
        bad += [f"{name} imports {t}" for t in sorted(targets) if t.split(".")[0] not in allowed]
    assert bad == []


def test_argparse_only_in_the_command_lines():
    """Only command-line modules (a ``cli`` module or package, or ``swa.cli_arguments``, the shared
    argument types) use argparse; libraries take values (issue 25, point 1)."""
    holders = [name for name, path in modules().items()
               if any(m == "argparse" for _, m in imported(name, path.read_text(encoding="utf-8"), project_only=False))
               and not any(part == "cli" or part.startswith("cli_") for part in name.split("."))]
    assert holders == []


def test_no_import_cycle():
    assert cycles(graph()) == []


@pytest.mark.parametrize(("edges", "expected"), [
    ({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}, [["a", "b", "c"]]),
    ({"a": {"b"}, "b": {"a"}, "c": {"d"}, "d": {"c"}}, [["a", "b"], ["c", "d"]]),
    ({"a": {"b"}, "b": {"c"}, "c": set()}, []),
])
def test_cycles_are_found(edges, expected):
    assert cycles(edges) == expected
