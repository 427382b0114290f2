"""Speed of the learning layer on one CPU thread (section 6: real time; appendix E's networks).

* decision latency: one observation -> one action, torch actor and the numpy runner (learn.algo.export);
* training throughput: TD3BC updates per second (batch 256, actor and critics 3 x 256, ReLU);
* the machine's matmul rate measured the same way (256 x 256 by 256 x 256, and the first layer's
  256 x 729 by 729 x 256), and the share of it one update achieves (its FLOPs counted from the shapes);
* ``torch.compile`` of the networks, when it compiles: whether it helps.

    python bench/learn_bench.py [--device cpu|cuda] [--seconds S] [--no-compile]

Not a test. Prints one JSON object.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")  # one core, numpy's BLAS included (before numpy loads)
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import torch  # noqa: E402

from learn.algo.config import Config  # noqa: E402
from learn.algo.export import NumpyPolicy, export_policy  # noqa: E402
from learn.algo.policy import POLICY_FILE, policy_state  # noqa: E402
from learn.algo.td3 import TD3  # noqa: E402

OBS, ACT, BATCH = 720, 9, 256


def timed(fn, seconds: float, warmup: int = 5) -> np.ndarray:
    """Per-call seconds of ``fn`` over about ``seconds``."""
    for _ in range(warmup):
        fn()
    times, end = [], time.perf_counter() + seconds
    while time.perf_counter() < end:
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return np.array(times)


def latency(agent: TD3, seconds: float) -> dict:
    obs = np.random.default_rng(0).random(OBS).astype(np.float32)
    with tempfile.TemporaryDirectory() as tmp:
        torch.save(policy_state(agent.actor.cpu(), agent.config, 0), Path(tmp) / POLICY_FILE)
        export_policy(Path(tmp), Path(tmp) / "policy.npz")
        runner = NumpyPolicy(Path(tmp) / "policy.npz")
    actor = agent.actor.cpu().eval()

    def torch_act():
        with torch.no_grad():
            actor(torch.from_numpy(obs)).numpy()

    out = {}
    for name, fn in (("torch", torch_act), ("numpy", lambda: runner.act(obs))):
        t = timed(fn, seconds)
        out[name] = {"median_us": round(1e6 * float(np.median(t)), 1),
                     "p99_us": round(1e6 * float(np.percentile(t, 99)), 1), "calls": len(t)}
    return out


def update_flops(hidden: tuple[int, ...]) -> float:
    """Multiply-add FLOPs (2 per MAC) of one TD3 update, amortising the delayed actor step (policy delay 2)."""
    def macs(sizes):
        return sum(a * b for a, b in zip(sizes[:-1], sizes[1:], strict=True))

    actor, q = macs([OBS, *hidden, ACT]), macs([OBS + ACT, *hidden, 1])
    forward = BATCH * 2
    target = forward * (actor + 2 * q)                 # pi'(s'), Q1'(s', a'), Q2'(s', a')
    critic = 3 * forward * 2 * q                       # Q1, Q2 forward + backward (~2x forward)
    actor_step = 3 * forward * (actor + q) / 2         # pi(s), Q1(s, pi(s)) forward + backward, every 2nd update
    return target + critic + actor_step


def throughput(device: str, seconds: float, compile_nets: bool) -> dict:
    config = Config(algo="td3bc", device=device)
    agent = TD3(OBS, ACT, config)
    if compile_nets:
        for name in ("actor", "critic", "actor_target", "critic_target"):
            setattr(agent, name, torch.compile(getattr(agent, name)))
    g = torch.Generator().manual_seed(0)
    batch = {"obs": torch.rand(BATCH, OBS, generator=g), "act": torch.rand(BATCH, ACT, generator=g) * 2 - 1,
             "reward": torch.rand(BATCH, generator=g), "next_obs": torch.rand(BATCH, OBS, generator=g),
             "terminated": torch.zeros(BATCH, dtype=torch.bool)}
    batch = {k: v.to(device) for k, v in batch.items()}

    def step():
        agent.update(batch)
        if device.startswith("cuda"):
            torch.cuda.synchronize()

    start = time.perf_counter()
    step()  # compilation happens here
    first = time.perf_counter() - start
    t = timed(step, seconds, warmup=10)
    rate = 1 / float(np.median(t))
    flops = update_flops(config.hidden)
    return {"updates_per_second": round(rate, 1), "first_update_seconds": round(first, 2),
            "gflop_per_update": round(flops / 1e9, 3), "achieved_gflops": round(rate * flops / 1e9, 1)}


def matmul_peak(device: str, seconds: float) -> dict:
    out = {}
    for name, (m, k, n) in {"256x256x256": (256, 256, 256), "256x729x256": (256, 729, 256)}.items():
        a, b = torch.rand(m, k, device=device), torch.rand(k, n, device=device)

        def mm(a=a, b=b):
            a @ b
            if device.startswith("cuda"):
                torch.cuda.synchronize()

        t = timed(mm, seconds / 2, warmup=20)
        out[name] = round(2 * m * k * n / float(np.median(t)) / 1e9, 1)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--seconds", type=float, default=5.0, help="measuring time of each item")
    parser.add_argument("--no-compile", action="store_true")
    args = parser.parse_args()
    torch.set_num_threads(1)
    torch.manual_seed(0)
    report = {"machine": {"processor": platform.processor() or platform.machine(), "cpus": os.cpu_count(),
                          "torch": torch.__version__, "torch_threads": torch.get_num_threads(), "device": args.device}}
    report["decision_latency"] = latency(TD3(OBS, ACT, Config()), args.seconds)
    report["matmul_gflops"] = matmul_peak(args.device, args.seconds)
    report["training"] = {"eager": throughput(args.device, args.seconds, False)}
    peak = max(report["matmul_gflops"].values())
    eager = report["training"]["eager"]
    eager["share_of_matmul_rate"] = round(eager["achieved_gflops"] / peak, 2)
    if not args.no_compile:
        try:
            report["training"]["compiled"] = throughput(args.device, args.seconds, True)
        except Exception as e:  # noqa: BLE001  (report why torch.compile did not work, whatever it raised)
            report["training"]["compiled"] = {"error": f"{type(e).__name__}: {str(e)[:300]}"}
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
