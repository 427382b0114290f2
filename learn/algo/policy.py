"""A run's trained policy as a file: ``RUN/policy.pt`` (the actor, its normaliser, the config).

``learn train`` writes it with every checkpoint; ``learn eval``, ``play`` and ``export`` read it, so
they never need the (large) training checkpoint.
"""

from __future__ import annotations

import io
import pickle
import struct
from pathlib import Path

import numpy as np
import torch

from learn.algo.config import Config
from learn.algo.pairwise import PairwiseActor
from learn.algo.td3 import Actor, Normalizer
from learn.mdp.layout import resolve_layout
from swa.console import write_bytes_atomic

POLICY_FILE = "policy.pt"


class PolicyError(ValueError):
    """A run directory without a readable policy."""


class TorchPolicy:
    """The deterministic actor on the CPU: ``act(obs)`` for one state or a batch, float32 numpy out."""

    def __init__(self, actor: Actor) -> None:
        self.actor = actor.eval()

    @torch.no_grad()
    def act(self, obs: np.ndarray) -> np.ndarray:
        return self.actor(torch.as_tensor(np.asarray(obs, dtype=np.float32))).numpy()


def policy_state(actor: Actor | PairwiseActor, config: Config, step: int) -> dict:
    state = {"config": config.to_dict(), "step": step,
             "actor": {k: v.detach().cpu() for k, v in actor.state_dict().items()}}
    if isinstance(actor, PairwiseActor):
        return state | {"network": "pairwise", "edge_hidden": list(actor.edge_hidden),
                        "obs_dim": actor.layout.obs_size, "act_dim": actor.layout.n_cars}
    return state | {"obs_dim": actor.net[0].in_features, "act_dim": actor.net[-1].out_features}


def save_torch_atomic(obj, path: Path) -> None:
    """``torch.save(obj)`` to ``path``, atomically (``swa.console.write_bytes_atomic``)."""
    data = io.BytesIO()
    torch.save(obj, data)
    write_bytes_atomic(path, data.getvalue(), parents=True)


def load_torch_policy(run: Path) -> tuple[TorchPolicy, Config]:
    path = run / POLICY_FILE if run.is_dir() else run
    if not path.is_file():
        raise PolicyError(f"{path}: no such file (is {run} a run directory written by `learn train`?)")
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
        config = Config.from_dict(state["config"])
        obs_dim, act_dim = int(state["obs_dim"]), int(state["act_dim"])
        if state.get("network", "mlp") == "pairwise":
            actor = PairwiseActor(resolve_layout(config.scenario), tuple(state["edge_hidden"]), config.hidden)
        else:
            actor = Actor(obs_dim, act_dim, config.hidden, Normalizer(np.zeros(obs_dim), np.ones(obs_dim)))
        actor.load_state_dict(state["actor"])
    except (OSError, RuntimeError, KeyError, ValueError, TypeError, EOFError, struct.error,
            pickle.UnpicklingError) as e:
        raise PolicyError(f"{path}: not a policy file of `learn train` ({e})") from None
    return TorchPolicy(actor), config


def load_run_policy(run: Path, scenario: str | None) -> tuple[TorchPolicy, Config]:
    """:func:`load_torch_policy`, refusing a ``learn --scenario`` other than the run's own: a policy's
    inputs and outputs are those of the scenario it was trained on."""
    from learn.mdp.distributions import option, scenario_file

    policy, config = load_torch_policy(run)
    if scenario is not None and scenario_file(scenario) != scenario_file(config.scenario):
        raise PolicyError(f"{option(scenario)}: {run} was trained on {scenario_file(config.scenario)}; a policy runs"
                          " on its own scenario (leave out --scenario, or name a distribution on it)")
    return policy, config
