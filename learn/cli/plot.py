"""``learn plot RUN... -o curve.png``: success rate against steps, the analogue of the paper's figure
(section 6; the figure: ``learn.algo.plot``)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from learn.algo.plot import PlotError, plot
from learn.data.dataset_format import check_output
from swa.cli_arguments import rate


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("runs", nargs="+", metavar="RUN", help="run directories written by `learn train`")
    p.add_argument("-o", "--output", required=True, help="image file (.png, .svg, .pdf)")
    p.add_argument("--solver-rate", type=rate,
                   help="the solver's success rate in [0, 1] (a horizontal line; default: the dataset's solve_rate)")
    p.add_argument("--title", help="default: what the curves are")


def run(args: argparse.Namespace) -> int:
    output = Path(args.output)
    if output.suffix.lower() not in (".png", ".svg", ".pdf"):
        print(f"learn plot: error: {output}: the output must end in .png, .svg or .pdf", file=sys.stderr)
        return 2
    try:
        check_output(output)
        plot([Path(r) for r in args.runs], output, args.solver_rate, title=args.title)
    except (PlotError, OSError) as e:
        print(f"learn plot: error: {e}", file=sys.stderr)
        return 2
    print(f"wrote {output}")
    return 0
