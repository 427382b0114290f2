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
    """tanh(MLP((obs - mean) / std)) with float32 numpy arrays; or, in a file whose ``network`` is
    ``pairwise``, the per-car network of ``learn.algo.pairwise`` (arrays ``e0, eb0, ...`` of its edge
    network and ``h0, hb0, ...`` of its head) on the cars of its scenario's layout."""

    def __init__(self, path: str | Path) -> None:
        try:
            with np.load(path, allow_pickle=False) as npz:
                self.network = str(npz["network"]) if "network" in npz.files else "mlp"
                if self.network not in ("mlp", "pairwise"):
                    raise NumpyPolicyError(f"{path}: a network of kind {self.network!r}; expected mlp or pairwise")
                self.meta = json.loads(str(npz["meta"])) if "meta" in npz.files else {}
                self.features = bool(npz["features"]) if "features" in npz.files else False
                if self.network == "pairwise":
                    self.edge, self.head = (_layers(npz, name, f"{name}b") for name in ("e", "h"))
                else:
                    self.mean, self.std = npz["mean"], npz["std"]
                    self.weights = _layers(npz, "w", "b")
        except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as e:
            raise NumpyPolicyError(f"{path}: not a policy written by `learn export` ({type(e).__name__}: {e})"
                                   ) from None
        if not isinstance(self.meta, dict):
            raise NumpyPolicyError(f"{path}: its meta is not a JSON object")
        if self.network == "pairwise":
            self._pairwise(path)
            return
        shapes = [self.mean.shape, self.std.shape] + [a.shape for layer in self.weights for a in layer]
        width = self.mean.shape[0] if self.mean.ndim == 1 else -1
        _check_layers(path, self.weights, width, ("w", "b"), shapes)
        if not self.weights or self.std.shape != self.mean.shape:
            raise NumpyPolicyError(f"{path}: expected mean, std, w0, b0, ... (arrays {shapes})")

    def _pairwise(self, path: str | Path) -> None:
        from learn.mdp.layout import resolve_layout
        from learn.mdp.pairwise import OWN, PAIR

        shapes = [a.shape for layer in self.edge + self.head for a in layer]
        if not self.edge or not self.head:
            raise NumpyPolicyError(f"{path}: expected e0, eb0, ... and h0, hb0, ... (arrays {shapes})")
        _check_layers(path, self.edge, 2 * OWN + PAIR, ("e", "eb"), shapes)
        _check_layers(path, self.head, OWN + 2 * self.edge[-1][0].shape[1], ("h", "hb"), shapes)
        if self.head[-1][0].shape[1] != 1 or self.features:
            raise NumpyPolicyError(f"{path}: a per-car network has one output per car and reads no features")
        scenario = self.meta.get("config", {}).get("scenario")
        try:
            self.layout = resolve_layout(scenario)
        except (OSError, ValueError) as e:
            raise NumpyPolicyError(f"{path}: its scenario {scenario}: {e}") from None

    @property
    def obs_dim(self) -> int:
        return self.layout.obs_size if self.network == "pairwise" else self.mean.shape[0]

    @property
    def hidden(self) -> tuple[int, ...]:
        """The widths of the hidden layers (of the head, for a per-car network)."""
        layers = self.head if self.network == "pairwise" else self.weights
        return tuple(w.shape[1] for w, _ in layers[:-1])

    @property
    def edge_hidden(self) -> tuple[int, ...]:
        """A per-car network's edge widths (empty for an MLP)."""
        return tuple(w.shape[1] for w, _ in self.edge) if self.network == "pairwise" else ()

    @property
    def act_dim(self) -> int:
        return self.layout.n_cars if self.network == "pairwise" else self.weights[-1][0].shape[1]

    def act(self, obs: np.ndarray) -> np.ndarray:
        if self.network == "pairwise":
            from learn.algo.pairwise import numpy_logits
            from learn.mdp.pairwise import from_observation

            obs = np.asarray(obs, dtype=np.float32)
            own, pair = from_observation(self.layout, obs.reshape(-1, obs.shape[-1]))
            return np.tanh(numpy_logits(self.edge, self.head, own, pair)).reshape(obs.shape[:-1] + (self.act_dim,))
        x = (np.asarray(obs, dtype=np.float32) - self.mean) / self.std
        for w, b in self.weights[:-1]:
            x = np.maximum(x @ w + b, 0.0)
        w, b = self.weights[-1]
        return np.tanh(x @ w + b)


def _layers(npz, weight: str, bias: str) -> list[tuple[np.ndarray, np.ndarray]]:
    count = len([k for k in npz.files if k[:len(weight)] == weight and k[len(weight):].isdigit()])
    return [(npz[f"{weight}{k}"], npz[f"{bias}{k}"]) for k in range(count)]


def _check_layers(path, layers: list, width: int, names: tuple[str, str], shapes: list) -> None:
    for k, (w, b) in enumerate(layers):
        if w.ndim != 2 or b.shape != (w.shape[1],) or w.shape[0] != width:
            raise NumpyPolicyError(f"{path}: layer {names[0]}{k}/{names[1]}{k} does not fit (array shapes {shapes})")
        width = w.shape[1]


def export_policy(run: Path, output: Path) -> None:
    """Write ``run``'s actor (``policy.pt``) as the .npz read by :class:`NumpyPolicy`."""
    from learn.algo.pairwise import PairwiseActor
    from learn.algo.policy import load_torch_policy

    policy, config = load_torch_policy(run)
    actor = policy.actor
    arrays = {"meta": np.array(json.dumps({"config": config.to_dict()})), "features": np.array(config.features)}
    if isinstance(actor, PairwiseActor):
        arrays["network"] = np.array("pairwise")
        named = [("e", "eb", actor.layers()[0]), ("h", "hb", actor.layers()[1])]
    else:
        arrays |= {"mean": actor.normalizer.mean.numpy(), "std": actor.normalizer.std.numpy()}
        named = [("w", "b", [m for m in actor.net if hasattr(m, "weight")])]
    for weight, bias, linears in named:
        for k, layer in enumerate(linears):
            arrays[f"{weight}{k}"] = layer.weight.detach().numpy().T.copy()
            arrays[f"{bias}{k}"] = layer.bias.detach().numpy().copy()
    data = io.BytesIO()
    np.savez(data, **arrays)
    write_bytes_atomic(output, data.getvalue(), parents=True)


def torch_actor(policy: NumpyPolicy):
    """The actor (``learn.algo.td3.Actor``, or ``learn.algo.pairwise.PairwiseActor``) whose export
    is ``policy`` (the inverse of :func:`export_policy`): the same normaliser and layers, to continue
    training an exported network (``learn distil --start``)."""
    import torch

    from learn.algo.pairwise import PairwiseActor
    from learn.algo.td3 import Actor, Normalizer

    if policy.network == "pairwise":
        actor = PairwiseActor(policy.layout, policy.edge_hidden, policy.hidden)
        pairs = zip(actor.layers()[0] + actor.layers()[1], policy.edge + policy.head, strict=True)
    else:
        actor = Actor(policy.obs_dim, policy.act_dim, policy.hidden, Normalizer(policy.mean, policy.std))
        pairs = zip([m for m in actor.net if hasattr(m, "weight")], policy.weights, strict=True)
    with torch.no_grad():
        for layer, (w, b) in pairs:
            layer.weight.copy_(torch.as_tensor(w.T))
            layer.bias.copy_(torch.as_tensor(b))
    return actor
