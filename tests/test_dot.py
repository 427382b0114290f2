"""`swa dot`: the Graphviz text, and real rendering to svg and png with Graphviz's `dot`."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import pytest

from swa.dot import to_dot
from swa.parser import load, parse

ROOT = Path(__file__).resolve().parent.parent
FT3 = ROOT / "models/jobshop/ft3.swa"

needs_graphviz = pytest.mark.skipif(shutil.which("dot") is None, reason="Graphviz 'dot' is not installed")

URGENT = """system u;
clock t;
channel q capacity 1 symbols s;
process P {
  clock x;
  location a initial { invariant x <= 2; stop t; }
  location b urgent;
  edge a -> b { guard x >= 1 && t <= 5; push q(s); reset x := 0, t := 0; }
  edge b -> a { pop q(s); reset t := 0; }
}
goal P.b;
"""


def swa(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[bytes]:
    done = subprocess.run([sys.executable, "-m", "swa.cli", *args], capture_output=True, cwd=ROOT,
                          timeout=120, env=env)
    assert b"Traceback" not in done.stderr, done.stderr
    return done


def test_dot_text_of_jobshop():
    text = to_dot(load(FT3))
    assert text.startswith('digraph "ft3" {')
    for proc in ("J1", "J2", "J3", "M1", "M2", "M3"):
        assert f'subgraph "cluster_{proc}" {{' in text
        assert f'label="{proc}";' in text
    assert '"J1.wait0" [label="wait0\\nstop x", peripheries=2];' in text
    assert '"J1.run0" [label="run0\\nx <= 3"];' in text
    assert '"J1.run0" -> "J1.wait1" [label="x >= 3\\nrelease_M1!\\nx := 0"];' in text
    assert '"M1.free" -> "M1.busy" [label="take_M1?"];' in text
    assert '"J1.__initial" -> "J1.wait0";' in text


def test_dot_text_urgent_channels_and_global_clocks():
    text = to_dot(parse(URGENT))
    assert '"P.a" [label="a\\nx <= 2\\nstop t", peripheries=2];' in text
    assert '"P.b" [label="b (urgent)", style=dashed];' in text
    assert '[label="x >= 1 && t <= 5\\npush q(s)\\nx := 0, t := 0"]' in text
    assert '"P.b" -> "P.a" [label="pop q(s)\\nt := 0"];' in text


def test_dot_escapes_quotes_in_names_built_in_python():
    model = replace(parse("system s;\nprocess P { location a initial; }\n"), name='my "s"')
    assert to_dot(model).startswith('digraph "my \\"s\\"" {')


def test_cli_prints_dot_text():
    done = swa("dot", str(FT3))
    assert done.returncode == 0
    assert done.stdout.decode() == to_dot(load(FT3))


@needs_graphviz
def test_dot_text_is_accepted_by_graphviz():
    for path in sorted((ROOT / "models").rglob("*.swa")):
        done = subprocess.run(["dot", "-Tcanon"], input=to_dot(load(path)).encode(), capture_output=True,
                              timeout=60)
        assert done.returncode == 0, (path, done.stderr)


@needs_graphviz
def test_render_svg_png_and_dot(tmp_path):
    svg, png, dot = tmp_path / "ft3.svg", tmp_path / "ft3.png", tmp_path / "ft3.dot"
    for out in (svg, png, dot):
        assert swa("dot", str(FT3), "-o", str(out)).returncode == 0
    assert "<svg" in svg.read_text() and "release_M1!" in svg.read_text()
    assert png.read_bytes().startswith(b"\x89PNG\r\n\x1a\n")
    assert dot.read_text() == to_dot(load(FT3))


def test_missing_graphviz_is_a_clear_error(tmp_path):
    env = dict(os.environ, PATH=str(tmp_path))  # an empty folder: no `dot` on PATH
    done = swa("dot", str(FT3), "-o", str(tmp_path / "x.svg"), env=env)
    assert done.returncode == 2
    assert b"Graphviz" in done.stderr and b"dot" in done.stderr
    assert not (tmp_path / "x.svg").exists()


def test_unknown_format_and_bad_model(tmp_path):
    done = swa("dot", str(FT3), "-o", str(tmp_path / "x.pdf"))
    assert done.returncode == 2 and b".pdf" in done.stderr
    bad = tmp_path / "bad.swa"
    bad.write_text("system b;\nprocess P { location }\n")
    done = swa("dot", str(bad))
    assert done.returncode == 2 and done.stderr.startswith(f"{bad}:2:".encode())
