"""Golden files (tests/golden/, docs/testing.md): what the search explores on every shipped model, and
whole ``--json`` documents of the three command lines, compared with stored copies.

* ``golden/states/<folder>-<model>.json``: for each optimal algorithm (dfs, astar), the optimum, the
  status and the state counts (``states_explored``, ``states_stored``, and for ``swa check`` the
  dominance relation reported) of ``swa check --optimal --json`` on every ``models/**/*.swa`` and of
  ``traffic plan --json`` on every small ``models/traffic/*.yaml``: a search that explores more (or
  fewer) states than before fails here even when its answers stay right;
* ``golden/json/<command>.json``: a whole document, with only the times masked (:data:`MASK`).

The commands run in this process (tests/in_process.py), ``traffic solve`` in a new one (:data:`FRESH`).
When a change of the counts or of a document is meant, rewrite the files from the current code and
commit them with the change that explains them::

    GOLDEN_UPDATE=1 ./.venv/bin/python -m pytest tests/test_golden.py
"""

from __future__ import annotations

import importlib
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
from in_process import run_command

ROOT = Path(__file__).resolve().parent.parent
GOLDEN = ROOT / "tests" / "golden"
UPDATE = os.environ.get("GOLDEN_UPDATE") == "1"
MASK = "<seconds>"
"""What a time becomes: the value of every key ``seconds`` or ``*_seconds``, the only masked keys."""

LARGE = {"traffic/grid.yaml": "a stress scenario: astar takes 2 s (dfs 0.1 s: tests/test_shared_bound.py)"}
"""Shipped models left out of the state counts, and why."""
SLOW = {"jobshop/ft06.swa", "traffic/paper.yaml"}
"""The models whose two searches take a second or more together."""
ALGORITHMS = ("dfs", "astar")


def shipped() -> list[str]:
    """Every shipped model with a golden file of state counts: ``jobshop/ft3.swa``, ``traffic/paper.yaml``, ..."""
    models = ROOT / "models"
    paths = [*models.rglob("*.swa"), *(models / "traffic").glob("*.yaml")]
    return sorted(p.relative_to(models).as_posix() for p in paths if p.relative_to(models).as_posix() not in LARGE)


def counts_file(model: str) -> Path:
    folder, name = model.split("/")
    return GOLDEN / "states" / f"{folder}-{Path(name).stem}.json"


def masked(document: Any) -> Any:
    """``document`` with every time (a number under a key ``seconds`` or ``*_seconds``) replaced by :data:`MASK`."""
    if isinstance(document, dict):
        return {k: MASK if (k == "seconds" or k.endswith("_seconds")) and isinstance(v, int | float) and v >= 0
                else masked(v) for k, v in document.items()}
    if isinstance(document, list):
        return [masked(v) for v in document]
    return document


def assert_golden(path: Path, document: Any) -> None:
    """``document`` equals the stored copy at ``path`` (with ``GOLDEN_UPDATE=1``: becomes it)."""
    if UPDATE:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(document, indent=2) + "\n")
    assert path.exists(), f"{path.relative_to(ROOT)} is missing: GOLDEN_UPDATE=1 writes it (tests/test_golden.py)"
    assert document == json.loads(path.read_text()), \
        f"differs from {path.relative_to(ROOT)}; if meant, GOLDEN_UPDATE=1 rewrites it (tests/test_golden.py)"


def command_json(module: str, *argv: str, fresh: bool = False) -> dict[str, Any]:
    """The ``--json`` document that ``module.main(argv)`` prints (exit 0, or 1 for a proven negative
    answer): in this process, or with ``fresh`` in a new one (``python -m module``)."""
    if fresh:
        done = subprocess.run([sys.executable, "-m", module, *argv], capture_output=True, text=True, cwd=ROOT,
                              timeout=120)
    else:
        done = run_command(importlib.import_module(module).main, argv, ROOT)
    assert done.returncode in (0, 1), done.stderr
    return json.loads(done.stdout)


def search_counts(model: str, algorithm: str) -> dict[str, Any]:
    """The optimum, the status and the state counts of one optimal search of a shipped model."""
    path = f"models/{model}"
    if model.endswith(".swa"):
        doc = command_json("swa.cli", "check", path, "--optimal", "--algorithm", algorithm, "--json")
        stats = doc["stats"]
        return {"status": doc["status"], "time": doc["time"], "optimal": doc["optimal"],
                "states_explored": stats["states_explored"], "states_stored": stats["states_stored"],
                "dominance": stats["dominance"]}
    doc = command_json("traffic.cli", "plan", path, "--algorithm", algorithm, "--json", "--no-progress")
    stats = doc["stats"]
    return {"status": doc["status"], "time": doc["optimal_time"], "optimal": doc["proven_optimal"],
            "states_explored": stats["states_explored"], "states_stored": stats["states_stored"]}


@pytest.mark.parametrize("model", [pytest.param(m, marks=pytest.mark.slow) if m in SLOW else m for m in shipped()])
def test_state_counts_of_the_optimal_searches(model):
    counts = {algorithm: search_counts(model, algorithm) for algorithm in ALGORITHMS}
    assert counts["dfs"]["time"] == counts["astar"]["time"]  # both prove the same optimum
    assert_golden(counts_file(model), counts)


def test_every_golden_count_file_is_a_shipped_model():
    assert sorted((GOLDEN / "states").glob("*.json")) == sorted(counts_file(m) for m in shipped())


FRESH = {"traffic-solve-crossing"}
"""The documents made in a new process: which model z3 returns depends on what the process solved
before (learn/data/dataset.py, "local workers"), so a solve in a test worker may give other speeds."""
DOCUMENTS = {
    "swa-check-ft3": ("swa.cli", "check", "models/jobshop/ft3.swa", "--optimal", "--json"),
    "swa-check-order": ("swa.cli", "check", "models/fifo/order.swa", "--optimal", "--json"),
    "swa-check-mutex": ("swa.cli", "check", "models/protocol/mutex.swa", "--json"),
    "traffic-plan-paper": ("traffic.cli", "plan", "models/traffic/paper.yaml", "--json", "--no-progress"),
    "traffic-solve-crossing": ("traffic.cli", "solve", "models/traffic/crossing.yaml", "--json", "--no-progress"),
    "learn-env": ("learn.cli", "env", "--json"),
}
"""golden/json/<name>.json: the module whose ``main`` runs, and its arguments."""


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.slow) if n == "traffic-plan-paper" else n
                                  for n in DOCUMENTS])
def test_json_documents(name):
    module, *argv = DOCUMENTS[name]
    assert_golden(GOLDEN / "json" / f"{name}.json", masked(command_json(module, *argv, fresh=name in FRESH)))


def test_every_golden_document_is_checked():
    assert sorted(p.stem for p in (GOLDEN / "json").glob("*.json")) == sorted(DOCUMENTS)


def test_only_times_are_masked():
    doc = {"time": "11", "seconds": 0.25, "stats": {"z3_seconds": 1, "steps": [{"seconds": 2.0, "horizon": 21}]},
           "states_explored": 5}
    assert masked(doc) == {"time": "11", "seconds": MASK,
                           "stats": {"z3_seconds": MASK, "steps": [{"seconds": MASK, "horizon": 21}]},
                           "states_explored": 5}
    assert masked({"seconds": None, "plan_seconds": "soon"}) == {"seconds": None, "plan_seconds": "soon"}
