"""Drawing a state: the network from the YAML node coordinates, cars as numbered discs coloured by path,
a title with the step and time, a legend, cars too close marked in red (Pillow)."""

from __future__ import annotations

import numpy as np
from PIL import Image, ImageDraw

from learn.mdp.dynamics import Cars, locate, min_gap, on_road
from learn.mdp.layout import Layout

WIDTH, HEIGHT, MARGIN = 640, 440, 40
TITLE, LEGEND = 10, 10
"""Extra room above the network for the title and below it for the legend."""
RED = (220, 0, 0)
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


def too_close(layout: Layout, cars: Cars) -> list[tuple[int, int]]:
    """The pairs of cars on the road closer than the security distance now (the env's rule,
    :func:`learn.mdp.dynamics.min_gap`, applied to each pair alone)."""
    road = np.flatnonzero(on_road(cars))
    out = []
    for k, i in enumerate(road):
        for j in road[k + 1:]:
            alone = np.zeros_like(cars.present)
            alone[[i, j]] = True
            if min_gap(layout, cars._replace(present=alone)) < layout.security_distance:
                out.append((int(i), int(j)))
    return out


def draw(layout: Layout, cars: Cars, step: int | None = None, collision: bool = False) -> np.ndarray:
    """An HEIGHT x WIDTH x 3 uint8 image of the network with the cars on the road: a title with the
    step and the time, a legend of the paths, and cars closer than the security distance (the env's
    collision rule at this instant) ringed in red and joined; ``collision`` (the env's flag for the
    step that led here) adds COLLISION to the title even if the pair is no longer that close."""
    ends = piece_ends(layout)
    low, high = ends.reshape(-1, 2).min(0), ends.reshape(-1, 2).max(0)
    top, bottom = MARGIN + TITLE, HEIGHT - MARGIN - LEGEND
    scale = min((WIDTH - 2 * MARGIN) / max(high[0] - low[0], 1e-9), (bottom - top) / max(high[1] - low[1], 1e-9))

    def pixel(point: np.ndarray) -> tuple[float, float]:
        return MARGIN + (point[0] - low[0]) * scale, bottom - (point[1] - low[1]) * scale

    image = Image.new("RGB", (WIDTH, HEIGHT), "white")
    pen = ImageDraw.Draw(image)
    for a, b in ends:
        pen.line([pixel(a), pixel(b)], fill=(150, 150, 150), width=3)
        for point in (a, b):
            x, y = pixel(point)
            pen.ellipse([x - 3, y - 3, x + 3, y + 3], fill=(90, 90, 90))
    paths = sorted({c.path for c in layout.scenario.cars})
    leg, rel = locate(layout, cars.position)
    where: dict[int, tuple[float, float]] = {}
    for i in np.flatnonzero(on_road(cars)):
        k = layout.leg_piece[i, leg[i]]
        a, b = ends[k] if layout.leg_forward[i, leg[i]] else ends[k][::-1]
        where[int(i)] = pixel(a + rel[i] / layout.piece_lengths[k] * (b - a))
    close = too_close(layout, cars)
    for i, j in close:
        pen.line([where[int(i)], where[int(j)]], fill=RED, width=3)
    ringed = {int(c) for pair in close for c in pair}
    for i, (x, y) in where.items():
        colour = PATH_COLOURS[paths.index(layout.scenario.cars[i].path) % len(PATH_COLOURS)]
        if i in ringed:
            pen.ellipse([x - 12, y - 12, x + 12, y + 12], outline=RED, width=3)
        pen.ellipse([x - 8, y - 8, x + 8, y + 8], fill=colour, outline="black")
        pen.text((x, y), layout.car_ids[i], fill="white", anchor="mm")
    title = "" if step is None else f"step {step}, time {step * layout.time_step:g}"
    title += f"{'; ' if title else ''}{len(where)} cars on the road"
    if collision or ringed:
        title += "; COLLISION" + (f" (cars {', '.join(sorted({layout.car_ids[c] for c in ringed}))})" if ringed else "")
    pen.text((MARGIN // 2, MARGIN // 2), title, fill=RED if (collision or ringed) else "black")
    x = MARGIN // 2
    for k, path in enumerate(paths):
        pen.ellipse([x, HEIGHT - 22, x + 10, HEIGHT - 12], fill=PATH_COLOURS[k % len(PATH_COLOURS)], outline="black")
        label = f"path {path}"
        pen.text((x + 14, HEIGHT - 17), label, fill="black", anchor="lm")
        x += 24 + int(pen.textlength(label))
    pen.ellipse([x, HEIGHT - 24, x + 14, HEIGHT - 10], outline=RED, width=2)
    pen.text((x + 18, HEIGHT - 17), "closer than the security distance", fill="black", anchor="lm")
    return np.asarray(image, dtype=np.uint8)
