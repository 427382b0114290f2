"""``learn export RUN/ [-o policy.npz]``: a run's policy as numpy weights for ``NumpyPolicy``
(section 6: real time; the file: ``learn.algo.export``)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from learn.algo.export import export_policy
from learn.algo.policy import PolicyError


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("run")
    p.add_argument("-o", "--output", help="default: RUN/policy.npz")


def run(args: argparse.Namespace) -> int:
    run = Path(args.run)
    output = Path(args.output) if args.output else run / "policy.npz"
    try:
        export_policy(run, output)
    except (PolicyError, OSError) as e:
        print(f"learn export: error: {e}", file=sys.stderr)
        return 2
    print(f"wrote {output}")
    return 0
