"""``learn train``: TD3 or TD3BC, a new run or ``--resume`` (section 6, appendix E; docs/learn.md).

The flags override the fields of ``--config FILE`` (a JSON object of :class:`learn.algo.config.Config`
fields), which override the defaults; the dataset and scenario paths are stored absolute, so that
``--resume`` works from any directory.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from learn.algo.config import ALGORITHMS, BC_ON, Config
from learn.algo.train import CHECKPOINT_FILE, Trainer, check_device
from learn.data.dataset_format import check_output
from learn.mdp.distributions import absolute
from swa.cli_arguments import nonnegative_int, open_fraction, positive_int, positive_seconds, seed_number

_OVERRIDES = {"algo": "algo", "dataset": "dataset", "steps": "steps", "seed": "seed", "device": "device",
              "eval_interval": "eval_interval", "eval_episodes": "eval_episodes",
              "checkpoint_interval": "checkpoint_interval", "checkpoint_seconds": "checkpoint_seconds",
              "start_steps": "start_steps", "buffer_size": "buffer_size", "threads": "torch_threads",
              "bc_mask": "bc_mask", "bc_on": "bc_on", "expert_share": "expert_share", "features": "features",
              "shield": "shield"}


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.description = ("Train TD3 (from scratch) or TD3BC (buffer seeded with --dataset). Defaults not shown come from "
                     "learn.algo.config.Config (or --config).")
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


def run(args: argparse.Namespace) -> int:
    """``learn train``: 0 finished, 2 bad input, 130 interrupted (resume with --resume)."""
    out = Path(args.out)
    flags = {field: getattr(args, name) for name, field in _OVERRIDES.items() if getattr(args, name) is not None}
    if args.scenario:  # the global option of `learn --scenario YAML`
        flags["scenario"] = args.scenario
    if "dataset" in flags:  # absolute, so that --resume works from any directory
        flags["dataset"] = str(Path(flags["dataset"]).resolve())
    if "scenario" in flags:  # a YAML path absolute, a distribution's name as is
        flags["scenario"] = absolute(flags["scenario"])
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
    if isinstance(base.get("dataset"), str):
        base["dataset"] = str(Path(base["dataset"]).resolve())
    if isinstance(base.get("scenario"), str):
        base["scenario"] = absolute(base["scenario"])
    return base
