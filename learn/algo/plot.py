"""Learning curves: success rate against steps, the analogue of the paper's figure (section 6; the
command ``learn plot RUN... -o curve.png``, learn/cli/plot.py).

Runs of the same algorithm (and dataset) are grouped: the line is the mean over their seeds, the band
spans the lowest to the highest seed at each evaluation step. The solver's success rate is drawn as
a horizontal line when known: ``--solver-rate``, else the ``solve_rate`` of the dataset's summary.json
of the TD3BC runs (docs/dataset-format.md).
"""

from __future__ import annotations

import csv
import io
import json
from collections import defaultdict
from pathlib import Path

import numpy as np

from learn.algo.config import Config
from swa.console import write_bytes_atomic


class PlotError(ValueError):
    pass


def read_run(run: Path) -> tuple[Config, np.ndarray, np.ndarray]:
    """(config, steps, success rates) of a run directory's eval.csv."""
    try:
        config = Config.from_json(run / "config.json")
    except (OSError, ValueError, TypeError, AttributeError) as e:
        raise PlotError(f"{run / 'config.json'}: not the config of a `learn train` run ({e})") from None
    path = run / "eval.csv"
    try:
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
    except (OSError, ValueError, csv.Error) as e:
        raise PlotError(f"{path}: cannot be read ({e})") from None
    if not rows:
        raise PlotError(f"{path}: no evaluation yet")
    steps, rates = [], []
    for line, row in enumerate(rows, 2):
        try:
            steps.append(int(row["step"]))
            rates.append(float(row["success_rate"]))
        except (KeyError, TypeError, ValueError):
            raise PlotError(f"{path}:{line}: expected the columns step (a whole number) and success_rate (a number"
                            " in [0, 1]) of `learn train`") from None
        if not 0 <= rates[-1] <= 1 or (len(steps) > 1 and steps[-1] <= steps[-2]):
            raise PlotError(f"{path}:{line}: expected success_rate in [0, 1] and steps increasing")
    return config, np.array(steps), np.array(rates)


def solver_rate_of(configs: list[Config]) -> float | None:
    for config in configs:
        if config.dataset:
            try:
                return float(json.loads((Path(config.dataset) / "summary.json").read_text())["solve_rate"])
            except (OSError, ValueError, KeyError, TypeError):
                continue
    return None


def plot(runs: list[Path], output: Path, solver_rate: float | None = None, solver_label: str = "solver",
         title: str | None = None) -> None:
    """Write :func:`figure` to ``output`` (atomically)."""
    import matplotlib.pyplot as plt

    fig = figure(runs, solver_rate, solver_label, title)
    data = io.BytesIO()
    fig.savefig(data, format=output.suffix.lstrip(".") or "png", dpi=120)
    plt.close(fig)
    write_bytes_atomic(output, data.getvalue(), parents=True)


def figure(runs: list[Path], solver_rate: float | None = None, solver_label: str = "solver",
           title: str | None = None):
    """The matplotlib figure of the curves; the legend sits under the axes, clear of every curve."""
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
    fig, ax = plt.subplots(figsize=(7, 5))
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
    # the legend goes below the axes, where no curve can be
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2, frameon=False)
    ax.set_title(title or "Success rate during training (deterministic policy)")
    fig.tight_layout()
    return fig
