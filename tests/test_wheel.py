"""Build the wheel, install it into a fresh venv and run its `swa check` on a copied model.

This proves an installed (non-editable) package finds its grammar. The build runs on a copy
of the sources so the repository is not touched. Offline, the fresh venv gets its one runtime
dependency (lark) through a ``.pth`` line naming the development environment's folder holding
lark; the test checks that ``swa`` itself is imported from the fresh venv, not the repository.

The six extensions are compiled by the same build backend from the same sources, but through a
compiler wrapper that appends ``-O0 -g0`` (the last ``-O`` wins over the packaging's ``-O2``): this
test checks what the wheel holds and that it runs, not its speed, and optimising the Cython modules
cost 60 of its 72 seconds (``-O0``: about 8).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import lark
import pytest

ROOT = Path(__file__).resolve().parent.parent
SOURCES = ["pyproject.toml", "README.md", "swa", "grammars", "traffic", "learn"]


def run(*cmd: str | Path, cwd: Path, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    done = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, cwd=cwd, env=env,
                          timeout=300)
    assert done.returncode in (0, 1), f"{cmd}\n{done.stdout}\n{done.stderr}"
    return done


@pytest.mark.slow
def test_installed_wheel_checks_a_model(tmp_path):
    src = tmp_path / "src"
    src.mkdir()
    for name in SOURCES:
        if (ROOT / name).is_dir():
            shutil.copytree(ROOT / name, src / name, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        else:
            shutil.copy2(ROOT / name, src / name)
    compiler = tmp_path / "cc-O0"
    compiler.write_text(f'#!/bin/sh\nexec {sysconfig.get_config_var("CC")} "$@" -O0 -g0\n')
    compiler.chmod(0o755)
    run(sys.executable, "-m", "build", "--wheel", "--no-isolation", "--outdir", tmp_path / "dist", src,
        cwd=tmp_path, env={**os.environ, "CC": str(compiler)})
    (wheel,) = (tmp_path / "dist").glob("*.whl")
    with zipfile.ZipFile(wheel) as archive:  # every module, subpackages included (pyproject lists them)
        shipped = set(archive.namelist())
    sources = {p.relative_to(ROOT).as_posix() for package in ("swa", "traffic", "learn")
               for p in (ROOT / package).rglob("*.py")}
    assert sources - shipped == set()
    compiled = {name.split(".")[0] for name in shipped if name.endswith(".so")}
    assert compiled == {p.relative_to(ROOT).with_suffix("").as_posix() for package in ("swa", "traffic", "learn")
                        for p in (ROOT / package).rglob("*.pyx")}  # every extension, built
    assert {"swa/grammars/swa.lark", "swa/grammars/swa_lalr.json"} <= shipped  # the grammar and its tables

    venv = tmp_path / "venv"
    run(sys.executable, "-m", "venv", "--without-pip", venv, cwd=tmp_path)
    python = venv / "bin" / "python"
    run(sys.executable, "-m", "pip", "--python", python, "install", "-q", "--no-deps", "--no-index", wheel,
        cwd=tmp_path)
    purelib = Path(run(python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])",
                       cwd=tmp_path).stdout.strip())
    (purelib / "_dev_dependencies.pth").write_text(str(Path(lark.__file__).resolve().parent.parent) + "\n")
    assert Path(sysconfig.get_paths()["purelib"]) != purelib

    work = tmp_path / "work"
    work.mkdir()
    shutil.copy2(ROOT / "models/jobshop/ft3.swa", work / "ft3.swa")
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    where = run(python, "-c", "import swa.grammars; print(swa.__file__); print(swa.grammars.__file__)",
                cwd=work, env=env).stdout.split()
    assert all(Path(p).resolve().is_relative_to(venv.resolve()) for p in where), where

    done = run(venv / "bin" / "swa", "check", "ft3.swa", "--optimal", "--json", cwd=work, env=env)
    assert done.returncode == 0, done.stderr
    doc = json.loads(done.stdout)
    assert (doc["status"], doc["time"], doc["optimal"]) == ("reached", "11", True)
    unreachable = run(venv / "bin" / "swa", "check", ROOT / "models/protocol/mutex.swa", cwd=work, env=env)
    assert unreachable.returncode == 1 and "UNREACHABLE" in unreachable.stdout
    # the learn command line is a package (learn.cli) whose command modules load on demand
    done = run(venv / "bin" / "learn", "--scenario", ROOT / "models/traffic/paper.yaml", "env", "--json", cwd=work,
               env=env)
    assert done.returncode == 0 and json.loads(done.stdout)["observation"]["size"] == 720, done.stderr
