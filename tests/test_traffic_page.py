"""``traffic solve --animate x.html``: a page that works with no network (traffic.pictures.offline_page):
no external URL in it, and its player's buttons drawn in headless Chromium, offline."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from traffic.cli import main
from traffic.pictures import BUTTON_ICONS, offline_page

LINE = """
name: line
params: {time_step: 1, max_acceleration: 1, max_deceleration: 1, max_speed: 2}
nodes: {a: {x: 0, y: 0}, b: {x: 1, y: 0}}
sections: [{from: a, to: b, length: 5}]
paths: {P: [a, b]}
cars: [{id: A, path: P, start: 0, goal: 5}]
"""
"""One car, 4 steps: a page of 9 frames."""

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
needs_chromium = pytest.mark.skipif(CHROMIUM is None, reason="Chromium is not installed (.ci/run installs it)")
BUTTON_FACE = 239
"""Chromium's default button background, #efefef."""


@pytest.fixture(scope="module")
def page(tmp_path_factory) -> Path:
    """The page ``traffic solve line.yaml --animate cars.html`` writes."""
    folder = tmp_path_factory.mktemp("page")
    (folder / "line.yaml").write_text(LINE)
    assert main(["solve", str(folder / "line.yaml"), "--animate", str(folder / "cars.html"), "--no-progress"]) == 0
    return folder / "cars.html"


def test_the_page_names_nothing_to_fetch(page):
    text = page.read_text()
    assert "://" not in text and "<link" not in text and not re.search(r"\b(src|href)=\"(?!#)", text)
    assert "fa fa-" not in text and text.count("<svg ") == len(BUTTON_ICONS) == 9
    assert text.count("data:image/png;base64,") == 9  # the frames are in the page


def test_a_page_of_another_form_is_refused():
    with pytest.raises(RuntimeError, match="unknown button icon 'eject'"):
        offline_page('<link rel="stylesheet" href="https://x/font-awesome.css"><i class="fa fa-eject"></i>')
    with pytest.raises(RuntimeError, match="not the expected one"):
        offline_page('<script src="https://cdn.example/player.js"></script>')


def runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """The runs [lo, hi) of true values of a 1-d mask."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(int), [0]])))
    return list(zip(edges[::2].tolist(), edges[1::2].tolist(), strict=True))


def button_columns(face: np.ndarray) -> tuple[list[int], list[tuple[int, int]]]:
    """The rows of the row of buttons (nine or more runs of button face at least 6 pixels wide; the
    slider's track is one run) and the buttons' column ranges [lo, hi) there."""
    band = [y for y, row in enumerate(face) if sum(hi - lo >= 6 for lo, hi in runs(row)) >= 9]
    assert band, "no row of buttons in the screenshot"
    return band, [(lo, hi) for lo, hi in runs(face[band].any(axis=0)) if hi - lo >= 6]


@needs_chromium
def test_the_buttons_are_drawn_offline_in_headless_chromium(page, tmp_path):
    shot = tmp_path / "shot.png"
    done = subprocess.run(
        [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--host-resolver-rules=MAP * ~NOTFOUND", f"--user-data-dir={tmp_path / 'profile'}",
         f"--screenshot={shot}", "--window-size=1000,760", page.as_uri()],
        capture_output=True, text=True, timeout=120)
    assert shot.exists(), done.stderr
    pixels = np.asarray(Image.open(shot).convert("RGB")).astype(int)
    band, buttons = button_columns(np.abs(pixels - BUTTON_FACE).max(axis=2) <= 2)
    assert len(buttons) == 9 and len(band) >= 12  # nine buttons, as tall as their icons
    dark = pixels[band].max(axis=2) < 60
    for lo, hi in buttons:  # each button's label is drawn: dark pixels inside it
        assert np.count_nonzero(dark[:, lo:hi]) >= 20, (lo, hi)
