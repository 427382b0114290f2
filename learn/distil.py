"""DAgger with a shielded rule as the expert, trained by behaviour cloning: ``learn distil`` (issue 24,
point 5; docs/dagger.md, "Distilling the shield").

The runtime shield (:mod:`learn.mdp.shield`) makes full throttle safe; this trains a network that
is safe *without* it, by imitating the shielded rule on the states the network itself visits
(Ross, Gordon and Bagnell's DAgger, 2011). The expert is a function of the state, so every visited
state gets a label at the cost of a few shield decisions, not a solver call:

* **The expert** (:func:`expert_action`): the rule's action (full throttle: +1 for every car, or
  the network of a policy file that ``rule`` names) through the shield, braking early: a car that
  the shield would brake within the next ``margin`` steps of the shielded rule brakes now (its
  proposal becomes -1), and the proposal goes through the shield once more. The action is always
  the shield's decision, so the expert keeps the shield's guarantee (docs/shield.md: from a
  recoverable initial state it never collides, from a live one it never deadlocks); braking early
  leaves a learner that brakes up to ``margin`` steps late still ahead of the shield's last moment.
  With ``buffer`` d > 0 the expert decides with the shield of a security distance e + d wherever
  that shield keeps its decision, and with the env's shield elsewhere (:func:`buffered_expert`):
  a learner's small errors then have d of room before a rule is broken.
* **Round 0**: the expert plays ``episodes`` initial states; **round r >= 1**: the bare network of
  round r-1 plays ``episodes`` fresh ones (deterministic, no shield: the states it really reaches,
  collisions included). Every visited state of a car on the road is labelled by the expert. With
  ``reuse``, the rounds that another run has take its visited states instead (relabelled).
* **Training**: the aggregate of every round's labelled states (with ``symmetric``, each extended by
  the layout's car symmetries, ``learn.mdp.symmetry``, as ``learn train``'s BC does); the network (the paper's actor,
  ``learn.algo.td3.Actor``: tanh of an MLP, 3 x 256; or with ``network`` ``pairwise`` the per-car
  network with shared weights, ``learn.algo.pairwise``) continues from the previous round for
  ``updates`` Adam steps. The loss of one car's action a = tanh(z) against the label y is the
  Bernoulli cross-entropy of p = (y + 1) / 2 against sigmoid(2 z) (``learn.algo.bc.bc_loss``), minimised
  exactly at tanh(z) = y for any y in [-1, 1], without the vanishing gradient of a squared error
  behind a saturated tanh; components of braking labels (y < 0) weigh ``brake_weight``: a missed
  brake can collide, a needless one only costs time.
* **Evaluation**: after each round, bare and behind the shield, on ``reset(seed=eval_seed + i)``.

Layout of ``OUT``::

    config.json               the :class:`DistilConfig` (checked on resume; ``rounds`` may grow)
    round-RRR/states.npz      the round's visited states (cars) and their labels
    round-RRR/train.pt        Adam's state after the round's training (and its last loss)
    round-RRR/policy.pt       the round's network (``learn.algo.policy``: learn eval, play, export read it)
    round-RRR/eval.json       the round's evaluation, bare and shielded
    policy.pt                 the last finished round's policy (``learn export OUT``)
    summary.json              one row per finished round

Every file is written atomically and each step is skipped when its output exists, so a killed run
continues with the same command from the last finished step; a round's training is seeded by
(seed, round) and starts from the previous round's ``policy.pt`` and ``train.pt``, so it comes out the same.
"""

from __future__ import annotations

import dataclasses
import io
import json
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from learn.algo.bc import bc_loss
from learn.algo.config import Config
from learn.algo.evaluate import run_episodes, summarize
from learn.algo.export import NumpyPolicy, torch_actor
from learn.algo.pairwise import PairwiseActor
from learn.algo.policy import POLICY_FILE, load_torch_policy, policy_state, save_torch_atomic
from learn.algo.rules import rule_policy
from learn.algo.td3 import Actor, Normalizer
from learn.dagger import rollout_seed
from learn.data.dataset_format import atomic_write_json, reopen_config
from learn.mdp.dynamics import Cars, move
from learn.mdp.features import obs_size, observation
from learn.mdp.layout import Layout, resolve_layout
from learn.mdp.shield import Shield
from learn.mdp.symmetry import car_symmetries, permute_actions, permute_cars
from learn.mdp.vector_env import LayeredTrafficVectorEnv
from swa.console import write_bytes_atomic

RULES = ("full-throttle", "half")
"""The rules the expert can shield (``learn.algo.rules``); a policy file (``.npz``) is the other kind."""
NETWORKS = ("mlp", "pairwise")
ADDED = ("network", "edge_hidden", "head_hidden")
"""Parameters added since the first runs (their config.json lacks them: they ran the defaults)."""


@dataclass(frozen=True)
class DistilConfig:
    """Every parameter of a ``learn distil`` run (ours; the MLP is the paper's actor, appendix E)."""

    rounds: int = 8
    episodes: int = 2000
    """Rollouts (fresh initial states) per round: the expert's in round 0, the network's after."""
    updates: int = 6000
    """Adam steps of training per round."""
    rule: str = "full-throttle"
    """One of :data:`RULES`, or the path of a policy written by ``learn export`` (its network proposes)."""
    margin: int = 2
    """Steps of look-ahead of the expert's early braking (0: the shielded rule itself)."""
    brake_weight: float = 5.0
    failure_weight: float = 1.0
    """Weight of the states of the ``failure_steps`` last steps before a collision of the network's
    rollouts (where it went wrong), on top of ``brake_weight`` (1: none)."""
    failure_steps: int = 6
    symmetric: bool = False
    """Extend every round's labelled states by the layout's car symmetries (``learn.mdp.symmetry``)."""
    start: str | None = None
    """A policy file (``learn export``) whose network round 0 continues, instead of a fresh one."""
    buffer: float = 0.0
    """Extra security distance of the expert's shield (:func:`buffered_expert`; 0: the env's own)."""
    reuse: str | None = None
    """Another ``learn distil`` run directory: each round k it has takes its visited states
    (``round-k/states.npz``) instead of rolling out, relabelled by this run's expert (its labels
    kept where its expert is this run's, :data:`EXPERT_FIELDS`)."""
    features: bool = True
    """The MLP's observations with the per-car features of ``learn.mdp.features`` (765 numbers)."""
    network: str = "mlp"
    """``mlp``: the paper's actor on the observation; ``pairwise``: the per-car network with shared
    weights (``learn.algo.pairwise``; it reads the 720 numbers, never the features)."""
    hidden: tuple[int, ...] = (256, 256, 256)
    """The MLP's hidden layers."""
    edge_hidden: tuple[int, ...] = (64, 64)
    head_hidden: tuple[int, ...] = (128, 128)
    """The per-car network's edge and head layers."""
    learning_rate: float = 1e-3
    batch_size: int = 256
    norm_min_std: float = 0.1
    """Floor of the observation std of the normaliser (as ``learn.algo.config.Config``)."""
    seed: int = 0
    eval_episodes: int = 200
    eval_seed: int = 1_000_000
    """The training evaluations' states (``Config.eval_seed``), apart from learn eval's held-out ones."""
    scenario: str | None = None
    torch_threads: int = 1

    def __post_init__(self) -> None:
        for name in ("hidden", "edge_hidden", "head_hidden"):
            object.__setattr__(self, name, tuple(int(h) for h in getattr(self, name)))
        problems = [f"{name} must be a positive whole number, got {getattr(self, name)!r}"
                    for name in ("rounds", "episodes", "updates", "batch_size", "eval_episodes", "torch_threads",
                                 "failure_steps")
                    if not (isinstance(getattr(self, name), int) and getattr(self, name) > 0)]
        if self.rule not in RULES and not str(self.rule).endswith(".npz"):
            problems.append(f"rule must be one of {', '.join(RULES)} or a policy file (.npz), not {self.rule!r}")
        if not (isinstance(self.margin, int) and 0 <= self.margin <= 20):
            problems.append(f"margin must be a whole number of steps from 0 to 20, got {self.margin!r}")
        if not 0 <= self.buffer < float("inf"):
            problems.append(f"buffer must be a finite distance >= 0, got {self.buffer!r}")
        for name in ("brake_weight", "failure_weight", "learning_rate", "norm_min_std"):
            if not 0 < getattr(self, name) < float("inf"):
                problems.append(f"{name} must be a finite number > 0, got {getattr(self, name)!r}")
        for name in ("hidden", "edge_hidden", "head_hidden"):
            if not getattr(self, name) or min(getattr(self, name)) <= 0:
                problems.append(f"{name} must be positive layer sizes, got {getattr(self, name)!r}")
        if self.network not in NETWORKS:
            problems.append(f"network must be one of {', '.join(NETWORKS)}, not {self.network!r}")
        if problems:
            raise ValueError("; ".join(problems))

    @property
    def labels_per_state(self) -> bool:
        """Each state's label is a function of that state alone: a constant rule. A policy file's
        network proposes through BLAS sums whose rounding depends on the batch (a last bit of a
        proposal can differ, and where the shield's decision is at its boundary, a label), so its
        batches are labelled whole, as they always were, to keep runs reproducible."""
        return self.rule in RULES

    @property
    def observes_features(self) -> bool:
        """The network's observations carry the per-car features (the MLP's, with ``features``)."""
        return self.features and self.network == "mlp"

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self) | {name: list(getattr(self, name)) for name in
                                           ("hidden", "edge_hidden", "head_hidden")} | {"command": "learn distil"}

    def policy_config(self) -> Config:
        """The ``learn.algo.config.Config`` its policy files carry (algo ``distil``: not a Trainer's run)."""
        return Config(algo="distil", steps=self.rounds * self.updates, seed=self.seed,
                      hidden=self.head_hidden if self.network == "pairwise" else self.hidden,
                      features=self.observes_features, scenario=self.scenario, eval_seed=self.eval_seed,
                      torch_threads=self.torch_threads)


_DEFAULTS = DistilConfig().to_dict()


# --- the expert ------------------------------------------------------------------------------------


def expert_action(layout: Layout, shield: Shield, cars: Cars, propose: Callable[[Cars], np.ndarray],
                  margin: int, rowwise: bool = False) -> np.ndarray:
    """The shield's decision on ``propose(cars)`` (the rule's actions on a batch of states), braking
    early: the cars the shield brakes (replacing the proposal by an action < 0) at this step or at
    any of the next ``margin`` steps of the shielded rule propose -1 instead, until no new car joins
    them (at most ``layout.n_cars`` times); the result is the shield's decision on that proposal, so
    it is safe wherever the shield's decisions are. ``margin`` 0 is the shield's decision on the
    proposal itself.

    A state whose braking cars are settled keeps its decision however long the others iterate (its
    proposal, and so its decision, stays the same), so with ``rowwise`` (``propose`` a function of
    each state alone: ``DistilConfig.labels_per_state``) each iteration goes on with the unsettled
    states only: the same decisions for fewer shield calls. Without it the batch iterates as one."""
    proposal = np.asarray(propose(cars), np.float32)
    current, result = proposal.copy(), np.empty_like(proposal)
    todo = np.arange(len(proposal))  # the states (rows) not settled yet
    for _ in range(layout.n_cars):
        here = Cars(*(np.asarray(f)[todo] for f in cars))
        chosen = shield.filter(here, current[todo]).action
        braked, ahead = (chosen < 0) & (chosen != proposal[todo]), here
        action = chosen
        for _ in range(margin):
            ahead = move(layout, ahead, action)
            wanted = np.asarray(propose(ahead), np.float32)
            action = shield.filter(ahead, wanted).action
            braked |= (action < 0) & (action != wanted)
        early = np.where(braked, np.float32(-1), proposal[todo])
        settled = (early == current[todo]).all(-1) if rowwise else np.full(len(todo), np.array_equal(
            early, current[todo]))
        result[todo[settled]] = chosen[settled]
        current[todo] = np.minimum(current[todo], early)
        todo = todo[~settled]
        if not len(todo):
            return result
    here = Cars(*(np.asarray(f)[todo] for f in cars))
    result[todo] = shield.filter(here, current[todo]).action
    return result


def buffered_expert(layout: Layout, wide: Shield | None, shield: Shield, cars: Cars,
                    propose: Callable[[Cars], np.ndarray], margin: int, rowwise: bool = False) -> np.ndarray:
    """:func:`expert_action` through ``wide``, the shield of ``layout`` with a larger security
    distance, where ``wide`` keeps its own decision (the next state is safe and live at the larger
    distance), and through ``shield`` (the env's) elsewhere; ``wide`` None: ``shield`` alone.

    Safe and live at a distance e' >= e implies safe and live at e (every gap of the braking
    continuation is >= e' >= e; a car's drive that passes a standing car at e also does at e', so
    the "waits for" relation at e is part of the one at e' and has no cycle if that one has none),
    so the env's shield keeps every such decision and the expert keeps its guarantee; a network
    imitating it has e' - e of room for its errors before the real rules are broken."""
    label = expert_action(layout, shield, cars, propose, margin, rowwise)
    if wide is None:
        return label
    roomy = expert_action(layout, wide, cars, propose, margin, rowwise)
    kept = ~wide.filter(cars, roomy).overridden
    return np.where(kept[:, None], roomy, label).astype(np.float32)


def labeller(config: DistilConfig, layout: Layout) -> Callable[[Cars], np.ndarray]:
    """The run's expert (:func:`buffered_expert` of its rule, margin and buffer) on a batch of states
    (a function of each state alone where ``config.labels_per_state``)."""
    shield = Shield(layout)
    wide = (Shield(dataclasses.replace(layout, security_distance=layout.security_distance + config.buffer))
            if config.buffer > 0 else None)
    propose = proposer(config.rule, layout)
    return lambda cars: buffered_expert(layout, wide, shield, cars, propose, config.margin, config.labels_per_state)


def proposer(rule: str, layout: Layout) -> Callable[[Cars], np.ndarray]:
    """The expert's rule as a function of a batch of states: a constant rule of :data:`RULES`, or the
    network of the policy file ``rule`` on its own observations (with or without its features)."""
    if rule in RULES:
        constant = rule_policy(rule, layout.n_cars, 0)
        return lambda cars: constant(np.asarray(cars.position))
    policy = NumpyPolicy(rule)
    if (policy.obs_dim, policy.act_dim) != (obs_size(layout, policy.features), layout.n_cars):
        raise ValueError(f"{rule}: a policy for {policy.obs_dim} observations and {policy.act_dim} actions, "
                         f"not for this scenario's")
    return lambda cars: policy.act(observation(layout, cars, policy.features))


# --- rollouts --------------------------------------------------------------------------------------


def collect(config: DistilConfig, seeds: list[int], policy: Actor | None) -> dict[str, np.ndarray]:
    """The states visited from ``reset(seed=s)`` for each of ``seeds`` by the expert (``policy`` None)
    or by the bare network, with the expert's label of each: arrays ``position``, ``speed``,
    ``present``, ``finished`` (the cars), ``label``, ``episode`` (its index in ``seeds``) and ``step``,
    ``to_collision`` (the steps from the state to
    the step that collided, 0 for that step's state; -1 in an episode without collision), and
    ``outcome`` per episode (0 success, 1 collision, 2 stall)."""
    env = LayeredTrafficVectorEnv(len(seeds), scenario=config.scenario)
    layout = env.layout
    expert = labeller(config, layout)
    env.reset(seed=list(seeds))
    running, outcome = np.ones(len(seeds), bool), np.full(len(seeds), 2, np.int8)
    kept: list[tuple[np.ndarray, ...]] = []
    rows, step = np.arange(len(seeds)), 0
    while running.any():
        cars = env.cars
        now = Cars(*(np.asarray(f)[running] for f in cars))
        if config.labels_per_state:  # the running episodes' states only
            label = np.zeros((len(seeds), layout.n_cars), np.float32)  # the finished episodes' actions: unused
            label[running] = expert(now)
        else:
            label = expert(cars)
        kept.append(tuple(now) + (label[running], rows[running], np.full(running.sum(), step)))
        step += 1
        if policy is None:
            action = label
        else:
            with torch.no_grad():
                action = policy(torch.as_tensor(observation(layout, cars, config.observes_features))).numpy()
        _, _, terminated, truncated, info = env.step(action)
        outcome[running & info["success"]] = 0
        outcome[running & info["collision"]] = 1
        running &= ~(terminated | truncated)
    fields = ("position", "speed", "present", "finished", "label", "episode", "step")
    states = {name: np.concatenate([k[i] for k in kept]) for i, name in enumerate(fields)}
    length = np.bincount(states["episode"], minlength=len(seeds))
    collided = outcome[states["episode"]] == 1
    to_collision = np.where(collided, length[states["episode"]] - 1 - states["step"], -1).astype(np.int16)
    return states | {"to_collision": to_collision, "outcome": outcome}


# --- training --------------------------------------------------------------------------------------


def train_round(actor: Actor | PairwiseActor, optimizer: torch.optim.Optimizer, cars: Cars, label: torch.Tensor,
                weight: torch.Tensor, config: DistilConfig, round_: int, layout: Layout) -> float:
    """``config.updates`` Adam steps on uniform batches of the aggregate (the states ``cars``, their
    observations computed batch by batch); the last batch's loss."""
    generator = torch.Generator().manual_seed(config.seed * 1_000_003 + round_)
    loss = torch.zeros(())
    for _ in range(config.updates):
        batch = torch.randint(0, len(label), (config.batch_size,), generator=generator)
        rows = batch.numpy()
        obs = torch.as_tensor(observation(layout, Cars(*(f[rows] for f in cars)), config.observes_features))
        loss = bc_loss(actor.logits(obs), label[batch], weight[batch])
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    return float(loss.detach())


# --- the rounds ------------------------------------------------------------------------------------


def _save_states(path: Path, states: dict[str, np.ndarray]) -> None:
    data = io.BytesIO()
    np.savez_compressed(data, **states)
    write_bytes_atomic(path, data.getvalue(), parents=True)


def relabelled(states: dict[str, np.ndarray], config: DistilConfig, layout: Layout,
               chunk: int = 8192) -> dict[str, np.ndarray]:
    """Another run's visited ``states`` with this run's expert's labels (``config.reuse``)."""
    expert = labeller(config, layout)
    cars = Cars(*(states[f] for f in ("position", "speed", "present", "finished")))
    label = [expert(Cars(*(f[i:i + chunk] for f in cars))) for i in range(0, len(cars.position), chunk)]
    return states | {"label": np.concatenate(label).astype(np.float32)}


def _reused(config: DistilConfig, r: int) -> Path | None:
    """``config.reuse``'s states of round ``r``, where that run has them."""
    path = None if config.reuse is None else Path(config.reuse) / f"round-{r:03d}" / "states.npz"
    return path if path is not None and path.exists() else None


EXPERT_FIELDS = ("rule", "margin", "buffer", "scenario")
"""What a label depends on besides the state (:func:`labeller`)."""


def _check_reuse(config: DistilConfig) -> bool:
    """``config.reuse`` checked to be a run of the same distribution with visited states; whether it
    was labelled by this run's expert (:data:`EXPERT_FIELDS`), whose labels are then kept instead of
    recomputed (bit for bit this run's where ``config.labels_per_state``)."""
    source = Path(config.reuse)
    if _reused(config, 0) is None:
        raise ValueError(f"{source}: not a learn distil run with visited states (no round-000/states.npz)")
    try:
        theirs = json.loads((source / "config.json").read_text())
        scenario = theirs.get("scenario")
    except (OSError, ValueError, AttributeError) as e:
        raise ValueError(f"{source / 'config.json'}: unreadable ({e}); a learn distil run has one") from None
    if scenario != config.scenario:
        raise ValueError(f"{source}: a run of scenario {scenario or 'the paper'}'s, this one is of "
                         f"{config.scenario or 'the paper'}'s")
    return all(theirs.get(name) == getattr(config, name) for name in EXPERT_FIELDS)


def _labelled(path: Path, layout: Layout, config: DistilConfig) -> tuple[np.ndarray, ...]:
    """The states (position, speed, present, finished), labels and weights of the labelled car
    components of one round's ``states.npz`` (with ``config.symmetric``, those of every image under
    the car symmetries, the originals first). The states, not their observations: a few hundred
    bytes each instead of 4 per observation number (3 KB with the features); ``train_round``
    observes each batch."""
    states = np.load(path)
    cars = Cars(*(states[f] for f in ("position", "speed", "present", "finished")))
    label, near = states["label"], states["to_collision"]
    weight = (cars.present & ~cars.finished) * np.where(label < 0, config.brake_weight, 1.0)
    weight *= np.where((near >= 0) & (near < config.failure_steps), config.failure_weight, 1.0)[:, None]
    perms = car_symmetries(layout) if config.symmetric else (tuple(range(layout.n_cars)),)
    images = [tuple(permute_cars(cars, p)) + (permute_actions(label, p).astype(np.float32),
                                              permute_actions(weight, p).astype(np.float32)) for p in perms]
    return tuple(np.concatenate(a) for a in zip(*images, strict=True))


def _say(progress: bool, text: str) -> None:
    if progress:
        print(f"learn distil: {text}", file=sys.stderr, flush=True)


def run_rounds(out: Path, config: DistilConfig, progress: bool = True) -> dict[str, Any]:
    """Run (or continue) rounds 0 .. rounds - 1 in ``out``; the summary (also ``out/summary.json``)."""
    torch.set_num_threads(config.torch_threads)
    out = out.resolve()
    reopen_config(out, config.to_dict(), "rounds", "{out}: a distil run with other parameters ({fields}); rerun it"
                  " with its own (see its config.json) or use another --out",
                  lambda old: {name: _DEFAULTS[name] for name in ADDED} | old)
    layout = resolve_layout(config.scenario)
    keep_labels = config.reuse is not None and _check_reuse(config)
    start = None if config.start is None else _start_actor(config, layout)
    actor: Actor | PairwiseActor | None = None
    labelled: tuple[np.ndarray, ...] = ()
    """The (states, labels, weights) of rounds 0 .. ``labelled_rounds`` - 1 end to end, each round's
    computed once, when a round first trains (one copy: the tensors trained on share it)."""
    labelled_rounds = 0
    rows = []
    for r in range(config.rounds):
        began, here = time.process_time(), out / f"round-{r:03d}"
        if not (here / "states.npz").exists():
            source = _reused(config, r)
            if source is not None:
                states = dict(np.load(source))
                _save_states(here / "states.npz", states if keep_labels else relabelled(states, config, layout))
            else:
                seeds = [rollout_seed(config.seed, r, i) for i in range(config.episodes)]
                _save_states(here / "states.npz", collect(config, seeds, actor))
        if not (here / "train.pt").exists():
            for k in range(labelled_rounds, r + 1):
                new = _labelled(out / f"round-{k:03d}" / "states.npz", layout, config)
                labelled = tuple(np.concatenate(a) for a in zip(labelled, new, strict=True)) if labelled else new
            labelled_rounds = r + 1
            cars, (label, weight) = Cars(*labelled[:4]), (torch.as_tensor(a) for a in labelled[4:])
            if actor is None:  # round 0: a fresh network, normalised by round 0's observations, or the start's
                torch.manual_seed(config.seed)
                if start is not None:
                    actor = start
                elif config.network == "pairwise":
                    actor = PairwiseActor(layout, config.edge_hidden, config.head_hidden)
                else:
                    obs = observation(layout, cars, config.features)
                    std = np.maximum(obs.std(0), config.norm_min_std)
                    actor = Actor(obs.shape[1], layout.n_cars, config.hidden, Normalizer(obs.mean(0), std))
                    del obs
            optimizer = torch.optim.Adam(actor.parameters(), lr=config.learning_rate)
            if r > 0:
                optimizer.load_state_dict(torch.load(out / f"round-{r - 1:03d}" / "train.pt")["optimizer"])
            _say(progress, f"round {r}: training {config.updates} updates on {len(label)} states")
            loss = train_round(actor, optimizer, cars, label, weight, config, r, layout)
            save_torch_atomic(policy_state(actor, config.policy_config(), (r + 1) * config.updates),
                              here / POLICY_FILE)
            save_torch_atomic({"optimizer": optimizer.state_dict(), "loss": loss, "states": len(label)},
                              here / "train.pt")
        policy, _ = load_torch_policy(here)
        actor = policy.actor
        if not (here / "eval.json").exists():
            atomic_write_json(here / "eval.json", _evaluate(policy.act, config) | {
                "loss": torch.load(here / "train.pt")["loss"], "cpu_seconds": round(time.process_time() - began, 3),
                "outcomes": _outcomes(np.load(here / "states.npz")["outcome"])})
        row = {"round": r} | json.loads((here / "eval.json").read_text())
        _say(progress, f"round {r}: bare success {row['bare']['success_rate']:.3f}, collisions "
                       f"{row['bare']['collision_rate']:.3f}; shielded success {row['shield']['success_rate']:.3f}")
        rows.append(row)
    write_bytes_atomic(out / POLICY_FILE, (out / f"round-{config.rounds - 1:03d}" / POLICY_FILE).read_bytes())
    summary = {"out": str(out), "rounds": rows}
    atomic_write_json(out / "summary.json", summary)
    return summary


def _start_actor(config: DistilConfig, layout: Layout) -> Actor | PairwiseActor:
    """The network of ``config.start``, checked to be the one this run would train."""
    policy = NumpyPolicy(config.start)
    if config.network == "pairwise" or policy.network == "pairwise":
        theirs = (policy.network, policy.edge_hidden, policy.hidden, policy.obs_dim, policy.act_dim)
        ours = (config.network, config.edge_hidden, config.head_hidden, layout.obs_size, layout.n_cars)
        if theirs != ours:
            raise ValueError(f"{config.start}: a {policy.network} network of edge layers {list(theirs[1])}, head "
                             f"layers {list(theirs[2])}, {theirs[3]} inputs and {theirs[4]} outputs; this run trains a"
                             f" {ours[0]} network of {list(ours[1])}, {list(ours[2])}, {ours[3]} and {ours[4]}")
        return torch_actor(policy)
    obs_dim, n_cars, hidden = obs_size(layout, config.features), layout.n_cars, policy.hidden
    if (policy.obs_dim, policy.act_dim, hidden) != (obs_dim, n_cars, config.hidden):
        raise ValueError(f"{config.start}: a network of {policy.obs_dim} inputs, layers {list(hidden)} and "
                         f"{policy.act_dim} outputs; this run trains {obs_dim} inputs (features "
                         f"{'on' if config.features else 'off'}), layers {list(config.hidden)} and {n_cars} outputs")
    return torch_actor(policy)


def _outcomes(outcome: np.ndarray) -> dict[str, int]:
    return {name: int((outcome == k).sum()) for k, name in enumerate(("success", "collision", "stall"))}


def _evaluate(act, config: DistilConfig) -> dict[str, Any]:
    """The policy ``act`` (observations -> actions) bare and behind the shield on the evaluation states."""
    return {name: dataclasses.asdict(summarize(run_episodes(act, config.eval_seed, config.eval_episodes,
                                                            config.scenario, shield=shield,
                                                            features=config.observes_features)))
            for name, shield in (("bare", False), ("shield", True))}
