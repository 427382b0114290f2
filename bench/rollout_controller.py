"""One-step rollout improvement of a shielded policy (Bertsekas' rollout algorithm) on a distribution.

At each decision the controller tries candidates — the policy's proposal, the proposal with one car
set to +1 or to -1 (car by car), and full throttle — each through the runtime shield
(``learn.mdp.shield.Shield``), and plays the first candidate from whose next state the shielded
policy itself finishes the episode within the steps left (the proposal when none or it does). For
a deterministic system this is never worse than the shielded policy from any state where the
policy's own continuation succeeds (the proposal is a candidate and wins ties). It is a measurement
of how much a one-step look-ahead over the policy adds (issue 24, point 4; docs/dagger.md), not a
shipped controller: one decision rolls the policy out once per candidate (milliseconds, against
the 1 ms target of a decision).

    python bench/rollout_controller.py models/policies/coordination.npz [--distribution coordination]
        [--episodes 200] [--seed 2000000]

Prints, on the states ``reset(seed=SEED + i)``: success of the shielded policy and of the rollout
controller, the discordant pairs and the exact McNemar p, and the CPU milliseconds per decision of
the controller (median, p99).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
from learn.algo.export import NumpyPolicy  # noqa: E402
from learn.algo.paired import mcnemar_exact  # noqa: E402
from learn.mdp.dynamics import Cars, Rewards, observe, on_road, step  # noqa: E402
from learn.mdp.env import LayeredTrafficEnv  # noqa: E402
from learn.mdp.layout import Layout, resolve_layout  # noqa: E402
from learn.mdp.shield import Shield  # noqa: E402


class Controllers:
    """The shielded policy and its one-step rollout improvement on one layout."""

    def __init__(self, policy: NumpyPolicy, layout: Layout) -> None:
        self.policy, self.layout, self.shield, self.rewards = policy, layout, Shield(layout), Rewards()

    def shielded(self, cars: Cars) -> np.ndarray:
        """The shielded policy's actions for a batch of states."""
        return self.shield.filter(cars, self.policy.act(observe(self.layout, cars)).astype(np.float32)).action

    def finishes(self, cars: Cars, steps_left: int) -> np.ndarray:
        """Per row: the shielded policy finishes every car within ``steps_left`` steps."""
        done = ~on_road(cars).any(-1)
        success = done.copy()
        for _ in range(steps_left):
            if done.all():
                break
            cars, _, terminated, ok, _ = step(self.layout, self.rewards, cars, self.shielded(cars))
            success |= ~done & ok
            done |= terminated
        return success

    def improved(self, cars: Cars, steps_taken: int) -> np.ndarray:
        """The rollout controller's action in one state (module docstring)."""
        n = self.layout.n_cars
        proposal = self.policy.act(observe(self.layout, Cars(*(a[None] for a in cars))))[0].astype(np.float32)
        candidates = [proposal]
        for i in range(n):
            for value in (1.0, -1.0):
                changed = proposal.copy()
                changed[i] = value
                candidates.append(changed)
        candidates.append(np.ones(n, np.float32))
        batch = Cars(*(np.repeat(a[None], len(candidates), 0) for a in cars))
        played = self.shield.filter(batch, np.stack(candidates)).action
        nxt, _, terminated, ok, _ = step(self.layout, self.rewards, batch, played)
        success = np.where(terminated, ok, self.finishes(nxt, self.layout.episode_steps - steps_taken - 1))
        return played[int(np.argmax(success))]


def episode(layout: Layout, seed: int, act, times: list[float] | None = None) -> bool:
    """Play ``act(cars, steps_taken)`` from ``reset(seed=seed)``; whether the episode succeeds."""
    env = LayeredTrafficEnv(layout)
    env.reset(seed=seed)
    while True:
        began = time.process_time()
        action = act(env.cars, env.steps)
        if times is not None:
            times.append(time.process_time() - began)
        _, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            return bool(info["success"])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("policy", type=Path)
    parser.add_argument("--distribution", default=None, help="default: the policy's own")
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--seed", type=int, default=2_000_000)
    args = parser.parse_args()
    policy = NumpyPolicy(args.policy)
    layout = resolve_layout(args.distribution or policy.meta.get("config", {}).get("scenario"))
    c = Controllers(policy, layout)
    seeds = [args.seed + i for i in range(args.episodes)]
    base = np.array([episode(layout, s, lambda cars, _: c.shielded(Cars(*(a[None] for a in cars)))[0])
                     for s in seeds])
    times: list[float] = []
    rollout = np.array([episode(layout, s, c.improved, times) for s in seeds])
    only_rollout, only_base = int((rollout & ~base).sum()), int((base & ~rollout).sum())
    ms = np.array(times) * 1000
    print(f"{args.policy} on {args.episodes} states from seed {args.seed}: shielded policy {base.mean():.1%}, "
          f"rollout controller {rollout.mean():.1%} (only the controller {only_rollout}, only the policy "
          f"{only_base}, exact McNemar p = {mcnemar_exact(only_rollout, only_base):.2g}); CPU ms per decision "
          f"{np.median(ms):.2f} median, {np.percentile(ms, 99):.2f} p99")


if __name__ == "__main__":
    main()
