"""The env's continuous collision test against the exact validator on many random states (docs/env.md).

    python bench/env_crosscheck.py [--states 20000] [--seed 11]

The states and the comparison of ``tests/test_env_continuous.py`` (one step from random states
near the nodes, the float state converted to rationals exactly, ties within 1e-9 of e set
aside), at a size too slow for the test suite. Prints one key-value map.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from test_env_continuous import LAYOUT, near_nodes, verdict  # noqa: E402

from learn.mdp.dynamics import Rewards, collides, step  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--states", type=int, default=20_000)
    parser.add_argument("--seed", type=int, default=11)
    args = parser.parse_args()
    counts = dict.fromkeys(("states", "collisions", "between_steps_only", "ties", "mismatches"), 0)
    for start in near_nodes(np.random.default_rng(args.seed), args.states):
        nxt, _, _, _, collision = step(LAYOUT, Rewards(), start, np.zeros(LAYOUT.n_cars))
        exact = verdict(start)
        counts["states"] += 1
        counts["collisions"] += bool(collision)
        counts["between_steps_only"] += bool(collision) and not collides(LAYOUT, nxt)
        counts["ties"] += exact is None
        counts["mismatches"] += exact is not None and exact != bool(collision)
    print(json.dumps(counts))


if __name__ == "__main__":
    main()
