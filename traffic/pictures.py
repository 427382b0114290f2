"""Pictures of a solution: what people look at to trust a plan (paper, sections 2 and 5).

* :func:`space_time`: per path, the position along the path against time of every car on it
  (solid: the refined trajectory, dashed: the high-level plan at nominal speed), the nodes as
  horizontal lines, the sections shared with other paths shaded and named, stopped steps
  (speed 0) drawn thick, each car's start and arrival marked;
* :func:`animate`: the cars moving on the network drawn from the nodes' x/y (nodes without
  coordinates are placed by networkx's spring layout), as a GIF (Pillow) or an HTML page
  (matplotlib's ``to_jshtml``, its player's button icons drawn inline: :func:`offline_page`).

Files are written atomically; a page needs no network.
"""

from __future__ import annotations

import re
from collections import Counter
from fractions import Fraction
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import networkx as nx  # noqa: E402
from matplotlib.animation import FuncAnimation, PillowWriter  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402

from swa.console import write_atomic, write_text_atomic  # noqa: E402
from traffic.network import subdivide  # noqa: E402
from traffic.scenario import Scenario  # noqa: E402
from traffic.solve import Solution  # noqa: E402

FRAMES_PER_STEP = 2
FPS = 4
DPI = 80

BUTTON_ICONS = {
    "minus": "M2 7h12v2H2z",
    "plus": "M2 7h12v2H2zM7 2h2v12H7z",
    "fast-backward": "M1 2h2v12H1zM9 2L3 8l6 6zM15 2L9 8l6 6z",
    "step-backward": "M2.5 2H5v12H2.5zM13 2L5 8l8 6z",
    "play fa-flip-horizontal": "M12 2L2 8l10 6z",
    "pause": "M3 2h4v12H3zM9 2h4v12H9z",
    "play": "M4 2l10 6-10 6z",
    "step-forward": "M3 2l8 6-8 6zM11 2h2.5v12H11z",
    "fast-forward": "M1 2l6 6-6 6zM7 2l6 6-6 6zM13 2h2v12h-2z",
}
"""The icons of the player's buttons as 16 x 16 SVG paths, keyed by matplotlib's font-awesome names."""
_SVG = '<svg width="16" height="16" viewBox="0 0 16 16" aria-hidden="true"><path fill="currentColor" d="{}"/></svg>'
_ICON = re.compile(r'<i class="fa fa-([a-z -]+)"></i>')
_ICON_FONT = re.compile(r'<link rel="stylesheet"\s+href="[^"]*font-awesome[^"]*">\s*')


def _colors(scenario: Scenario) -> dict[str, tuple]:
    cmap = plt.get_cmap("tab10" if len(scenario.cars) <= 10 else "tab20")
    return {car.id: cmap(i % cmap.N) for i, car in enumerate(scenario.cars)}


def _arrival(positions: tuple[Fraction, ...], goal: Fraction) -> int:
    return next((k for k, p in enumerate(positions) if p >= goal), len(positions) - 1)


def _sharing(scenario: Scenario, path: str) -> dict[str, list[str]]:
    """Section of ``path`` -> the other paths with cars on it, and in which direction."""
    used = {c.path for c in scenario.cars}
    mine = {s.section: s.forward for s in scenario.path(path).steps}
    out: dict[str, list[str]] = {}
    for other in scenario.paths:
        if other.name == path or other.name not in used:
            continue
        for step in other.steps:
            if step.section in mine:
                same = "same direction" if step.forward == mine[step.section] else "opposite direction"
                out.setdefault(step.section, []).append(f"{other.name}, {same}")
    return out


def space_time(solution: Solution, target: str | Path) -> None:
    """The space-time diagram of a solved scenario, to a .png or .svg file."""
    sc, traj = solution.scenario, solution.trajectory
    dt = float(traj.time_step)
    colors = _colors(sc)
    paths = [p for p in sc.paths if any(c.path == p.name for c in sc.cars)]
    plans = {c.id: c for c in solution.plan.cars}
    routes = subdivide(sc).routes
    end = traj.steps * dt
    fig, axes = plt.subplots(len(paths), 1, figsize=(11, 0.9 + 3.0 * len(paths)), sharex=True, squeeze=False)
    for ax, path in zip(axes[:, 0], paths, strict=True):
        offset = 0.0
        shared = _sharing(sc, path.name)
        nodes = sc.path_nodes(path.name)
        ax.axhline(0, color="0.6", lw=0.6, ls=":")
        right = ax.get_yaxis_transform()  # x in axes fraction, y in data
        ax.text(1.005, 0, nodes[0], transform=right, va="center", fontsize=7, color="0.35")
        for step, node in zip(path.steps, nodes[1:], strict=True):
            length = float(sc.section(step.section).length)
            if step.section in shared:
                ax.axhspan(offset, offset + length, color="0.88", zorder=0)
                note = f"{step.section}: shared with {'; '.join(shared[step.section])}"
                ax.text(0.005, offset + length / 2, note, transform=right, fontsize=7, va="center", color="0.3")
            offset += length
            ax.axhline(offset, color="0.6", lw=0.6, ls=":")
            ax.text(1.005, offset, node, transform=right, va="center", fontsize=7, color="0.35")
        for car in (c for c in sc.cars if c.path == path.name):
            color = colors[car.id]
            positions, speeds = traj.positions[car.id], traj.speeds[car.id]
            last = _arrival(positions, car.goal)
            times = [k * dt for k in range(last + 1)]
            ax.plot(times, [float(p) for p in positions[: last + 1]], color=color, lw=1.8, label=f"car {car.id}")
            for k in range(last):
                if speeds[k] == 0:
                    ax.plot([times[k], times[k + 1]], [float(positions[k])] * 2, color=color, lw=7, alpha=0.35,
                            solid_capstyle="butt")
            ax.plot([0], [float(car.start)], "o", color=color, ms=5)
            ax.plot([times[-1]], [float(car.goal)], "*", color=color, ms=10)
            plan_t, plan_p = [0.0], [float(car.start)]
            for leg, event in zip(routes[car.id], plans[car.id].events, strict=True):
                plan_t += [float(event.enter), float(event.leave)]
                plan_p += [float(car.start + leg.offset), float(car.start + leg.offset + leg.length)]
            ax.plot(plan_t, plan_p, color=color, lw=0.9, ls="--", alpha=0.7)
        ax.legend(loc="lower right", fontsize=8, frameon=True, framealpha=0.9)
        ax.set_ylabel(f"path {path.name}\nposition along the path")
        ax.set_ylim(-2, offset + 2)
        ax.grid(axis="x", color="0.93")
    axes[-1, 0].set_xlabel(f"time (one step = {traj.time_step} time units)")
    axes[-1, 0].set_xlim(0, max(end, float(solution.plan.time)) * 1.01)
    legend = [
        Line2D([], [], color="k", lw=1.8, label="refined trajectory"),
        Line2D([], [], color="k", lw=0.9, ls="--", label="high-level plan (nominal speed)"),
        Line2D([], [], color="k", lw=7, alpha=0.35, label="stopped (speed 0)"),
        Line2D([], [], color="k", marker="o", ls="", label="start"),
        Line2D([], [], color="k", marker="*", ms=10, ls="", label="goal reached"),
    ]
    fig.legend(handles=legend, loc="upper left", bbox_to_anchor=(0.01, 0.975), ncol=5, fontsize=8, frameon=False)
    fig.suptitle(f"{sc.name}: {traj.steps} steps of {traj.time_step} time units, plan time "
                 f"{float(solution.plan.time):.2f}; shaded: sections shared with other paths", x=0.01, ha="left",
                 fontsize=10)
    fig.tight_layout(rect=(0, 0, 0.97, 0.95))
    suffix = Path(target).suffix.lstrip(".").lower()
    write_atomic(target, lambda tmp: fig.savefig(tmp, format=suffix, dpi=120))
    plt.close(fig)


def node_coordinates(scenario: Scenario) -> dict[str, tuple[float, float]]:
    """The YAML's x/y, shifted and scaled exactly into [0, 1] before any float is made (a drawing
    needs only the shape, and coordinates of any size stay finite); nodes without them placed by a
    spring layout around the others."""
    exact = {n.name: (n.x, n.y) for n in scenario.nodes if n.x is not None and n.y is not None}
    known: dict[str, tuple[float, float]] = {}
    if exact:
        low_x, low_y = min(x for x, _ in exact.values()), min(y for _, y in exact.values())
        span = max(max(x for x, _ in exact.values()) - low_x, max(y for _, y in exact.values()) - low_y) or 1
        known = {name: (float((x - low_x) / span), float((y - low_y) / span)) for name, (x, y) in exact.items()}
    if len(known) == len(scenario.nodes):
        return known
    graph = nx.Graph([(s.start, s.end) for s in scenario.sections])
    graph.add_nodes_from(n.name for n in scenario.nodes)
    layout = nx.spring_layout(graph, pos=known or None, fixed=list(known) or None, seed=0)
    return {name: (float(x), float(y)) for name, (x, y) in layout.items()}


def _place(scenario: Scenario, car_path: str, position: float, xy: dict[str, tuple[float, float]]):
    """Drawing coordinates of a path position (linear along each section's straight line)."""
    offset = 0.0
    steps = scenario.path(car_path).steps
    for i, step in enumerate(steps):
        sec = scenario.section(step.section)
        length = float(sec.length)
        if position < offset + length or i == len(steps) - 1:
            a, b = (sec.start, sec.end) if step.forward else (sec.end, sec.start)
            f = min(max((position - offset) / length, 0.0), 1.0)
            return xy[a][0] + f * (xy[b][0] - xy[a][0]), xy[a][1] + f * (xy[b][1] - xy[a][1])
        offset += length
    raise AssertionError("a path has sections")


def animate(solution: Solution, target: str | Path) -> None:
    """The cars moving on the network, to a .gif or .html file."""
    sc, traj = solution.scenario, solution.trajectory
    xy = node_coordinates(sc)
    colors = _colors(sc)
    used = Counter(s.section for p in sc.paths if any(c.path == p.name for c in sc.cars) for s in p.steps)
    fig, ax = plt.subplots(figsize=(9, 6))
    fig.subplots_adjust(left=0.01, right=0.99, bottom=0.04, top=0.93)
    for sec in sc.sections:
        (x0, y0), (x1, y1) = xy[sec.start], xy[sec.end]
        width = 1.0 + 2.0 * min(used.get(sec.name, 0), 2)
        ax.plot([x0, x1], [y0, y1], color="0.55" if sec.name in used else "0.85", lw=width, zorder=1,
                solid_capstyle="round")
    for name, (x, y) in xy.items():
        ax.plot([x], [y], "o", color="0.3", ms=3, zorder=2)
        ax.annotate(name, (x, y), textcoords="offset points", xytext=(3, 3), fontsize=7, color="0.35")
    for car in sc.cars:
        gx, gy = _place(sc, car.path, float(car.goal), xy)
        ax.plot([gx], [gy], "*", color=colors[car.id], ms=9, alpha=0.5, zorder=2)
    dots = ax.scatter([0.0] * len(sc.cars), [0.0] * len(sc.cars), s=70, c=[colors[c.id] for c in sc.cars],
                      edgecolors="k", linewidths=0.6, zorder=3)
    labels = [ax.text(0, 0, car.id, fontsize=6, ha="center", va="center", zorder=4) for car in sc.cars]
    clock = ax.set_title("")
    ax.set_aspect("equal")
    ax.margins(0.04)
    ax.axis("off")
    fig.text(0.01, 0.01, "dots: cars (id inside); stars: goals; thick roads: used by two or more paths",
             fontsize=7, color="0.35")
    dt = float(traj.time_step)

    def frame(f: int):
        k, r = divmod(f, FRAMES_PER_STEP)
        offsets = []
        for car, label in zip(sc.cars, labels, strict=True):
            ps = traj.positions[car.id]
            p = float(ps[k]) if k >= traj.steps else float(ps[k]) + r / FRAMES_PER_STEP * float(ps[k + 1] - ps[k])
            on_road = p < float(car.goal)
            x, y = _place(sc, car.path, p, xy) if on_road else (float("nan"), float("nan"))
            offsets.append((x, y))
            label.set_position((x, y))
            label.set_visible(on_road)
        dots.set_offsets(offsets)
        clock.set_text(f"{sc.name}: step {k} of {traj.steps}, time {(k + r / FRAMES_PER_STEP) * dt:.1f}")
        return [dots, clock, *labels]

    anim = FuncAnimation(fig, frame, frames=traj.steps * FRAMES_PER_STEP + 1, interval=1000 / FPS, blit=False)
    if str(target).lower().endswith(".html"):
        write_text_atomic(target, offline_page(anim.to_jshtml(fps=FPS)))
    else:
        write_atomic(target, lambda tmp: anim.save(tmp, writer=PillowWriter(fps=FPS), dpi=DPI))
    plt.close(fig)


def offline_page(page: str) -> str:
    """matplotlib's ``to_jshtml`` page with the icons of its player's buttons drawn inline (SVG)
    instead of loaded from a CDN as a web font, so that the page works with no network: without
    the font the buttons are blank. Raises RuntimeError when the page does not have the expected
    form (another matplotlib) or still names anything to fetch."""
    page, fonts = _ICON_FONT.subn("", page)

    def svg(match: re.Match[str]) -> str:
        if match[1] not in BUTTON_ICONS:
            raise RuntimeError(f"matplotlib's animation page has an unknown button icon {match[1]!r}")
        return _SVG.format(BUTTON_ICONS[match[1]])

    page, icons = _ICON.subn(svg, page)
    if fonts != 1 or icons != len(BUTTON_ICONS) or "://" in page:
        raise RuntimeError("matplotlib's animation page is not the expected one: it may need a network")
    return page
