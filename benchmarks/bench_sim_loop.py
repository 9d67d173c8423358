"""Raw MuJoCo step of the robot against the whole run loop without a controller.

The run loop here is what `wheelleg run` does around the controller: read the
sensors into an Observation, send a Command through the motor drivers, step the
physics, log the telemetry row. Blocks of the two loops are interleaved so machine
noise hits both alike; per-step times are reported as p50/p99 and the ratio of means.
With no torque both robots sink onto the floor within 0.3 s, torso and forearms down:
the loop's figures include classifying those unwanted contacts every step, the case of
a robot fallen early in a campaign trial.

    .venv/bin/python benchmarks/bench_sim_loop.py [--steps 5000] [--blocks 10]
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np

from wheelleg.control.types import Command
from wheelleg.eval.runner import prepare
from wheelleg.eval.telemetry import TelemetryWriter
from wheelleg.scenarios import load_scenario


def raw_block(sim, n: int) -> np.ndarray:
    m, d = sim.model, sim.data
    out = np.empty(n)
    clock = time.perf_counter_ns
    for k in range(n):
        t0 = clock()
        mujoco.mj_step(m, d)
        out[k] = clock() - t0
    return out


def loop_block(sim, telemetry: TelemetryWriter, n: int) -> np.ndarray:
    cmd = Command()
    estimate = np.zeros(telemetry._est.shape[1])
    out = np.empty(n)
    clock = time.perf_counter_ns
    for k in range(n):
        t0 = clock()
        obs = sim.observe()
        sim.apply(cmd)
        sim.step()
        telemetry.capture(0, 0.0, 0.0, estimate)
        out[k] = clock() - t0
    del obs
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="crawl_rest")
    ap.add_argument("--steps", type=int, default=5000, help="steps per block")
    ap.add_argument("--blocks", type=int, default=10, help="blocks of each loop")
    args = ap.parse_args()
    scenario = load_scenario(args.scenario)
    raw_sim, _, _ = prepare(scenario)
    loop_sim, _, _ = prepare(scenario)
    raw, loop = [], []
    with tempfile.TemporaryDirectory() as tmp:
        telemetry = TelemetryWriter(Path(tmp) / "telemetry.parquet", loop_sim)
        for _ in range(args.blocks):
            raw.append(raw_block(raw_sim, args.steps))
            loop.append(loop_block(loop_sim, telemetry, args.steps))
        telemetry.flush()
    raw_us, loop_us = np.concatenate(raw) / 1e3, np.concatenate(loop) / 1e3
    print(f"scenario {args.scenario}: {args.blocks} x {args.steps} steps of each loop")
    print(f"{'loop':32s} {'p50 us':>8s} {'p99 us':>8s} {'mean us':>8s} {'steps/s':>9s}")
    for name, x in (("raw mj_step", raw_us), ("run loop (no controller)", loop_us)):
        print(f"{name:32s} {np.percentile(x, 50):8.1f} {np.percentile(x, 99):8.1f} "
              f"{x.mean():8.1f} {1e6 / x.mean():9.0f}")
    overhead = loop_us.mean() / raw_us.mean() - 1
    print(f"loop overhead over raw physics: {100 * overhead:.1f} % (means); "
          f"{100 * (np.percentile(loop_us, 50) / np.percentile(raw_us, 50) - 1):.1f} % (p50)")


if __name__ == "__main__":
    main()
