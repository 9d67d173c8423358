"""Where a control cycle's time goes: the run loop of a built-in (`wheelleg run`'s, with
its telemetry) with each part timed, against the raw `mj_step` of the same states.

    .venv/bin/python benchmarks/bench_breakdown.py [SCENARIO ...] [--seconds S]

Parts per cycle [us]: the sensors (`observe`), the operator, the controller (the
supervisor's `step`, as the run loop times it), the drive model (`Drives.torques`),
the rest of `apply`, the telemetry row (`capture`; the mean of its chunk flushes,
spread over the cycles, on a line of its own, its p50/p99 per flush), the physics
(`step`), and what the loop itself adds around them (hooks, timing). The first cycle
(loading the compiled kernels) is set-up, not counted. Every 1000 cycles the loop's
state is copied into a second `MjData` and stepped raw 200 times: the host's raw step
now, in that state, so that every part is also given in raw steps (this VM's speed
changes 2x from minute to minute; microseconds alone say little).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse
import tempfile
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from wheelleg.eval.runner import prepare
from wheelleg.eval.telemetry import TelemetryWriter
from wheelleg.scenarios import load_scenario

RAW_EVERY = 1000
"""Cycles between raw-step samples."""
RAW_STEPS = 200
"""Raw steps per sample, from a copy of the loop's state."""
PARTS = ("observe", "operator", "controller", "drives", "apply_rest", "telemetry",
         "telemetry_flush", "physics", "loop")
"""The parts of a cycle, in the loop's order."""


def _timed(times: list[int], f):
    clock = time.perf_counter_ns

    def wrapper(*args, **kwargs):
        t0 = clock()
        out = f(*args, **kwargs)
        times.append(clock() - t0)
        return out
    return wrapper


def breakdown(name: str, seconds: float) -> dict[str, Any]:
    """The first `seconds` of built-in `name` through the run loop, each part timed:
    {part: per-cycle samples [us]} (flushes: per flush), the cycle's whole time, and
    the raw step [us] of the states passed through."""
    scenario = load_scenario(name)
    loop = prepare(scenario)
    sim = loop.robot
    raw: list[int] = []
    t: dict[str, list[int]] = defaultdict(list)
    clock = time.perf_counter_ns
    scratch = mujoco.MjData(sim.model)
    with tempfile.TemporaryDirectory() as tmp:
        telemetry = TelemetryWriter(Path(tmp) / "telemetry.parquet", sim.truth())
        telemetry.flush = _timed(t["telemetry_flush"], telemetry.flush)
        sim.drives.torques = _timed(t["drives"], sim.drives.torques)
        sim.observe = _timed(t["observe"], sim.observe)
        sim.apply = _timed(t["apply"], sim.apply)
        sim.step = _timed(t["physics"], sim.step)
        loop.operator.at = _timed(t["operator"], loop.operator.at)
        loop.after_command.append(_timed(t["telemetry"], telemetry.capture))
        last = [clock()]

        def lap(_loop) -> None:
            now = clock()
            t["cycle"].append(now - last[0])
            if len(t["cycle"]) % RAW_EVERY == 0:
                mujoco.mj_copyData(scratch, sim.model, sim.data)
                for _ in range(RAW_STEPS):
                    t0 = clock()
                    mujoco.mj_step(sim.model, scratch)
                    raw.append(clock() - t0)
                now = clock()
            last[0] = now

        loop.after_step.append(lap)
        cycles = round(min(seconds, scenario.duration_s) / sim.dt_s)
        done = loop.run(cycles)
        telemetry.close()
    us = {k: np.asarray(v[1:], dtype=float) / 1e3 for k, v in t.items()
          if k != "telemetry_flush"}
    us["telemetry_flush"] = np.asarray(t["telemetry_flush"], dtype=float) / 1e3
    us["controller"] = loop.cycle_ns[1:] / 1e3
    us["apply_rest"] = us.pop("apply") - us["drives"]
    # The telemetry hook's samples include its chunk flushes; the loop is what is left.
    us["loop"] = us["cycle"] - sum(us[p] for p in PARTS if p not in ("loop",
                                                                     "telemetry_flush"))
    return {"cycles": done - 1, "parts_us": us, "raw_step_us": np.asarray(raw) / 1e3}


def table(name: str, r: dict[str, Any]) -> list[str]:
    """Lines of the breakdown of one scenario."""
    raw50 = float(np.percentile(r["raw_step_us"], 50))
    cycle = r["parts_us"]["cycle"]
    total = cycle.mean()
    lines = [f"{name}: {r['cycles']} cycles; raw mj_step p50 {raw50:.1f} us in the same "
             f"run; cycle p50 {np.percentile(cycle, 50):.1f} us "
             f"({np.percentile(cycle, 50) / raw50:.1f} raw steps), p99 "
             f"{np.percentile(cycle, 99):.1f} us ({np.percentile(cycle, 99) / raw50:.1f}); "
             f"loop rate {1e3 / total:.1f}x real time",
             f"  {'part':16s} {'mean us':>8s} {'share':>6s} {'p50 us':>8s} {'p99 us':>8s} "
             f"{'mean raw steps':>14s}"]
    flush = r["parts_us"]["telemetry_flush"].sum() / r["cycles"]
    for part in PARTS:
        x = r["parts_us"][part]
        mean = x.sum() / r["cycles"]
        if part == "telemetry":  # its row alone; the flushes have their own line
            mean -= flush
        lines.append(f"  {part:16s} {mean:8.1f} {100 * mean / total:5.1f}% "
                     f"{np.percentile(x, 50):8.1f} {np.percentile(x, 99):8.1f} "
                     f"{mean / raw50:14.2f}")
    return lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenarios", nargs="*", default=["balance_drive"])
    ap.add_argument("--seconds", type=float, default=10.0, help="simulated time per scenario")
    args = ap.parse_args()
    for name in args.scenarios:
        print("\n".join(table(name, breakdown(name, args.seconds))))


if __name__ == "__main__":
    main()
