"""Does the live viewer (`wheelleg view` / `teleop`) hold real time on this machine?

Runs `balance_drive`'s first seconds twice in one process, interleaved: through the
viewer (`viz.viewer.watch`: redraw every 1/60 s of robot time, chase camera, labels,
held to the robot's clock), and through the bare run loop as fast as it goes (what the
machine can do at all). Reports the real-time factor of each (robot time over wall
time; the viewer's is at most 1, `loop.Realtime` holds it back) and the wall time of a
control cycle, p50/p99, with the viewer. Needs a display: on a headless machine run it
under Xvfb (software OpenGL):

    xvfb-run -a .venv/bin/python benchmarks/bench_viewer.py [--seconds 5] [--blocks 2]
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse
import sys
import time

import numpy as np

from wheelleg.eval.runner import prepare
from wheelleg.scenarios import load_scenario
from wheelleg.viz.viewer import watch


def block(seconds: float, viewer: bool) -> tuple[float, np.ndarray]:
    """Real-time factor and each cycle's wall time [s] over `seconds` of robot time."""
    loop = prepare(load_scenario("balance_drive"))
    stamps: list[float] = []
    loop.after_step.append(lambda _lp: stamps.append(time.perf_counter()))
    cycles = round(seconds / loop.robot.dt_s)
    t0 = time.perf_counter()
    done = watch(loop, cycles, keep_open=False) if viewer else loop.run(cycles)
    wall = time.perf_counter() - t0
    assert done == cycles
    return done * loop.robot.dt_s / wall, np.diff(np.asarray([t0, *stamps]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=5.0, help="robot time a block [s]")
    ap.add_argument("--blocks", type=int, default=2, help="blocks of each, interleaved")
    args = ap.parse_args()
    for k in range(args.blocks):
        bare, _ = block(args.seconds, viewer=False)
        shown, steps = block(args.seconds, viewer=True)
        print(f"block {k}: bare loop {bare:.2f}x real time; viewer {shown:.2f}x real time, "
              f"cycle p50 {np.percentile(steps, 50) * 1e3:.2f} ms, "
              f"p99 {np.percentile(steps, 99) * 1e3:.2f} ms")


if __name__ == "__main__":
    main()
    sys.stdout.flush()
    # GLFW's teardown at interpreter exit segfaults at times under Xvfb here.
    os._exit(0)
