"""A torch-free policy: the actor's weights in an .npz and a small numpy runner (section 6: real time).

``learn export RUN/ [-o policy.npz]`` writes the arrays ``mean``, ``std`` (the dataset's state
normalisation, part of the policy), ``w0, b0, ..., wK, bK`` (the linear layers, ``y = x @ w + b``,
ReLU between them, tanh after the last), ``meta`` (a JSON string: the run's config, so ``learn
eval`` reports the algorithm and seed and runs on the run's scenario) and ``features`` (a 0/1 scalar:
the policy reads observations with the per-car features, ``learn.mdp.wrappers.CarFeatures``, 765
numbers; files without it: 720, no features). :class:`NumpyPolicy` needs only numpy:

    policy = NumpyPolicy("policy.npz")
    env = wrapped(gym.make("LayeredTraffic-v0"), features=policy.features)   # learn.mdp.wrappers
    action = policy.act(observation)          # (policy.obs_dim,) float32 -> (9,) float32 in [-1, 1]

With the runtime shield (``learn.mdp.shield``, docs/shield.md) the runner decides from the state:

    controller = ShieldedPolicy(NumpyPolicy("policy.npz"), default_layout())
    action = controller.decide(cars).action   # learn.mdp.dynamics.Cars -> (9,) float32
"""

from __future__ import annotations

import io
import json
import zipfile
from pathlib import Path

import numpy as np

from swa.console import write_bytes_atomic


class NumpyPolicyError(ValueError):
    """A file that is not a policy written by ``learn export``."""


class NumpyPolicy:
    """tanh(MLP((obs - mean) / std)) with float32 numpy arrays."""

    def __init__(self, path: str | Path) -> None:
        try:
            with np.load(path, allow_pickle=False) as npz:
                self.mean, self.std = npz["mean"], npz["std"]
                layers = len([k for k in npz.files if k[0] == "w" and k[1:].isdigit()])
                self.weights = [(npz[f"w{k}"], npz[f"b{k}"]) for k in range(layers)]
                self.meta = json.loads(str(npz["meta"])) if "meta" in npz.files else {}
                self.features = bool(npz["features"]) if "features" in npz.files else False
        except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as e:
            raise NumpyPolicyError(f"{path}: not a policy written by `learn export` ({type(e).__name__}: {e})"
                                   ) from None
        shapes = [self.mean.shape, self.std.shape] + [a.shape for layer in self.weights for a in layer]
        width = self.mean.shape[0] if self.mean.ndim == 1 else -1
        for k, (w, b) in enumerate(self.weights):
            if w.ndim != 2 or b.shape != (w.shape[1],) or w.shape[0] != width:
                raise NumpyPolicyError(f"{path}: layer w{k}/b{k} does not fit (array shapes {shapes})")
            width = w.shape[1]
        if not self.weights or self.std.shape != self.mean.shape or not isinstance(self.meta, dict):
            raise NumpyPolicyError(f"{path}: expected mean, std, w0, b0, ... (arrays {shapes})")

    @property
    def obs_dim(self) -> int:
        return self.mean.shape[0]

    @property
    def hidden(self) -> tuple[int, ...]:
        """The widths of the hidden layers."""
        return tuple(w.shape[1] for w, _ in self.weights[:-1])

    @property
    def act_dim(self) -> int:
        return self.weights[-1][0].shape[1]

    def act(self, obs: np.ndarray) -> np.ndarray:
        x = (np.asarray(obs, dtype=np.float32) - self.mean) / self.std
        for w, b in self.weights[:-1]:
            x = np.maximum(x @ w + b, 0.0)
        w, b = self.weights[-1]
        return np.tanh(x @ w + b)


def export_policy(run: Path, output: Path) -> None:
    """Write ``run``'s actor (``policy.pt``) as the .npz read by :class:`NumpyPolicy`."""
    from learn.algo.policy import load_torch_policy

    policy, config = load_torch_policy(run)
    actor = policy.actor
    arrays = {"mean": actor.normalizer.mean.numpy(), "std": actor.normalizer.std.numpy(),
              "meta": np.array(json.dumps({"config": config.to_dict()})), "features": np.array(config.features)}
    linears = [m for m in actor.net if hasattr(m, "weight")]
    for k, layer in enumerate(linears):
        arrays[f"w{k}"] = layer.weight.detach().numpy().T.copy()
        arrays[f"b{k}"] = layer.bias.detach().numpy().copy()
    data = io.BytesIO()
    np.savez(data, **arrays)
    write_bytes_atomic(output, data.getvalue(), parents=True)


def torch_actor(policy: NumpyPolicy):
    """The ``learn.algo.td3.Actor`` whose export is ``policy`` (the inverse of :func:`export_policy`):
    the same normaliser and layers, to continue training an exported network (``learn distil --start``)."""
    import torch

    from learn.algo.td3 import Actor, Normalizer

    actor = Actor(policy.obs_dim, policy.act_dim, policy.hidden, Normalizer(policy.mean, policy.std))
    with torch.no_grad():
        for layer, (w, b) in zip([m for m in actor.net if hasattr(m, "weight")], policy.weights, strict=True):
            layer.weight.copy_(torch.as_tensor(w.T))
            layer.bias.copy_(torch.as_tensor(b))
    return actor
