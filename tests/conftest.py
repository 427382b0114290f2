"""Fixtures shared by the test files (docs/testing.md, "Fixtures").

Each is built once per pytest session (under pytest-xdist once per worker, in that worker's own
temporary directory) and is read-only: a test that changes what it gets works on a copy.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import pytest

if "PYTEST_XDIST_WORKER" in os.environ:
    # One torch thread per pytest-xdist worker (read when torch is imported, after this file): the
    # workers already fill the cores, and more threads than cores make training tests many times slower.
    os.environ.setdefault("OMP_NUM_THREADS", "1")


@pytest.fixture(scope="session")
def scripted_data(tmp_path_factory: pytest.TempPathFactory) -> Callable[[int], Path]:
    """``scripted_data(n)``: the directory of the scripted dataset of ``n`` instances (seed 0,
    tests/learn_data.py), written the first time a test asks for that ``n``. Read-only."""
    from learn_data import scripted_dataset  # here: a run of the swa tests alone imports no learn

    built: dict[int, Path] = {}

    def dataset(instances: int = 30) -> Path:
        if instances not in built:
            built[instances] = scripted_dataset(tmp_path_factory.mktemp(f"scripted-{instances}") / "data", instances)
        return built[instances]

    return dataset
