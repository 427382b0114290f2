"""What the runtime shield (learn.mdp.shield) costs: decision latency, and success / collisions / stalls.

    python bench/shield_bench.py [--policy POLICY.npz ...] [--episodes 200] [--latency-episodes 20]
        [--distribution NAME]

Policies: full throttle (scripted) and each exported ``--policy`` (``learn export``'s .npz, run by
``learn.algo.export.NumpyPolicy``). Latency: one decision of :class:`learn.mdp.shield.ShieldedPolicy`
(observation from the state, the numpy policy, the shield) timed with ``perf_counter`` on every
state of shielded episodes from ``reset(seed=TEST_SEED + i)``, i < ``--latency-episodes``, pinned to
one CPU core, BLAS on one thread; median, p90, p99 and max, also split into decisions the shield kept and
those it replaced. Outcomes: ``learn eval``'s rollout (``learn.algo.evaluate.run_episodes``) on
``--episodes`` held-out states without the shield, behind it without liveness (recoverable only) and
behind it. A shared machine makes timings noisy:
the load average is printed with them.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import time  # noqa: E402
from dataclasses import asdict  # noqa: E402

import numpy as np  # noqa: E402

from learn.algo.evaluate import TEST_SEED, run_episodes, summarize  # noqa: E402
from learn.algo.export import NumpyPolicy  # noqa: E402
from learn.mdp.env import LayeredTrafficEnv  # noqa: E402
from learn.mdp.layout import resolve_layout  # noqa: E402
from learn.mdp.rollout import rollout  # noqa: E402
from learn.mdp.shield import ShieldedPolicy  # noqa: E402
from learn.mdp.wrappers import wrapped  # noqa: E402


class FullThrottle:
    def __init__(self, n_cars: int) -> None:
        self.n_cars = n_cars

    def act(self, obs: np.ndarray) -> np.ndarray:
        return np.ones(np.shape(obs)[:-1] + (self.n_cars,), np.float32)


def features(policy) -> bool:
    """The policy reads the observation with the optional features (``NumpyPolicy.features``)."""
    return bool(getattr(policy, "features", False))


def latency(policy, episodes: int, scenario: str | None) -> dict:
    env = wrapped(LayeredTrafficEnv(scenario), features=features(policy))
    controller = ShieldedPolicy(policy, env.unwrapped.layout)
    times, overridden, bare = [], [], []

    def timed(obs: np.ndarray) -> np.ndarray:
        """The policy alone, then the controller's decision from the state (the one played), timed."""
        began = time.perf_counter()
        policy.act(obs)
        middle = time.perf_counter()
        decision = controller.decide(env.unwrapped.cars)
        times.append(time.perf_counter() - middle)
        bare.append(middle - began)
        overridden.append(bool(decision.overridden))
        return decision.action

    for i in range(episodes):
        for _ in rollout(env, timed, *env.reset(seed=TEST_SEED + i)):
            pass
    ms, kept = np.array(times) * 1e3, ~np.array(overridden, dtype=bool)

    def stats(x):
        return {"decisions": int(len(x)), "median_ms": float(np.median(x)),
                "p90_ms": float(np.percentile(x, 90)), "p99_ms": float(np.percentile(x, 99)),
                "max_ms": float(x.max())} if len(x) else None

    return {"all": stats(ms), "kept": stats(ms[kept]), "replaced": stats(ms[~kept]),
            "policy_alone": stats(np.array(bare) * 1e3)}


def outcomes(policy, episodes: int, scenario: str | None) -> dict:
    """Bare, behind the shield without liveness (recoverable only), behind the shield."""
    out = {}
    for name, shield, liveness in (("bare", False, True), ("shield_no_liveness", True, False), ("shield", True, True)):
        began = time.perf_counter()
        summary = summarize(run_episodes(policy.act, TEST_SEED, episodes, scenario, shield=shield,
                                         features=features(policy), liveness=liveness))
        out[name] = asdict(summary) | {"seconds": round(time.perf_counter() - began, 2)}
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--policy", action="append", default=[], help="an exported policy .npz (repeatable)")
    parser.add_argument("--episodes", type=int, default=200, help="held-out episodes of the outcomes (0: latency only)")
    parser.add_argument("--latency-episodes", type=int, default=20)
    parser.add_argument("--distribution", help="a distribution of learn.mdp.distributions (default: the paper's)")
    args = parser.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    n_cars = resolve_layout(args.distribution).n_cars
    policies = {"full throttle": FullThrottle(n_cars)} | {p: NumpyPolicy(p) for p in args.policy}
    report = {"machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, one used",
              "date": time.strftime("%Y-%m-%d"), "load_before": os.getloadavg(), "policies": {}}
    for name, policy in policies.items():
        report["policies"][name] = {"latency": latency(policy, args.latency_episodes, args.distribution),
                                    "outcomes": outcomes(policy, args.episodes, args.distribution)
                                    if args.episodes > 0 else None}
    report["load_after"] = os.getloadavg()
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
