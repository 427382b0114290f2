"""learn/'s three concerns stand apart and their imports run one way (issue 13).

``learn.mdp`` (the MDP of appendix D) imports neither ``learn.data`` nor ``learn.algo``;
``learn.data`` (solver episodes and their files) imports ``learn.mdp``; ``learn.algo`` (TD3/TD3BC,
training, policies) imports ``learn.mdp`` and, of ``learn.data``, only the file format. The modules
above the three (:data:`TOP`: the work that ties them together) import any of them; the command line
``learn.cli`` (one module per command, issue 25) imports any module, no module outside it imports it
(only command lines use argparse: tests/test_import_graph.py). Every import is read with ``ast``,
lazy ones inside functions too.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import gymnasium
import pytest
from import_graph import ROOT, imported, is_package
from import_graph import modules as project_modules

import learn

ALLOWED = {
    "learn.mdp": ("learn.mdp",),
    "learn.data": ("learn.mdp", "learn.data"),
    "learn.algo": ("learn.mdp", "learn.data.dataset_format", "learn.algo"),
}
"""What each subpackage may import from learn (besides the package ``learn`` itself, which only
registers the env)."""

TOP = {"learn", "learn.dagger", "learn.distil", "learn.experiment", "learn.play", "learn.solver_baseline"}
"""The modules above the three subpackages, below the command line."""

CLI = "learn.cli"
"""The command line: a package of one module per command (``learn.cli.COMMANDS``) and their helpers."""


def within(module: str, prefix: str) -> bool:
    return module == prefix or module.startswith(prefix + ".")


def violations(name: str, source: str) -> list[str]:
    """The imports of module ``name`` (source text ``source``) that break the direction."""
    layer = next((p for p in ALLOWED if within(name, p)), None)
    bad = []
    for line, target in imported(name, source):
        if not within(target, "learn"):
            continue
        if within(target, CLI) and not within(name, CLI):
            bad.append(f"{name}:{line} imports {target} (nothing imports the command line)")
        elif layer is not None and target != "learn" and not any(within(target, p) for p in ALLOWED[layer]):
            bad.append(f"{name}:{line} imports {target} ({layer} may import {', '.join(ALLOWED[layer])})")
        elif name == "learn" and target != "learn":
            bad.append(f"{name}:{line} imports {target} (the package itself only registers the env)")
    return bad


def modules() -> dict[str, Path]:
    return project_modules(("learn",))


def test_every_module_has_a_place():
    names = modules()
    assert len(names) > 20
    unplaced = [n for n in names if n not in TOP and not within(n, CLI) and not any(within(n, p) for p in ALLOWED)]
    assert unplaced == []
    packages = {n for n in names if is_package(n)}
    assert packages == {"learn", CLI, *ALLOWED}
    for layer in ALLOWED:  # each subpackage holds real modules, not an empty shell
        assert sum(within(n, layer) and n != layer for n in names) >= 4, layer


def test_imports_run_one_way():
    bad = [v for name, path in modules().items() for v in violations(name, path.read_text())]
    assert bad == []


def test_one_command_line_module_per_command():
    from learn.cli import COMMANDS, command_module

    for command in COMMANDS:
        module = command_module(command)
        assert within(module.__name__, CLI) and callable(module.add_arguments) and callable(module.run), command
    assert len({module for module, _ in COMMANDS.values()}) == len(COMMANDS)


@pytest.mark.parametrize(("name", "source"), [
    ("learn.mdp.env", "from learn.algo.td3 import TD3"),
    ("learn.mdp.env", "import learn.data.dataset_format"),
    ("learn.mdp.render", "from ..data import solver"),
    ("learn.data.dataset", "def f():\n    from learn.algo.policy import load_run_policy\n"),
    ("learn.algo.evaluate", "def f():\n    from learn.data.workers import run_local\n"),
    ("learn.algo.train", "from learn.data import solver"),
    ("learn.play", "from learn import cli"),
    ("learn.experiment", "from learn.cli import main"),
    ("learn.dagger", "def f():\n    from learn.cli.train import read_config_file\n"),
    ("learn.algo.train", "from learn.cli import train"),
    ("learn", "from learn.mdp.env import LayeredTrafficEnv"),
])
def test_a_wrong_direction_is_caught(name, source):
    assert len(violations(name, source)) == 1


@pytest.mark.parametrize(("name", "source"), [
    ("learn.mdp.env", "from . import dynamics\nfrom learn.mdp.layout import Layout\nimport traffic.scenario"),
    ("learn.data.scripted", "import learn\nfrom learn.data.dataset_format import FIELDS\nfrom learn.mdp import env"),
    ("learn.algo.buffer", "from learn.data.dataset_format import FIELDS\nfrom learn.mdp.layout import Layout"),
    ("learn.solver_baseline", "from learn.data.workers import run_local\nfrom learn.algo.evaluate import TEST_SEED"),
    ("learn.cli.evaluate", "from learn.solver_baseline import solver_report\nfrom learn.algo import policy_loader"),
    ("learn.cli.dagger", "from learn import dagger\nfrom learn.cli.train import read_config_file"),
])
def test_the_right_direction_passes(name, source):
    assert violations(name, source) == []


def test_wheel_packages_and_env_entry_point_follow_the_layout():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())
    listed = set(config["tool"]["setuptools"]["packages"])
    assert {n for n in modules() if is_package(n)} <= listed
    entry = gymnasium.spec("LayeredTraffic-v0").entry_point
    assert learn.__name__ == "learn" and within(entry.partition(":")[0], "learn.mdp")
    assert gymnasium.make("LayeredTraffic-v0").unwrapped.__class__.__module__ == entry.partition(":")[0]
