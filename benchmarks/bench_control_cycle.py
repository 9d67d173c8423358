"""Control cycle cost per mode: the supervisor's `step` (estimator, mode controller,
schedule) timed inside the closed loop of a built-in scenario, and beside it the
estimator's own share (its `update`: the attitude filter, the pendulum state, the pose
and the prediction over the delay), timed in the same cycles.

    .venv/bin/python benchmarks/bench_control_cycle.py [SCENARIO ...] [--seconds S]

Prints p50/p99/max [us] per scenario and mode, the cycle's and the estimator's, and
the cycle's p50/p99 in raw `mj_step`s of the host measured in the same run (every
1000 cycles, 200 raw steps of a copy of the loop's state: this VM's speed changes 2x
from minute to minute).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse
import time
from collections import defaultdict

import mujoco
import numpy as np

from wheelleg.control.types import Observation
from wheelleg.eval.runner import prepare
from wheelleg.loop import RunLoop
from wheelleg.scenarios import load_scenario


def cycles(name: str, seconds: float, raw: list[float] | None = None
           ) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Per-mode cycle times and the estimator's share of them [us] over the first
    `seconds` of scenario `name`: the run loop's own timing of the supervisor, and the
    estimator's `update` timed inside it, by the mode whose controller ran; the host's
    raw `mj_step` samples [us] of the same run appended to `raw` when given."""
    scenario = load_scenario(name)
    loop = prepare(scenario)
    if raw is not None:
        sim, clock = loop.robot, time.perf_counter_ns
        scratch = mujoco.MjData(sim.model)

        def sample(_loop: RunLoop) -> None:
            if len(modes) % 1000 == 999:
                mujoco.mj_copyData(scratch, sim.model, sim.data)
                for _ in range(200):
                    t0 = clock()
                    mujoco.mj_step(sim.model, scratch)
                    raw.append((clock() - t0) / 1e3)

        loop.after_step.append(sample)
    estimator = loop.controller.estimator
    update = estimator.update
    spent: list[int] = []
    now = [0]

    def timed(observation: Observation) -> np.ndarray:  # wherever a controller calls it
        t0 = time.perf_counter_ns()
        x = update(observation)
        now[0] += time.perf_counter_ns() - t0
        return x

    def record(lp: RunLoop) -> None:
        modes.append(lp.controller.mode.value)
        spent.append(now[0])
        now[0] = 0

    estimator.update = timed
    modes: list[str] = []
    loop.after_command.append(record)
    loop.run(round(min(seconds, scenario.duration_s) / loop.robot.dt_s))
    out: dict[str, tuple[list[float], list[float]]] = defaultdict(lambda: ([], []))
    # The first cycle (loading or compiling the kernels) is set-up, not counted.
    for mode, ns, est in list(zip(modes, loop.cycle_ns, spent, strict=True))[1:]:
        out[mode][0].append(ns / 1e3)
        out[mode][1].append(est / 1e3)
    return {m: (np.asarray(c), np.asarray(e)) for m, (c, e) in out.items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenarios", nargs="*", default=["balance_drive", "standup_height"])
    ap.add_argument("--seconds", type=float, default=10.0, help="simulated time per scenario")
    args = ap.parse_args()
    print(f"{'':37s}{'cycle':^27s}  {'estimator':^27s}  {'cycle in raw steps':^18s}")
    print(f"{'scenario':18s} {'mode':10s} {'cycles':>7s} " + 2 * (
        f"{'p50 us':>8s} {'p99 us':>8s} {'max us':>8s}  ") + f"{'p50':>6s} {'p99':>6s}"
          f"  {'raw p50 us':>10s}")
    for name in args.scenarios:
        raw: list[float] = []
        for mode, times in cycles(name, args.seconds, raw).items():
            step = float(np.median(raw)) if raw else float("nan")
            print(f"{name:18s} {mode:10s} {len(times[0]):7d} " + "".join(
                f"{np.percentile(x, 50):8.1f} {np.percentile(x, 99):8.1f} {x.max():8.1f}  "
                for x in times) + f"{np.percentile(times[0], 50) / step:6.1f} "
                f"{np.percentile(times[0], 99) / step:6.1f}  {step:10.1f}")


if __name__ == "__main__":
    main()
