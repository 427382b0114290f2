"""The per-car network with shared weights (issue 24, point 4): one decision per car from its own
numbers and, pooled over the other cars, those of each pair (``learn.mdp.pairwise``).

    e_ij = edge(own_i, own_j, pair_ij) * related_ij           (ReLU MLP; 0 for unrelated pairs)
    a_i  = tanh(head(own_i, sum_j e_ij, max_j e_ij))            (ReLU MLP, one output)

(an interaction network, Battaglia et al. 2016, with sum and max pooling). The same weights decide
every car, so every labelled car teaches all of them, and the network runs on any number of cars.
Like the paper's actor (``learn.algo.td3.Actor``) it maps observations (the 720 numbers; any
numbers after them are not read) to actions, so every tool that runs an actor runs this one;
``learn.algo.export`` writes it for numpy (:func:`numpy_logits`, the same layers).
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from learn.algo.td3 import mlp
from learn.mdp.layout import Layout
from learn.mdp.pairwise import OWN, PAIR, from_observation


class PairwiseActor(nn.Module):
    """pi(s) = tanh(:meth:`logits`) in [-1, 1]^n for the cars of ``layout``."""

    def __init__(self, layout: Layout, edge_hidden: tuple[int, ...], head_hidden: tuple[int, ...]) -> None:
        super().__init__()
        self.layout, self.edge_hidden, self.head_hidden = layout, tuple(edge_hidden), tuple(head_hidden)
        self.edge = mlp([2 * OWN + PAIR, *edge_hidden])
        self.head = mlp([OWN + 2 * edge_hidden[-1], *head_hidden, 1])

    def logits(self, obs: torch.Tensor) -> torch.Tensor:
        """The pre-tanh outputs (..., n) of observations (..., >= 720)."""
        flat = obs.detach().reshape(-1, obs.shape[-1]).numpy()
        own, pair = (torch.as_tensor(x) for x in from_observation(self.layout, flat))
        return self.pooled(own, pair).reshape(obs.shape[:-1] + (self.layout.n_cars,))

    def pooled(self, own: torch.Tensor, pair: torch.Tensor) -> torch.Tensor:
        """:meth:`logits` from the inputs (B, n, OWN) and (B, n, n, PAIR); the edge network runs on
        the related pairs only."""
        batch, n = own.shape[0], own.shape[1]
        b, i, j = torch.nonzero(pair[..., 0] > 0, as_tuple=True)
        e = torch.relu(self.edge(torch.cat([own[b, i], own[b, j], pair[b, i, j]], -1)))
        row = (b * n + i)[:, None].expand_as(e)
        empty = e.new_zeros(batch * n, e.shape[1])
        total = empty.scatter_add(0, row, e)
        top = empty.scatter_reduce(0, row, e, "amax")  # e >= 0: a car without related pairs gets 0
        return self.head(torch.cat([own.reshape(batch * n, -1), total, top], -1)).reshape(batch, n)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return torch.tanh(self.logits(obs))

    def layers(self) -> tuple[list[nn.Linear], list[nn.Linear]]:
        """The linear layers of the edge and of the head network."""
        return ([m for m in self.edge if isinstance(m, nn.Linear)], [m for m in self.head if isinstance(m, nn.Linear)])


def numpy_logits(edge: list[tuple[np.ndarray, np.ndarray]], head: list[tuple[np.ndarray, np.ndarray]],
                 own: np.ndarray, pair: np.ndarray) -> np.ndarray:
    """:meth:`PairwiseActor.pooled` in numpy float32, layers as (w, b) with ``y = x @ w + b``."""
    batch, n = own.shape[0], own.shape[1]
    b, i, j = np.nonzero(pair[..., 0] > 0)
    e = np.concatenate([own[b, i], own[b, j], pair[b, i, j]], -1)
    for w, bias in edge:
        e = np.maximum(e @ w + bias, np.float32(0))
    row = b * n + i
    total = np.zeros((batch * n, e.shape[1]), np.float32)
    top = np.zeros((batch * n, e.shape[1]), np.float32)
    np.add.at(total, row, e)
    np.maximum.at(top, row, e)
    x = np.concatenate([own.reshape(batch * n, -1), total, top], -1)
    for w, bias in head[:-1]:
        x = np.maximum(x @ w + bias, np.float32(0))
    w, bias = head[-1]
    return (x @ w + bias).reshape(batch, n)
