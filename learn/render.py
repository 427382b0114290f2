"""Drawing a state: the network from the YAML node coordinates, cars as numbered discs (Pillow)."""

from __future__ import annotations

import numpy as np
from PIL import Image, ImageDraw

from learn.dynamics import Cars, locate, on_road
from learn.layout import Layout

WIDTH, HEIGHT, MARGIN = 640, 400, 40
PATH_COLOURS = [(214, 39, 40), (31, 119, 180), (44, 160, 44), (148, 103, 189), (255, 127, 14)]


def piece_ends(layout: Layout) -> np.ndarray:
    """(P, 2, 2) drawing coordinates of each piece's start and end node; cut nodes are placed
    along their section in proportion to length."""
    scenario = layout.scenario
    xy = {n.name: (float(n.x or 0), float(n.y or 0)) for n in scenario.nodes}
    ends = np.zeros((layout.n_pieces, 2, 2))
    done = {sec.name: 0.0 for sec in scenario.sections}
    for k, piece in enumerate(layout.network.pieces):
        sec = scenario.section(piece.section)
        a, b = np.array(xy[sec.start]), np.array(xy[sec.end])
        start = done[sec.name]
        done[sec.name] = start + float(piece.length / sec.length)
        ends[k] = a + start * (b - a), a + done[sec.name] * (b - a)
    return ends


def draw(layout: Layout, cars: Cars) -> np.ndarray:
    """An HEIGHT x WIDTH x 3 uint8 image of the network with the cars on the road."""
    ends = piece_ends(layout)
    low, high = ends.reshape(-1, 2).min(0), ends.reshape(-1, 2).max(0)
    scale = min((WIDTH - 2 * MARGIN) / max(high[0] - low[0], 1e-9), (HEIGHT - 2 * MARGIN) / max(high[1] - low[1], 1e-9))

    def pixel(point: np.ndarray) -> tuple[float, float]:
        return MARGIN + (point[0] - low[0]) * scale, HEIGHT - MARGIN - (point[1] - low[1]) * scale

    image = Image.new("RGB", (WIDTH, HEIGHT), "white")
    pen = ImageDraw.Draw(image)
    for a, b in ends:
        pen.line([pixel(a), pixel(b)], fill=(150, 150, 150), width=3)
        for point in (a, b):
            x, y = pixel(point)
            pen.ellipse([x - 3, y - 3, x + 3, y + 3], fill=(90, 90, 90))
    paths = sorted({c.path for c in layout.scenario.cars})
    leg, rel = locate(layout, cars.position)
    for i in np.flatnonzero(on_road(cars)):
        k = layout.leg_piece[i, leg[i]]
        a, b = ends[k] if layout.leg_forward[i, leg[i]] else ends[k][::-1]
        x, y = pixel(a + rel[i] / layout.piece_lengths[k] * (b - a))
        colour = PATH_COLOURS[paths.index(layout.scenario.cars[i].path) % len(PATH_COLOURS)]
        pen.ellipse([x - 8, y - 8, x + 8, y + 8], fill=colour, outline="black")
        pen.text((x, y), layout.car_ids[i], fill="white", anchor="mm")
    return np.asarray(image, dtype=np.uint8)
