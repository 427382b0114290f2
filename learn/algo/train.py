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

import csv
import dataclasses
import io
import pickle
import platform
import signal
import struct
import subprocess
import threading
import time
from collections import deque
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

import learn  # noqa: F401  (registers LayeredTraffic-v0)
from learn.algo.buffer import ReplayBuffer
from learn.algo.config import ALGORITHMS, Config
from learn.algo.evaluate import run_episodes, summarize
from learn.algo.policy import POLICY_FILE, policy_state, save_torch_atomic
from learn.algo.td3 import TD3
from learn.data.dataset_format import DatasetError, Transitions, atomic_write_json, load_dataset
from learn.mdp import features as car_features
from learn.mdp.rollout import rollout
from learn.mdp.wrappers import wrapped
from swa.console import Progress, write_bytes_atomic

CHECKPOINT_FILE = "checkpoint.pt"
LOG_INTERVAL = 1000
"""Steps between TensorBoard points of the losses and training episodes."""
CSV_FIELDS = ("step", "episodes", "success_rate", "success_low", "success_high", "collision_rate", "mean_return",
              "mean_length", "train_success_rate", "seconds")


class Trainer:
    """The state of one run; :meth:`train` advances it, :meth:`save` and :meth:`resume` persist it."""

    def __init__(self, config: Config, out: Path) -> None:
        if config.algo not in ALGORITHMS:
            raise ValueError(f"algo {config.algo!r} is not trained by learn train (one of {', '.join(ALGORITHMS)})")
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
        save_torch_atomic(state, self.out / CHECKPOINT_FILE)
        save_torch_atomic(policy_state(self.agent.actor, self.config, self.step), self.out / POLICY_FILE)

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
