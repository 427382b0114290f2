"""Named initial-state distributions of the MDP: a scenario plus the sampling parameters of
:class:`Sampling` (docs/env.md, "Distributions"). It imports no other module of learn: the layout
(:mod:`learn.mdp.layout`) applies a distribution (:func:`learn.mdp.layout.distribution_layout`).

``paper`` is appendix D's (the default, unchanged); the others were studied for issue 24 as
benchmarks where coordination pays (``bench/coordination_distributions.py``, the table in
docs/env.md). ``learn --distribution NAME`` selects one for dataset, train, eval, dagger and play.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

SCENARIO_ENV = "LAYERED_TRAFFIC_SCENARIO"
"""Environment variable naming the scenario YAML when the default cannot be found."""

def default_scenario_path() -> Path:
    """``models/traffic/paper.yaml``: from $LAYERED_TRAFFIC_SCENARIO, the source checkout, or the
    working directory, in this order."""
    candidates = [Path(p) for p in (os.environ.get(SCENARIO_ENV),) if p]
    candidates += [Path(__file__).resolve().parents[2] / "models/traffic/paper.yaml",
                   Path.cwd() / "models/traffic/paper.yaml"]
    for path in candidates:
        if path.is_file():
            return path
    raise FileNotFoundError(
        f"cannot find the paper's scenario (tried {', '.join(map(str, candidates))}); "
        f"pass scenario=PATH or set ${SCENARIO_ENV}"
    )


@dataclass(frozen=True)
class Sampling:
    """The parameters of :func:`traffic.random_instances.random_instance` (appendix D: presence 0.8,
    starts in the first two thirds of a path on a grid of tenths)."""

    presence: float = 0.8
    reach: Fraction = Fraction(2, 3)
    resolution: int = 10


@dataclass(frozen=True)
class Distribution:
    """A scenario file of models/traffic/ and how its initial states are drawn."""

    name: str
    scenario: str
    """The file name under models/traffic/."""
    sampling: Sampling
    doc: str
    episode_steps: int | None = None
    """The episode limit, when not the scenario's own (``params.episode_steps``): a deadline."""

    def scenario_path(self) -> Path:
        return default_scenario_path().parent / self.scenario


DISTRIBUTIONS = {d.name: d for d in (
    Distribution("paper", "paper.yaml", Sampling(),
                 "Appendix D: the 9 cars of the running example, each present with probability 0.8, starts "
                 "on a grid of tenths in the first two thirds of its path, speeds in tenths of [0, nominal]."),
    Distribution("paper-full", "paper.yaml", Sampling(presence=1.0),
                 "The paper's network with all 9 cars present (three per path); otherwise appendix D."),
    Distribution("paper-dense", "paper.yaml", Sampling(presence=1.0, reach=Fraction(1, 3)),
                 "All 9 cars, each starting in the first third of its path: shorter headways, so the cars "
                 "of a path meet the crossing and merges in bunches."),
    Distribution("four-way-full", "four_way.yaml", Sampling(presence=1.0),
                 "models/traffic/four_way.yaml (four cars through one node), all present, starts in the first "
                 "two thirds of each 40-long path."),
    Distribution("four-way-dense", "four_way.yaml", Sampling(presence=1.0, reach=Fraction(1, 2)),
                 "four_way.yaml, all four cars present, starting before the node (first half of the path): "
                 "every car must cross o, at most one at a time, e apart."),
    Distribution("coordination", "four_way.yaml", Sampling(presence=1.0, reach=Fraction(1, 2)),
                 "The benchmark where coordination pays (issue 24): four-way-dense with a deadline of 21 steps. "
                 "The four cars must pass o one after the other, e apart; in what order and at what speeds "
                 "decides whether the last one arrives in time. Full throttle behind the shield (first come, "
                 "first served) misses the deadline in about half of the states, the solver at 5 CPU seconds "
                 "in about one in eight (docs/env.md, \"Distributions\").", episode_steps=21),
)}
"""Every distribution by name; ``paper`` is the default."""

DEFAULT = "paper"


def distribution(name: str) -> Distribution:
    """The distribution called ``name``; ``ValueError`` naming the known ones."""
    try:
        return DISTRIBUTIONS[name]
    except KeyError:
        raise ValueError(f"unknown distribution {name!r} (known: {', '.join(DISTRIBUTIONS)})") from None


def is_distribution_name(spec: object) -> bool:
    """Whether a scenario argument names a distribution rather than a YAML file: a string with no
    ``/`` that does not end in ``.yaml`` (every learn command's scenario argument takes both)."""
    return isinstance(spec, str) and "/" not in spec and not spec.endswith((".yaml", ".yml"))


def scenario_file(spec: str | Path | None) -> Path:
    """The resolved scenario YAML of a scenario argument: a distribution's name, a path, or None (the paper's)."""
    if is_distribution_name(spec):
        return distribution(str(spec)).scenario_path().resolve()
    return Path(spec or default_scenario_path()).resolve()


def absolute(spec: str | None) -> str | None:
    """A scenario argument as a run records it: a YAML path made absolute (``--resume`` from any
    directory), a distribution's name as is."""
    return spec if spec is None or is_distribution_name(spec) else str(Path(spec).resolve())


def option(spec: str) -> str:
    """The command-line option that gave a scenario argument: ``--distribution NAME`` or ``--scenario FILE``."""
    return f"--distribution {spec}" if is_distribution_name(spec) else f"--scenario {spec}"
