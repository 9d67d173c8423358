"""The baseline through the Gymnasium environment against the run loop it reproduces.

Both drive the same episode (`wheelleg/Balance-v0`, one seed, its randomization drawn):
the environment stepped by `BaselinePolicy` (the observation flattened and read back,
ground truth read each cycle for the reward and termination, Gymnasium's wrappers), and
the run loop of `wheelleg run` on the episode's scenario (no telemetry). Blocks of the
two are interleaved so machine noise hits both alike; per-cycle times are reported as
p50/p99, and the ratio of means is the environment's cost.

    .venv/bin/python benchmarks/bench_env.py [--steps 2000] [--blocks 5] [--seed 0]
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse
import time

import gymnasium as gym
import numpy as np

from bench_sim_loop import loop_block
from wheelleg.envs import BaselinePolicy  # importing it registers the ids
from wheelleg.eval.runner import prepare


def env_block(env: gym.Env, policy: BaselinePolicy, obs: np.ndarray,
              n: int) -> tuple[np.ndarray, np.ndarray]:
    """Per-step times of `n` steps of the environment [ns], and the last observation."""
    out = np.empty(n)
    clock = time.perf_counter_ns
    for k in range(n):
        t0 = clock()
        obs, _, terminated, truncated, _ = env.step(policy(obs))
        out[k] = clock() - t0
        if terminated or truncated:
            raise SystemExit("the episode ended inside the benchmark: use fewer steps")
    return out, obs


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=2000, help="control cycles per block")
    ap.add_argument("--blocks", type=int, default=5, help="blocks of each (steps x blocks "
                                                          "at most the 20 s episode)")
    ap.add_argument("--seed", type=int, default=0, help="the episode's seed")
    args = ap.parse_args()
    env = gym.make("wheelleg/Balance-v0")
    policy = BaselinePolicy(env)
    obs, _ = env.reset(seed=args.seed)
    loop = prepare(env.unwrapped.scenario)
    env_ns, loop_ns = [], []
    for _ in range(args.blocks):
        times, obs = env_block(env, policy, obs, args.steps)
        env_ns.append(times)
        loop_ns.append(loop_block(loop, args.steps))
    env_us, loop_us = np.concatenate(env_ns) / 1e3, np.concatenate(loop_ns) / 1e3
    load = os.getloadavg()[0]
    print(f"wheelleg/Balance-v0 seed {args.seed}: {args.blocks} x {args.steps} cycles of "
          f"each, load average {load:.1f}")
    print(f"{'':34s} {'p50 us':>8s} {'p99 us':>8s} {'mean us':>8s} {'x real time':>11s}")
    for name, x in (("environment + BaselinePolicy", env_us), ("run loop (wheelleg run)", loop_us)):
        print(f"{name:34s} {np.percentile(x, 50):8.1f} {np.percentile(x, 99):8.1f} "
              f"{x.mean():8.1f} {1e3 / x.mean():11.2f}")
    print(f"environment over the run loop: x{env_us.mean() / loop_us.mean():.2f} (means), "
          f"x{np.percentile(env_us, 50) / np.percentile(loop_us, 50):.2f} (p50)")


if __name__ == "__main__":
    main()
