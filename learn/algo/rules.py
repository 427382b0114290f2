"""The rule-based controllers of ``learn eval --baseline`` (issue 24; docs/learn.md, "Baselines and
paired comparisons"): what a learned policy has to beat on the same initial states.

Each rule maps a batch of observations to a batch of actions in the env's action space [-1, 1]
(appendix D: +1 is the largest speed increase, -1 the largest decrease): ``full-throttle`` +1 for
every car at every step (the scripted expert of ``learn.data.scripted``), ``half`` +0.5, ``zero``
0 (every car keeps its speed), ``random`` uniform in [-1, 1] from a generator seeded with the
evaluation's first reset seed (the same actions in every run).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

RULES = ("full-throttle", "half", "zero", "random")

_CONSTANT = {"full-throttle": 1.0, "half": 0.5, "zero": 0.0}


def rule_policy(name: str, n_cars: int, seed: int) -> Callable[[np.ndarray], np.ndarray]:
    """The controller ``name`` (one of :data:`RULES`) for ``n_cars`` action components: a batch of
    observations -> a batch of float32 actions."""
    if name == "random":
        rng = np.random.default_rng(seed)
        return lambda obs: rng.uniform(-1.0, 1.0, (len(obs), n_cars)).astype(np.float32)
    if name not in _CONSTANT:
        raise ValueError(f"unknown baseline {name!r}; expected one of {', '.join(RULES)}")
    value = _CONSTANT[name]
    return lambda obs: np.full((len(obs), n_cars), value, dtype=np.float32)
