"""Raw MuJoCo step of the robot against the whole run loop without a controller.

The run loop here is `wheelleg run`'s (`wheelleg.loop.RunLoop`) around a controller
that does nothing: read the sensors into an Observation, send a Command through the
motor drivers, step the physics, log the telemetry row. Blocks of the two loops are
interleaved so machine noise hits both alike; per-step times are reported as p50/p99
and the ratio of means. With no torque both robots sink onto the floor within 0.3 s,
torso and forearms down: the loop's figures include classifying those unwanted contacts
every step, the case of a robot fallen early in a campaign trial.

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

from wheelleg.control.estimator import ESTIMATE_FIELDS
from wheelleg.control.types import Command, Mode, Observation, OperatorCommand
from wheelleg.eval.runner import prepare
from wheelleg.eval.telemetry import TelemetryWriter
from wheelleg.loop import RunLoop
from wheelleg.scenarios import load_scenario


class NoController:
    """Zero torque, and a supervisor's face for the telemetry (mode, estimate)."""

    mode = Mode.PASSIVE
    estimate = np.zeros(len(ESTIMATE_FIELDS))
    command = Command()

    def step(self, observation: Observation, command: OperatorCommand) -> Command:
        return self.command


class Still:
    """An operator who asks for nothing."""

    command = OperatorCommand()

    def at(self, t_s: float) -> OperatorCommand:
        return self.command


def raw_block(sim, n: int) -> np.ndarray:
    m, d = sim.model, sim.data
    out = np.empty(n)
    clock = time.perf_counter_ns
    for k in range(n):
        t0 = clock()
        mujoco.mj_step(m, d)
        out[k] = clock() - t0
    return out


def loop_block(loop: RunLoop, n: int) -> np.ndarray:
    """Per-cycle times of `n` cycles of the run loop [ns], by a hook closing each cycle."""
    out = np.empty(n)
    clock = time.perf_counter_ns
    last = [clock()]

    def lap(_loop: RunLoop) -> None:
        now = clock()
        out[len(laps)] = now - last[0]
        laps.append(None)
        last[0] = now

    laps: list[None] = []
    loop.after_step.append(lap)
    loop.run(n)
    loop.after_step.remove(lap)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="crawl_rest")
    ap.add_argument("--steps", type=int, default=5000, help="steps per block")
    ap.add_argument("--blocks", type=int, default=10, help="blocks of each loop")
    args = ap.parse_args()
    scenario = load_scenario(args.scenario)
    raw_sim = prepare(scenario).robot
    loop_sim = prepare(scenario).robot
    raw, loop = [], []
    with tempfile.TemporaryDirectory() as tmp:
        telemetry = TelemetryWriter(Path(tmp) / "telemetry.parquet", loop_sim.truth())
        run_loop = RunLoop(loop_sim, NoController(), Still(), loop_sim.events,
                           after_command=[telemetry.capture])
        for _ in range(args.blocks):
            raw.append(raw_block(raw_sim, args.steps))
            loop.append(loop_block(run_loop, args.steps))
        telemetry.close()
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
