"""The packages import one way (learn -> traffic -> swa) and no modules import each other in a cycle,
lazy imports inside functions included (issue 25, point 3)."""

from __future__ import annotations

import pytest
from import_graph import cycles, graph

ORDER = ("swa", "traffic", "learn")
"""A package may import only the packages before it."""


def test_packages_import_one_way():
    bad = []
    for name, targets in graph().items():
        allowed = ORDER[: ORDER.index(name.split(".")[0]) + 1]
        bad += [f"{name} imports {t}" for t in sorted(targets) if t.split(".")[0] not in allowed]
    assert bad == []


def test_no_import_cycle():
    assert cycles(graph()) == []


@pytest.mark.parametrize(("edges", "expected"), [
    ({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}, [["a", "b", "c"]]),
    ({"a": {"b"}, "b": {"a"}, "c": {"d"}, "d": {"c"}}, [["a", "b"], ["c", "d"]]),
    ({"a": {"b"}, "b": {"c"}, "c": set()}, []),
])
def test_cycles_are_found(edges, expected):
    assert cycles(edges) == expected
