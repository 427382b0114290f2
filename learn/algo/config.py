"""Every hyper-parameter of the learning layer, in one frozen dataclass saved with each run.

Appendix E of the paper fixes the networks (actor and critic: MLPs with 3 hidden layers of 256 and
ReLU), the optimisers (Adam, learning rate 1e-3 for both), the discount (0.99), the soft update
(tau = 0.05) and TD3BC's alpha (2.5). The rest is not in the paper and comes from the TD3 paper
(Fujimoto et al. 2018: target policy noise 0.2 clipped at 0.5, policy delay 2, exploration noise
0.1, batch 256 as in their code) and the TD3BC paper (Fujimoto and Gu 2021: lambda = alpha / mean|Q|,
state normalisation with the dataset's mean and std). Our own choices are marked "ours".
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

ALGORITHMS = ("td3", "td3bc")
"""The algorithms of ``learn train`` (:class:`learn.algo.train.Trainer`)."""
POLICY_ALGORITHMS = ALGORITHMS + ("bc", "distil")
"""What a policy file's config may name: also ``bc``, behaviour cloning of a dataset (``learn.algo.bc``,
the training of ``learn dagger`` with such a config), and ``distil``, behaviour cloning by ``learn distil``
(``learn.distil``); their policies carry a Config but are not a Trainer's runs."""
BC_ON = ("all", "expert")


@dataclass(frozen=True)
class Config:
    """One training run. ``replace(**changes)`` gives a modified copy; ``to_json``/``from_json`` round-trip."""

    algo: str = "td3bc"
    """``td3`` (from scratch) or ``td3bc`` (TD3 with the behaviour-cloning term of TD3BC); ``bc``
    (``learn dagger`` only): behaviour cloning of the dataset, ``learn.algo.bc``."""
    steps: int = 3_000_000
    """Environment steps of the whole run (the paper: 3 million); for ``bc`` the number of updates."""
    seed: int = 0
    dataset: str | None = None
    """Directory of solver episodes (docs/dataset-format.md) that seeds the replay buffer."""
    device: str = "cpu"
    torch_threads: int = 1
    """Intra-op threads of torch on the CPU (ours: 1, so that several runs share the machine)."""

    # Networks and optimisers: appendix E.
    hidden: tuple[int, ...] = (256, 256, 256)
    actor_lr: float = 1e-3
    critic_lr: float = 1e-3
    discount: float = 0.99
    tau: float = 0.05
    alpha: float = 2.5
    """TD3BC: lambda = alpha / mean|Q| weighs the Q term of the actor loss against behaviour cloning."""

    # TD3BC options (ours, issue 13; each off by default, i.e. the paper's TD3BC). docs/learn.md.
    bc_mask: bool = False
    """Behaviour cloning over the action components of the cars on the road at s only (the others,
    absent or finished cars, have no effect on the env); default: all components."""
    bc_on: str = "all"
    """``all`` (the paper): BC and lambda over the whole batch; ``expert``: over the batch's expert
    (dataset) transitions only, the Q term still over the whole batch."""
    expert_share: float | None = None
    """None (the paper): uniform batches over the buffer; a fraction in (0, 1): that share of every
    batch is drawn from the expert transitions, the rest from the online ones (needs keep_expert)."""
    features: bool = False
    """Observations with the per-car features of ``learn.mdp.features`` (765 numbers, not 720)."""
    symmetric: bool = False
    """``bc`` (ours, issue 24): the dataset extended by its images under the layout's car symmetries
    (``learn.mdp.symmetry``; 24 on four_way.yaml, none but the identity on the paper's network)."""
    free_throttle: bool = False
    """``bc`` (ours, issue 24): the labels of the *free* cars of every transition, those that no rule
    relates to another car at any future position (``learn.mdp.free_cars``), set to +1, full throttle
    (the solver's episodes let such cars dawdle; a policy that cannot see the clock then runs out of steps)."""
    shield: bool = False
    """Train behind the runtime shield (``learn.mdp.shield``, ours): every action the env executes,
    and the buffer stores, is the shield's decision on the actor's noisy action; the evaluations
    during training are shielded too. For a policy meant to run with ``--shield``."""

    # TD3 (Fujimoto et al. 2018).
    policy_noise: float = 0.2
    noise_clip: float = 0.5
    policy_delay: int = 2
    exploration_noise: float = 0.1
    batch_size: int = 256
    start_steps: int = 10_000
    """Uniformly random actions for this many first steps, only when the buffer starts empty (TD3 from
    scratch; TD3's code uses 1e4 to 2.5e4). With a dataset the policy acts, and learns, from step 0."""

    # Replay buffer (ours).
    buffer_size: int = 1_000_000
    """Online transitions kept (a ring); expert transitions are stored in addition unless
    ``keep_expert`` is false, in which case they share these slots and are overwritten oldest first."""
    keep_expert: bool = True
    normalize_states: bool = True
    """Standardise states with the dataset's mean and std (TD3BC); without a dataset: identity."""
    norm_min_std: float = 0.1
    """Floor of the std (ours; TD3BC adds 1e-3). The observation is sparse: a slot that is (almost)
    always empty in the dataset would otherwise scale an online car in it by up to 1000."""

    # Evaluation, logging, checkpoints (ours).
    eval_interval: int = 10_000
    eval_episodes: int = 50
    eval_seed: int = 1_000_000
    """Evaluation episode i starts from ``reset(seed=eval_seed + i)``: the same states at every evaluation."""
    checkpoint_seconds: float = 600.0
    """Seconds of training between checkpoints (ours: 10 minutes, so a killed run loses at most that much;
    a checkpoint holds the online buffer, up to buffer_size transitions). There is always one at the end."""
    checkpoint_interval: int | None = None
    """Also checkpoint every this many steps (None: by time only)."""
    success_window: int = 100
    """The progress bar's training success rate is over the last this many finished episodes."""

    scenario: str | None = None
    """Scenario YAML of ``LayeredTraffic-v0`` (None: the paper's running example)."""

    def __post_init__(self) -> None:
        try:
            self._check()
        except TypeError as e:  # a --config file with a string where a number belongs, say
            raise ValueError(f"a config field has the wrong type ({e})") from None
        object.__setattr__(self, "hidden", tuple(int(h) for h in self.hidden))

    def _check(self) -> None:
        problems = []
        if self.algo not in POLICY_ALGORITHMS:
            problems.append(f"algo must be one of {', '.join(ALGORITHMS)}, not {self.algo!r}")
        positive = ("steps", "batch_size", "policy_delay", "buffer_size", "eval_interval", "eval_episodes",
                    "success_window", "torch_threads") + (("checkpoint_interval",) if self.checkpoint_interval else ())
        problems += [f"{name} must be a positive integer, got {getattr(self, name)!r}"
                     for name in positive if not (isinstance(getattr(self, name), int) and getattr(self, name) > 0)]
        if not (isinstance(self.checkpoint_seconds, (int, float)) and 0 < self.checkpoint_seconds < float("inf")):
            problems.append(f"checkpoint_seconds must be a positive number, got {self.checkpoint_seconds!r}")
        if not (isinstance(self.seed, int) and 0 <= self.seed < 2**32):
            problems.append(f"seed must be a whole number from 0 to 2**32 - 1, got {self.seed!r}")
        if not self.hidden or any(h <= 0 for h in self.hidden):
            problems.append(f"hidden must be positive layer sizes, got {self.hidden!r}")
        if not 0 < self.tau <= 1 or not 0 <= self.discount <= 1:
            problems.append("tau must be in (0, 1] and discount in [0, 1]")
        if not 0 < self.alpha < float("inf"):
            problems.append(f"alpha must be a finite positive number, got {self.alpha!r}")
        if self.start_steps < 0 or not 0 < self.norm_min_std < float("inf"):
            problems.append("start_steps must be >= 0 and norm_min_std a finite number > 0")
        if self.bc_on not in BC_ON:
            problems.append(f"bc_on must be one of {', '.join(BC_ON)}, not {self.bc_on!r}")
        if (self.bc_mask or self.bc_on != "all") and self.algo != "td3bc":
            problems.append("bc_mask and bc_on are options of the behaviour-cloning term: algo td3bc")
        if self.expert_share is not None:
            if isinstance(self.expert_share, bool) or not 0 < self.expert_share < 1:
                problems.append(f"expert_share must be None or a fraction in (0, 1), got {self.expert_share!r}")
            elif not self.keep_expert:
                problems.append("expert_share draws from the expert transitions: it needs keep_expert")
        flags = ("bc_mask", "features", "shield", "symmetric", "free_throttle")
        if not all(isinstance(getattr(self, f), bool) for f in flags):
            problems.append(f"{', '.join(flags[:-1])} and {flags[-1]} must be true or false")
        for name, what in (("symmetric", "extends the dataset"), ("free_throttle", "changes the labels")):
            if getattr(self, name) and self.algo != "bc":
                problems.append(f"{name} {what} of behaviour cloning: algo bc")
        if problems:
            raise ValueError("; ".join(problems))

    def replace(self, **changes: Any) -> Config:
        unknown = set(changes) - {f.name for f in dataclasses.fields(self)}
        if unknown:
            raise ValueError(f"unknown config fields: {', '.join(sorted(unknown))}")
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        data = dataclasses.asdict(self)
        data["hidden"] = list(self.hidden)
        return data

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2, sort_keys=True) + "\n"

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Config:
        unknown = set(data) - {f.name for f in dataclasses.fields(cls)}
        if unknown:
            raise ValueError(f"unknown config fields: {', '.join(sorted(unknown))}")
        data = dict(data)
        if "hidden" in data:
            data["hidden"] = tuple(data["hidden"])
        return cls(**data)

    @classmethod
    def from_json(cls, path: str | Path) -> Config:
        return cls.from_dict(json.loads(Path(path).read_text()))
