"""A trained policy from either kind of file, for ``learn eval`` and ``learn play`` (section 6).

:func:`load_policy` takes a run directory of ``learn train`` (its ``policy.pt``: torch,
``learn.algo.policy``) or a ``.npz`` of ``learn export`` (numpy only, ``learn.algo.export``) and
refuses a scenario other than the policy's own: its inputs and outputs are that scenario's.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from learn.algo.export import NumpyPolicy, NumpyPolicyError
from learn.algo.policy import PolicyError, load_run_policy
from learn.mdp.distributions import option, scenario_file
from learn.mdp.features import obs_size
from learn.mdp.layout import resolve_layout


def load_policy(path: Path, scenario: str | None) -> tuple[Callable[[np.ndarray], np.ndarray], dict]:
    """A run directory's policy or an exported .npz: (batch of observations -> actions, {algo, seed,
    scenario, features}); a scenario other than the policy's own is refused. Raises ``PolicyError``."""
    if path.is_dir() or path.suffix != ".npz":
        policy, config = load_run_policy(path, scenario)
        return policy.act, {"algo": config.algo, "seed": config.seed, "scenario": scenario or config.scenario,
                            "features": config.features}
    try:
        exported = NumpyPolicy(path)
    except NumpyPolicyError as e:
        raise PolicyError(str(e)) from None
    config = exported.meta.get("config", {})
    own = config.get("scenario", scenario)
    if scenario is not None and scenario_file(scenario) != scenario_file(own):
        raise PolicyError(f"{option(scenario)}: {path} was trained on {scenario_file(own)}; a policy runs on its own "
                          "scenario (leave out --scenario, or name a distribution on it)")
    own = scenario or own
    try:
        layout = resolve_layout(own)
    except (OSError, ValueError) as e:
        raise PolicyError(f"{path}: its scenario {own}: {e}") from None
    size = obs_size(layout, exported.features)
    if (exported.obs_dim, exported.act_dim) != (size, layout.n_cars):
        raise PolicyError(f"{path}: a policy of {exported.obs_dim} observations and {exported.act_dim} actions, the "
                          f"scenario has {size} and {layout.n_cars}")
    return exported.act, {"algo": config.get("algo"), "seed": config.get("seed"), "scenario": own,
                          "features": exported.features}
