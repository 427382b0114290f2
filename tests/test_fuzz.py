"""Issue 12: seeded fuzzing of the shipped models and scenarios (models/). Each mutant goes through
the command line in-process: a malformed one must exit 2 with located diagnostics, a well-formed
one must get an answer (0, 1 or 3); never a traceback, and never 1 for malformed input."""

from __future__ import annotations

import random
import re
from pathlib import Path

import pytest

import swa
from swa.cli import main as swa_main
from traffic.cli import main as traffic_main
from traffic.scenario import ScenarioError
from traffic.scenario_yaml import load

SEED = 12
YAML_MUTANTS = 30
"""Per shipped scenario."""
SWA_MUTANTS = 20
"""Per shipped .swa model."""
TOKENS = [b"\x00", b"\xff", b"\x07", b"[", b"]", b"{", b"}", b":", b"- ", b" ", b"\n", b"\t", b"'", b'"',
          b"&a ", b"*a", b"!!python/object:os.system ", b"1e999999", b"9" * 60, b"-1", b"0", b"nan", b"1/0",
          b"~", b"#", b";", b"x", b"<=", b"==", b"&&", b"|", b",", b"[" * 200, b"e", b".", b"_"]
NUMBERS = [b"0", b"-3", b"1e-400", b"1e100000", b"1e1000000000", b"1/0", b"99999999999999999999999", b"0.0000001",
           b"abc", b"1e20", b"3/7", b"-0"]
DIAGNOSTIC = re.compile(r"^\S+?(:\d+:\d+)?: (error|warning): ")


def mutate(data: bytes, rng: random.Random) -> bytes:
    """One to three random edits: a deleted span, an inserted token, a line duplicated, deleted or
    swapped, a number replaced by an extreme one."""
    for _ in range(rng.randint(1, 3)):
        lines = data.split(b"\n")
        op = rng.randrange(6)
        if op == 0 and data:
            at = rng.randrange(len(data))
            data = data[:at] + data[at + rng.randint(1, 5):]
        elif op == 1:
            at = rng.randrange(len(data) + 1)
            data = data[:at] + rng.choice(TOKENS) + data[at:]
        elif op == 2:
            k = rng.randrange(len(lines))
            data = b"\n".join(lines[:k + 1] + lines[k:])
        elif op == 3:
            k = rng.randrange(len(lines))
            data = b"\n".join(lines[:k] + lines[k + 1:])
        elif op == 4:
            i, j = rng.randrange(len(lines)), rng.randrange(len(lines))
            lines[i], lines[j] = lines[j], lines[i]
            data = b"\n".join(lines)
        else:
            numbers = list(re.finditer(rb"\d+(\.\d+)?", data))
            if numbers:
                m = rng.choice(numbers)
                data = data[:m.start()] + rng.choice(NUMBERS) + data[m.end():]
    return data


def mutants(pattern: str, per_file: int) -> list[tuple[str, int, bytes]]:
    rng = random.Random(SEED)
    return [(path.name, k, mutate(path.read_bytes(), rng)) for path in sorted(Path("models").glob(pattern))
            for k in range(per_file)]


def _check_output(rc: int, err: str, malformed: bool, what: str) -> None:
    assert "Traceback" not in err, what
    if malformed:
        assert rc == 2, f"{what}: malformed input exited {rc}\n{err}"
        lines = err.strip().splitlines()
        assert lines and all(DIAGNOSTIC.match(line) or line.startswith("  ") for line in lines), f"{what}\n{err}"
    else:
        assert rc in (0, 1, 3), f"{what}: well-formed input exited {rc}\n{err}"


def test_mutants_are_many_and_distinct():
    found = mutants("traffic/*.yaml", YAML_MUTANTS) + mutants("*/*.swa", SWA_MUTANTS)
    files = len(list(Path("models").glob("traffic/*.yaml"))), len(list(Path("models").glob("*/*.swa")))
    assert len(found) == files[0] * YAML_MUTANTS + files[1] * SWA_MUTANTS >= 300
    assert len({m for _, _, m in found}) > 0.9 * len(found)


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.slow) if n in ("grid.yaml", "paper.yaml") else n
                                  for n in sorted(p.name for p in Path("models/traffic").glob("*.yaml"))])
def test_scenario_mutants(name, tmp_path, capsys):
    for _, k, data in (m for m in mutants("traffic/*.yaml", YAML_MUTANTS) if m[0] == name):
        path = tmp_path / f"m{k}.yaml"
        path.write_bytes(data)
        try:
            load(path)
            malformed = False
        except ScenarioError:
            malformed = True
        what = f"{name} mutant {k}: {data!r}"
        try:
            rc = traffic_main(["compile", str(path), "-o", str(tmp_path / "out.swa")])
        except SystemExit as exc:
            rc = exc.code
        _check_output(rc, capsys.readouterr().err, malformed, what)
        if not malformed:  # an answer, or a limit: never a crash
            rc = traffic_main(["plan", str(path), "--max-states", "300", "--no-progress"])
            _check_output(rc, capsys.readouterr().err, False, what)


@pytest.mark.parametrize("name", sorted(p.name for p in Path("models").glob("*/*.swa")))
def test_model_mutants(name, tmp_path, capsys):
    for _, k, data in (m for m in mutants("*/*.swa", SWA_MUTANTS) if m[0] == name):
        path = tmp_path / f"m{k}.swa"
        path.write_bytes(data)
        try:
            swa.load(path)
            malformed = False
        except (swa.ModelError, OSError, UnicodeDecodeError):
            malformed = True
        rc = swa_main(["check", str(path), "--max-states", "300"])
        _check_output(rc, capsys.readouterr().err, malformed, f"{name} mutant {k}: {data!r}")
