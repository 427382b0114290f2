"""The replay buffer: expert transitions from a dataset, then online transitions in a ring (section 6).

Layout of the arrays (capacity ``n_expert + buffer_size`` with ``keep_expert``):

    [0, n_expert)                     the dataset's transitions, never overwritten
    [n_expert, n_expert + buffer_size) online transitions, the oldest overwritten when full

Without ``keep_expert`` the capacity is ``max(buffer_size, n_expert)`` and the ring runs over the
whole array, starting after the expert transitions: they are the oldest and go first.

States are stored raw (as the env returns them). Standardisation is not the buffer's job: the
dataset's mean and std (:meth:`ReplayBuffer.state_stats`) are frozen into the networks' first layer
(:class:`learn.algo.td3.Normalizer`), so buffered, online, evaluation and exported states all go through
the same transformation. Sampling is uniform over the stored transitions, or (``expert_share``) a
fixed share of each batch from the expert part and the rest from the online part.

Besides the transitions, every slot holds ``road``, the cars on the road at s (one flag per action
component: the components of other cars have no effect), and ``expert``, whether the transition comes
from the dataset. The dataset's ``road`` is given by the caller (``learn.mdp.features.road_mask`` of its
observations, exact), an online one by the env (``info["on_road"]`` of s).
"""

from __future__ import annotations

import hashlib

import numpy as np

from learn.data.dataset_format import FIELDS, Transitions

_KEYS = ("obs", "act", "reward", "next_obs", "terminated", "truncated")
_DATASET_FIELD = dict(zip(_KEYS, FIELDS, strict=True))


class ReplayBuffer:
    def __init__(self, obs_dim: int, act_dim: int, buffer_size: int, expert: Transitions | None = None,
                 keep_expert: bool = True, expert_road: np.ndarray | None = None) -> None:
        n_expert = 0 if expert is None else len(expert)
        self.n_expert = n_expert
        self.keep_expert = keep_expert
        self.ring_start = n_expert if keep_expert else 0
        self.capacity = n_expert + buffer_size if keep_expert else max(buffer_size, n_expert)
        shapes = {"obs": (obs_dim,), "act": (act_dim,), "reward": (), "next_obs": (obs_dim,), "terminated": (),
                  "truncated": ()}
        # np.zeros maps untouched pages lazily: a large unused capacity costs no memory.
        self.data = {k: np.zeros((self.capacity, *shapes[k]), FIELDS[_DATASET_FIELD[k]][0]) for k in _KEYS}
        self.data["road"] = np.ones((self.capacity, act_dim), np.bool_)
        self.data["expert"] = np.zeros(self.capacity, np.bool_)
        if expert is not None:
            for k in _KEYS:
                self.data[k][:n_expert] = getattr(expert, _DATASET_FIELD[k])
            self.data["expert"][:n_expert] = True
            if expert_road is not None:
                self.data["road"][:n_expert] = expert_road
        self.expert_digest = _digest(self.data, n_expert)
        self.size = n_expert
        self.ptr = n_expert % self.capacity if not keep_expert else n_expert
        self.online_added = 0

    def __len__(self) -> int:
        return self.size

    def add(self, obs: np.ndarray, act: np.ndarray, reward: float, next_obs: np.ndarray, terminated: bool,
            truncated: bool, road: np.ndarray | None = None) -> None:
        """Store one online transition; ``terminated`` (end of the MDP) and ``truncated`` (time limit) apart;
        ``road``: the cars on the road at s (None: all)."""
        for k, v in zip(_KEYS, (obs, act, reward, next_obs, terminated, truncated), strict=True):
            self.data[k][self.ptr] = v
        self.data["road"][self.ptr] = True if road is None else road
        self.data["expert"][self.ptr] = False
        self.ptr += 1
        if self.ptr == self.capacity:
            self.ptr = self.ring_start
        self.size = min(self.size + 1, self.capacity)
        self.online_added += 1

    def sample(self, batch_size: int, rng: np.random.Generator, expert_share: float | None = None
               ) -> dict[str, np.ndarray]:
        """A batch (with replacement) of raw transitions: uniform over the buffer, or with
        ``expert_share`` round(share * batch_size) of them uniform over the expert part and the rest
        uniform over the online part (all expert while there is no online transition yet)."""
        if self.size == 0:
            raise ValueError("cannot sample from an empty replay buffer")
        if expert_share is None or self.size == self.n_expert:
            index = rng.integers(0, self.size, size=batch_size)
        else:
            if not self.keep_expert or self.n_expert == 0:
                raise ValueError("expert_share needs expert transitions kept apart (a dataset and keep_expert)")
            k = round(expert_share * batch_size)
            index = np.concatenate([rng.integers(0, self.n_expert, size=k),
                                    rng.integers(self.n_expert, self.size, size=batch_size - k)])
        return {k: v[index] for k, v in self.data.items()}

    def state_stats(self, min_std: float) -> tuple[np.ndarray, np.ndarray] | None:
        """Mean and std (floored at ``min_std``) of the expert states, or None without expert data."""
        if self.n_expert == 0:
            return None
        obs = self.data["obs"][: self.n_expert].astype(np.float64)
        return obs.mean(0).astype(np.float32), np.maximum(obs.std(0), min_std).astype(np.float32)

    def state_dict(self) -> dict:
        """The online part and the pointers; the expert part is identified by a digest, not copied."""
        online = slice(self.ring_start, self.size) if self.keep_expert else slice(0, self.size)
        return {"online": {k: v[online].copy() for k, v in self.data.items()}, "ptr": self.ptr, "size": self.size,
                "online_added": self.online_added, "expert_digest": self.expert_digest,
                "capacity": self.capacity, "keep_expert": self.keep_expert}

    def load_state_dict(self, state: dict) -> None:
        """Restore :meth:`state_dict` into a buffer built with the same dataset and sizes."""
        if state["expert_digest"] != self.expert_digest:
            raise ValueError("the checkpoint was made with other expert data than the dataset loaded now")
        if state["capacity"] != self.capacity or state["keep_expert"] != self.keep_expert:
            raise ValueError("the checkpoint's buffer has another capacity or keep_expert setting")
        online = slice(self.ring_start, state["size"]) if self.keep_expert else slice(0, state["size"])
        for k, v in state["online"].items():
            self.data[k][online] = v
        self.ptr, self.size, self.online_added = int(state["ptr"]), int(state["size"]), int(state["online_added"])


def _digest(data: dict[str, np.ndarray], n: int) -> str:
    h = hashlib.sha256(str(n).encode())
    for k in _KEYS:
        h.update(np.ascontiguousarray(data[k][:n]).tobytes())
    return h.hexdigest()
