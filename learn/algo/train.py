"""The training loop of section 6: TD3 from scratch or TD3BC on a buffer seeded with solver episodes.

One environment step, then one gradient step (TD3's update-to-data ratio of 1), for ``steps``
steps. A run directory holds

    config.json     the :class:`learn.algo.config.Config` of the run (TD3BC's options and the
                    observation features included: docs/learn.md)
    versions.json   library versions, git commit
    eval.csv        one row per evaluation of the deterministic policy
    tb/             TensorBoard events
    checkpoint.pt   everything needed to resume exactly (every ``checkpoint_seconds``, default 10
                    minutes, optionally every ``checkpoint_interval`` steps, and at the end)
    policy.pt       the actor alone (for eval, play, export)

The dataset and scenario paths in config.json are absolute (the command line resolves them), so a
run resumes from any working directory.

Exact resume. The checkpoint holds the networks, target networks, optimisers, the agent's torch
generator (target noise), the numpy generator (exploration noise, random actions, batch indices,
episode seeds), the online part of the buffer (the expert part is reloaded from the dataset and
checked against a digest), the counters, the evaluation rows, and the running episode as its
reset seed and the actions taken so far: the env is deterministic (appendix D), so replaying them
restores it. Training N steps, or N/2 then resuming to N, gives the same weights bit for bit on the
same device. Ctrl-C (or SIGTERM) finishes the current step, writes the checkpoint (atomically:
a temporary file and a rename) and exits with status 130; a second Ctrl-C aborts at once, leaving
the previous checkpoint intact.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import io
import json
import pickle
import platform
import signal
import struct
import subprocess
import sys
import threading
import time
from collections import deque
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

import learn  # noqa: F401  (registers LayeredTraffic-v0)
from learn.algo.buffer import ReplayBuffer
from learn.algo.config import ALGORITHMS, BC_ON, Config
from learn.algo.evaluate import run_episodes, summarize
from learn.algo.policy import POLICY_FILE, policy_state
from learn.algo.td3 import TD3
from learn.data.dataset_format import DatasetError, Transitions, atomic_write_json, check_output, load_dataset
from learn.mdp import features as car_features
from learn.mdp.rollout import rollout
from learn.mdp.wrappers import wrapped
from swa.console import (
    HelpFormatter,
    Progress,
    nonnegative_int,
    open_fraction,
    positive_int,
    positive_seconds,
    seed_number,
    write_bytes_atomic,
)

CHECKPOINT_FILE = "checkpoint.pt"
LOG_INTERVAL = 1000
"""Steps between TensorBoard points of the losses and training episodes."""
CSV_FIELDS = ("step", "episodes", "success_rate", "success_low", "success_high", "collision_rate", "mean_return",
              "mean_length", "train_success_rate", "seconds")


class Trainer:
    """The state of one run; :meth:`train` advances it, :meth:`save` and :meth:`resume` persist it."""

    def __init__(self, config: Config, out: Path) -> None:
        self.config, self.out = config, out
        torch.set_num_threads(config.torch_threads)
        torch.manual_seed(config.seed)
        self.rng = np.random.default_rng(config.seed)
        self.env = wrapped(gym.make("LayeredTraffic-v0", scenario=config.scenario), features=config.features)
        """The env the policy observes (with the config's features); the replay of a resumed episode steps it."""
        self.acting_env = wrapped(self.env, shield=config.shield)
        """The env the policy acts in: ``env``, behind the shield when ``config.shield``."""
        space = self.env.action_space
        if not (isinstance(space, gym.spaces.Box) and np.all(space.low == -1) and np.all(space.high == 1)):
            raise ValueError(f"the actor's tanh output is [-1, 1]; the env's action space is {space}")
        obs_dim, act_dim = self.env.observation_space.shape[0], space.shape[0]
        layout = self.env.unwrapped.layout
        expert = load_dataset(config.dataset) if config.dataset else None
        if expert is not None and (expert.observations.shape[1], expert.actions.shape[1]) != (layout.obs_size,
                                                                                             act_dim):
            raise DatasetError(f"{config.dataset}: states/actions of size {expert.observations.shape[1]}/"
                               f"{expert.actions.shape[1]}, the env's are {layout.obs_size}/{act_dim}")
        if expert is None and config.expert_share is not None:
            raise ValueError("expert_share draws from the expert transitions: it needs a dataset")
        road = None if expert is None else _by_chunks(lambda o: car_features.road_mask(layout, o),
                                                       expert.observations)
        if expert is not None and config.features:
            expert = with_features(layout, expert)
        self.buffer = ReplayBuffer(obs_dim, act_dim, config.buffer_size, expert, config.keep_expert, road)
        stats = self.buffer.state_stats(config.norm_min_std) if config.normalize_states else None
        self.agent = TD3(obs_dim, act_dim, config, *(stats or (None, None)))
        self.act_dim = act_dim
        self.step = 0
        self.episodes = 0
        self.recent: deque[bool] = deque(maxlen=config.success_window)
        self.rows: list[dict] = []
        self.elapsed = 0.0
        self._stop = False
        self._new_episode()

    # --- one step ---------------------------------------------------------------------------

    def _new_episode(self) -> None:
        self.episode_seed = int(self.rng.integers(2**31))
        self.obs, info = self.env.reset(seed=self.episode_seed)
        self.episode_actions: list[np.ndarray] = []
        self.episode_return = 0.0
        self._play(info)

    def _play(self, info: dict) -> None:
        """Continue the running episode from ``self.obs`` (its ``info``), one transition per :meth:`_env_step`."""
        self.transitions = rollout(self.acting_env, self._action, self.obs, info)

    def _action(self, obs: np.ndarray) -> np.ndarray:
        """Uniform random before ``start_steps`` (empty buffer only), else clip(pi(s) + N(0, sigma), -1, 1)."""
        c = self.config
        if self.buffer.n_expert == 0 and self.step < c.start_steps:
            return self.rng.uniform(-1.0, 1.0, self.act_dim).astype(np.float32)
        noise = self.rng.normal(0.0, c.exploration_noise, self.act_dim)
        return np.clip(self.agent.act(obs) + noise, -1.0, 1.0).astype(np.float32)

    def _learning(self) -> bool:
        c = self.config
        return len(self.buffer) >= c.batch_size and (self.buffer.n_expert > 0 or self.step >= c.start_steps)

    def _env_step(self) -> bool | None:
        """Act (behind the shield with ``config.shield``) and store the transition the env played;
        the episode's success flag when it ended, else None."""
        t = next(self.transitions)
        self.buffer.add(t.obs, t.action, t.reward, t.next_obs, t.terminated, t.truncated, t.info["on_road"])
        self.episode_actions.append(t.action)
        self.episode_return += t.reward
        if t.terminated or t.truncated:
            self.episodes += 1
            self.recent.append(bool(t.next_info["success"]))
            self._new_episode()
            return bool(t.next_info["success"])
        self.obs = t.next_obs
        return None

    def _update(self) -> dict[str, torch.Tensor] | None:
        if not self._learning():
            return None
        c = self.config
        batch = self.buffer.sample(c.batch_size, self.rng, c.expert_share)
        keys = ["obs", "act", "reward", "next_obs", "terminated"]
        keys += ["road"] if c.bc_mask else []  # the options' extra arrays (docs/learn.md)
        keys += ["expert"] if c.bc_on == "expert" else []
        return self.agent.update({k: torch.as_tensor(batch[k], device=self.agent.device) for k in keys})

    # --- the loop ---------------------------------------------------------------------------

    def train(self, progress: bool = True) -> str:
        """Run up to ``config.steps``; "finished", or "interrupted" after Ctrl-C/SIGTERM (checkpoint saved)."""
        from torch.utils.tensorboard import SummaryWriter

        c = self.config
        self.out.mkdir(parents=True, exist_ok=True)
        write_bytes_atomic(self.out / "config.json", c.to_json().encode(), parents=True)
        atomic_write_json(self.out / "versions.json", versions())
        writer = SummaryWriter(str(self.out / "tb"), purge_step=self.step or None)
        handlers = self._install_signal_handlers()
        bar = Progress(f"learn train {c.algo} seed {c.seed}", total=c.steps, unit="steps", enabled=progress)
        started = session_start = time.perf_counter()
        next_checkpoint = time.monotonic() + c.checkpoint_seconds
        start_step = self.step
        try:
            while self.step < c.steps and not self._stop:
                ended = self._env_step()
                metrics = self._update()
                self.step += 1
                bar.update(self.step)
                if ended is not None:
                    writer.add_scalar("train/episode_success", float(ended), self.step)
                if metrics is not None and self.step % LOG_INTERVAL == 0:
                    for k, v in metrics.items():
                        writer.add_scalar(f"train/{k}", v.item(), self.step)
                    writer.add_scalar("train/success_rate", self.train_success_rate, self.step)
                if self.step % c.eval_interval == 0 or self.step == c.steps:
                    self.elapsed += time.perf_counter() - started
                    started = time.perf_counter()
                    self._evaluate(writer)
                    bar.update(note=f"train success {self.train_success_rate:.2f}, eval success "
                                    f"{self.rows[-1]['success_rate']:.2f}")
                by_steps = c.checkpoint_interval is not None and self.step % c.checkpoint_interval == 0
                if (by_steps or time.monotonic() >= next_checkpoint) and self.step < c.steps:
                    self.save()
                    next_checkpoint = time.monotonic() + c.checkpoint_seconds
        finally:
            self._restore_signal_handlers(handlers)
            bar.close()
        self.elapsed += time.perf_counter() - started
        self.save()
        writer.close()
        self.steps_per_second = (self.step - start_step) / max(time.perf_counter() - session_start, 1e-9)
        return "interrupted" if self.step < c.steps else "finished"

    @property
    def train_success_rate(self) -> float:
        return float(np.mean(self.recent)) if self.recent else 0.0

    def _evaluate(self, writer) -> None:
        c = self.config
        s = summarize(run_episodes(self.agent.act, c.eval_seed, c.eval_episodes, c.scenario, features=c.features,
                                   shield=c.shield))
        row = {"step": self.step, "episodes": self.episodes, "success_rate": s.success_rate,
               "success_low": s.success_low, "success_high": s.success_high, "collision_rate": s.collision_rate,
               "mean_return": s.mean_return, "mean_length": s.mean_length,
               "train_success_rate": self.train_success_rate, "seconds": round(self.elapsed, 3)}
        self.rows.append(row)
        for k in ("success_rate", "collision_rate", "mean_return", "mean_length"):
            writer.add_scalar(f"eval/{k}", row[k], self.step)
        text = io.StringIO()
        w = csv.DictWriter(text, fieldnames=CSV_FIELDS, lineterminator="\n")
        w.writeheader()
        w.writerows(self.rows)
        write_bytes_atomic(self.out / "eval.csv", text.getvalue().encode(), parents=True)

    def _install_signal_handlers(self):
        if threading.current_thread() is not threading.main_thread():
            return None

        def request_stop(signum, frame):
            if self._stop:
                raise KeyboardInterrupt
            self._stop = True

        return {s: signal.signal(s, request_stop) for s in (signal.SIGINT, signal.SIGTERM)}

    @staticmethod
    def _restore_signal_handlers(handlers) -> None:
        for s, h in (handlers or {}).items():
            signal.signal(s, h)

    # --- persistence ------------------------------------------------------------------------

    def save(self) -> None:
        """Write ``checkpoint.pt`` then ``policy.pt``, each atomically."""
        buffer = self.buffer.state_dict()
        buffer["online"] = {k: torch.from_numpy(v) for k, v in buffer["online"].items()}
        actions = np.array(self.episode_actions, dtype=np.float32).reshape(-1, self.act_dim)
        state = {"config": self.config.to_dict(), "step": self.step, "episodes": self.episodes,
                 "agent": self.agent.state_dict(), "buffer": buffer, "rng": self.rng.bit_generator.state,
                 "episode": {"seed": self.episode_seed, "actions": torch.from_numpy(actions),
                             "obs": torch.from_numpy(np.asarray(self.obs)), "return": self.episode_return},
                 "recent": list(self.recent), "rows": self.rows, "elapsed": self.elapsed}
        _atomic_torch_save(state, self.out / CHECKPOINT_FILE)
        _atomic_torch_save(policy_state(self.agent.actor, self.config, self.step), self.out / POLICY_FILE)

    @classmethod
    def resume(cls, out: Path, steps: int | None = None, device: str | None = None) -> Trainer:
        """The run of ``out/checkpoint.pt``, optionally with another total of steps or device."""
        path = out / CHECKPOINT_FILE
        try:
            state = torch.load(path, map_location="cpu", weights_only=True)
            config = Config.from_dict(state["config"])
        except (RuntimeError, EOFError, KeyError, TypeError, AttributeError, pickle.UnpicklingError,
                struct.error) as e:
            raise CheckpointError(f"{path}: not a readable checkpoint of `learn train` (truncated or corrupted?"
                                  f" {type(e).__name__}: {e})") from None
        config = config.replace(**{k: v for k, v in (("steps", steps), ("device", device)) if v is not None})
        if config.steps < state["step"]:
            raise ValueError(f"--steps {config.steps} is below the checkpoint's step {state['step']}")
        trainer = cls(config, out)
        try:
            trainer.agent.load_state_dict(state["agent"])
            buffer = dict(state["buffer"])
            buffer["online"] = {k: v.numpy() for k, v in buffer["online"].items()}
            trainer.buffer.load_state_dict(buffer)
            trainer.rng.bit_generator.state = state["rng"]
            trainer.step, trainer.episodes = int(state["step"]), int(state["episodes"])
            trainer.recent.extend(state["recent"])
            trainer.rows, trainer.elapsed = list(state["rows"]), float(state["elapsed"])
            episode = state["episode"]
        except (RuntimeError, KeyError, TypeError, ValueError, AttributeError) as e:
            raise CheckpointError(f"{path}: does not fit the run's config ({type(e).__name__}: {e})") from None
        trainer._replay_episode(episode)
        return trainer

    def _replay_episode(self, episode: dict) -> None:
        """Restore the running episode: reset with its seed and step its actions again."""
        self.episode_seed = int(episode["seed"])
        self.obs, info = self.env.reset(seed=self.episode_seed)
        self.episode_actions = []
        for action in episode["actions"].numpy():
            self.obs, _, terminated, truncated, info = self.env.step(action)
            self.episode_actions.append(action)
            if terminated or truncated:
                raise RuntimeError("replaying the running episode ended it early: the env is not deterministic")
        if not np.array_equal(self.obs, episode["obs"].numpy()):
            raise RuntimeError("replaying the running episode gave another state: the env is not deterministic")
        self.episode_return = float(episode["return"])
        self._play(info)


def with_features(layout, expert: Transitions) -> Transitions:
    """The dataset's transitions with the per-car features appended to both states (``Config.features``)."""
    return dataclasses.replace(expert, **{k: _by_chunks(lambda o: car_features.augment(layout, o), getattr(expert, k))
                                          for k in ("observations", "next_observations")})


def _by_chunks(function, rows: np.ndarray, chunk: int = 4096) -> np.ndarray:
    """``function`` of the rows of a large array, a chunk at a time (bounded temporary memory)."""
    return np.concatenate([function(rows[i:i + chunk]) for i in range(0, max(len(rows), 1), chunk)])


class CheckpointError(ValueError):
    """A checkpoint file that cannot be resumed; the message names it."""


def check_device(device: str) -> None:
    """Raise ValueError unless torch can run on ``device`` here (``cpu``, ``cuda``, ``cuda:1``, ...)."""
    try:
        kind = torch.device(device).type
    except (RuntimeError, ValueError):
        raise ValueError(f"--device {device}: not a torch device (expected cpu or cuda, e.g. cuda:0)") from None
    if kind == "cuda" and not torch.cuda.is_available():
        raise ValueError(f"--device {device}: no CUDA device is available (this torch: {torch.__version__})")
    if kind not in ("cpu", "cuda"):
        raise ValueError(f"--device {device}: expected cpu or cuda")


def _atomic_torch_save(obj, path: Path) -> None:
    data = io.BytesIO()
    torch.save(obj, data)
    write_bytes_atomic(path, data.getvalue(), parents=True)


def versions() -> dict[str, str]:
    import gymnasium

    root = Path(__file__).resolve().parents[2]
    try:
        commit = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True,
                                timeout=5).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=5).stdout.strip() != ""
    except (OSError, subprocess.SubprocessError):
        commit, dirty = "", False
    return {"python": platform.python_version(), "torch": torch.__version__, "numpy": np.__version__,
            "gymnasium": gymnasium.__version__, "platform": platform.platform(), "processor": platform.processor(),
            "git_commit": commit + ("+dirty" if dirty else "")}


# --- command line ---------------------------------------------------------------------------

_OVERRIDES = {"algo": "algo", "dataset": "dataset", "steps": "steps", "seed": "seed", "device": "device",
              "eval_interval": "eval_interval", "eval_episodes": "eval_episodes",
              "checkpoint_interval": "checkpoint_interval", "checkpoint_seconds": "checkpoint_seconds",
              "start_steps": "start_steps", "buffer_size": "buffer_size", "threads": "torch_threads",
              "bc_mask": "bc_mask", "bc_on": "bc_on", "expert_share": "expert_share", "features": "features",
              "shield": "shield"}


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("train", help="train TD3 or TD3BC (section 6, appendix E)", formatter_class=HelpFormatter,
                              description="Train TD3 (from scratch) or TD3BC (buffer seeded with --dataset). "
                              "Defaults not shown come from learn.algo.config.Config (or --config).")
    p.add_argument("--algo", choices=ALGORITHMS, help=f"default {Config.algo}")
    p.add_argument("--dataset", metavar="DIR", help="solver episodes (docs/dataset-format.md) to seed the buffer")
    p.add_argument("--steps", type=positive_int,
                   help="total environment steps of the run: required for a new run unless --config sets it"
                        " (the paper: 3000000)")
    p.add_argument("--seed", type=seed_number, help=f"default {Config.seed}")
    p.add_argument("--out", metavar="RUN", required=True, help="run directory")
    p.add_argument("--device", help=f"cpu or cuda (default {Config.device})")
    p.add_argument("--resume", action="store_true", help="continue the run in --out from its checkpoint")
    p.add_argument("--config", metavar="FILE", help="JSON object of Config fields (overridden by the flags)")
    defaults = {"eval-interval": Config.eval_interval, "eval-episodes": Config.eval_episodes,
                "checkpoint-interval": "none (by time only)", "start-steps": Config.start_steps,
                "buffer-size": Config.buffer_size, "threads": Config.torch_threads}
    for flag, default in defaults.items():
        p.add_argument(f"--{flag}", type=nonnegative_int if flag == "start-steps" else positive_int,
                       help=f"default {default}")
    p.add_argument("--checkpoint-seconds", type=positive_seconds,
                   help=f"seconds between checkpoints (default {Config.checkpoint_seconds:g}; one at the end too)")
    p.add_argument("--bc-mask", action="store_true", default=None,
                   help="TD3BC: behaviour cloning over the cars on the road only (docs/learn.md)")
    p.add_argument("--bc-on", choices=BC_ON, help="TD3BC: BC and lambda over all samples (the paper) or the expert"
                                                  " ones only")
    p.add_argument("--expert-share", type=open_fraction, metavar="F",
                   help="draw the fraction F in (0, 1) of every batch from the dataset (default: uniform)")
    p.add_argument("--features", action="store_true", default=None,
                   help="observations with per-car features (learn.mdp.features: 765 numbers, not 720)")
    p.add_argument("--shield", action="store_true", default=None,
                   help="train behind the runtime shield: the env executes, and the buffer stores, the shield's"
                        " decisions (docs/shield.md)")
    p.add_argument("--no-progress", action="store_true", help="no progress line")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    out = Path(args.out)
    flags = {field: getattr(args, name) for name, field in _OVERRIDES.items() if getattr(args, name) is not None}
    if getattr(args, "scenario", None):  # the global option of `learn --scenario YAML`
        flags["scenario"] = args.scenario
    for key in ("dataset", "scenario"):  # absolute, so that --resume works from any directory
        if key in flags:
            flags[key] = str(Path(flags[key]).resolve())
    try:
        if "device" in flags:
            check_device(flags["device"])
        check_output(out, directory=True)
        if args.resume:
            extra = sorted(set(flags) - {"steps", "device"}) + (["config"] if args.config else [])
            if extra:
                raise ValueError(f"--resume continues the saved config; it accepts --steps and --device, not "
                                 f"{', '.join(extra)}")
            if not (out / CHECKPOINT_FILE).is_file():
                raise ValueError(f"{out / CHECKPOINT_FILE}: no checkpoint to resume")
            trainer = Trainer.resume(out, flags.get("steps"), flags.get("device"))
        else:
            if (out / CHECKPOINT_FILE).exists():
                raise ValueError(f"{out} already holds a run; pass --resume to continue it or choose another --out")
            base = read_config_file(args.config) if args.config else {}
            if "steps" not in flags and "steps" not in base:
                raise ValueError("--steps N is required for a new run (the paper trains 3000000 steps, hours on"
                                 " a GPU; try --steps 20000 first)")
            config = Config.from_dict(base).replace(**flags)
            check_device(config.device)
            if config.algo == "td3bc" and not config.dataset:
                raise ValueError("--algo td3bc needs --dataset DIR (its buffer starts with the solver episodes)")
            trainer = Trainer(config, out)
    except (ValueError, OSError) as e:  # DatasetError and CheckpointError are ValueErrors
        print(f"learn train: error: {e}", file=sys.stderr)
        return 2
    status = trainer.train(progress=not args.no_progress)
    last = trainer.rows[-1] if trainer.rows else None
    result = f"eval success {last['success_rate']:.3f} at step {last['step']}" if last else "no evaluation yet"
    print(f"{status} at step {trainer.step} ({trainer.steps_per_second:.1f} steps/s); {result}; run in {out}")
    if status == "interrupted":
        print(f"resume with: learn train --resume --out {out}", file=sys.stderr)
        return 130
    return 0


def read_config_file(path: str) -> dict:
    """The Config fields of a --config file; relative dataset and scenario paths are taken from the
    current directory and stored absolute."""
    try:
        base = json.loads(Path(path).read_text())
    except json.JSONDecodeError as e:
        raise ValueError(f"{path}:{e.lineno}:{e.colno}: not JSON ({e.msg})") from None
    if not isinstance(base, dict):
        raise ValueError(f"{path}: expected a JSON object of Config fields")
    for key in ("dataset", "scenario"):
        if isinstance(base.get(key), str):
            base[key] = str(Path(base[key]).resolve())
    return base
