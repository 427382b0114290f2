"""``learn plot RUN... -o curve.png``: success rate against steps, the analogue of the paper's figure (section 6).

Runs of the same algorithm (and dataset) are grouped: the line is the mean over their seeds, the band
spans the lowest to the highest seed at each evaluation step. The solver's success rate is drawn as
a horizontal line when known: ``--solver-rate``, else the ``solve_rate`` of the dataset's summary.json
of the TD3BC runs (docs/dataset-format.md).
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

from learn.config import Config
from learn.dataset_format import atomic_write_bytes


class PlotError(ValueError):
    pass


def read_run(run: Path) -> tuple[Config, np.ndarray, np.ndarray]:
    """(config, steps, success rates) of a run directory's eval.csv."""
    try:
        config = Config.from_json(run / "config.json")
        with open(run / "eval.csv", newline="") as f:
            rows = list(csv.DictReader(f))
    except (OSError, ValueError, KeyError) as e:
        raise PlotError(f"{run}: not a run directory of `learn train` ({e})") from None
    if not rows:
        raise PlotError(f"{run / 'eval.csv'}: no evaluation yet")
    return config, np.array([int(r["step"]) for r in rows]), np.array([float(r["success_rate"]) for r in rows])


def solver_rate_of(configs: list[Config]) -> float | None:
    for config in configs:
        if config.dataset:
            try:
                return float(json.loads((Path(config.dataset) / "summary.json").read_text())["solve_rate"])
            except (OSError, ValueError, KeyError):
                continue
    return None


def plot(runs: list[Path], output: Path, solver_rate: float | None = None, solver_label: str = "solver",
         title: str | None = None) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups: dict[str, list[tuple[np.ndarray, np.ndarray]]] = defaultdict(list)
    configs = []
    for run in runs:
        config, steps, rates = read_run(run)
        configs.append(config)
        groups[config.algo + (" + dataset" if config.dataset else "")].append((steps, rates))
    if solver_rate is None:
        solver_rate = solver_rate_of(configs)
    fig, ax = plt.subplots(figsize=(7, 4.2))
    for label, curves in sorted(groups.items()):
        steps = np.unique(np.concatenate([s for s, _ in curves]))
        values = np.array([np.interp(steps, s, r, left=np.nan, right=np.nan) for s, r in curves])
        shown = ~np.isnan(values).all(0)
        mean = np.nanmean(values[:, shown], 0)
        line, = ax.plot(steps[shown], 100 * mean, label=f"{label} ({len(curves)} seed{'s' * (len(curves) > 1)})")
        if len(curves) > 1:
            ax.fill_between(steps[shown], 100 * np.nanmin(values[:, shown], 0), 100 * np.nanmax(values[:, shown], 0),
                            color=line.get_color(), alpha=0.2)
    if solver_rate is not None:
        ax.axhline(100 * solver_rate, color="black", linestyle="--", label=f"{solver_label} ({100 * solver_rate:.1f}%)")
    ax.set_xlabel("environment steps")
    ax.set_ylabel("successful episodes (%)")
    ax.set_ylim(0, 100)
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left")
    ax.set_title(title or "Success rate during training (deterministic policy)")
    fig.tight_layout()
    data = io.BytesIO()
    fig.savefig(data, format=output.suffix.lstrip(".") or "png", dpi=120)
    plt.close(fig)
    atomic_write_bytes(output, data.getvalue())


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("plot", help="success rate against steps for several runs and seeds")
    p.add_argument("runs", nargs="+", metavar="RUN")
    p.add_argument("-o", "--output", required=True, help="image file (.png, .svg, .pdf)")
    p.add_argument("--solver-rate", type=float, help="the solver's success rate in [0, 1] (a horizontal line)")
    p.add_argument("--title")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    output = Path(args.output)
    if output.suffix.lower() not in (".png", ".svg", ".pdf"):
        print(f"learn plot: error: {output}: the output must end in .png, .svg or .pdf", file=sys.stderr)
        return 2
    try:
        plot([Path(r) for r in args.runs], output, args.solver_rate, title=args.title)
    except PlotError as e:
        print(f"learn plot: error: {e}", file=sys.stderr)
        return 2
    print(f"wrote {output}")
    return 0
