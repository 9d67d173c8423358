"""Does the live viewer (`wheelleg view` / `teleop`) hold real time on this machine?

Runs `balance_drive`'s first seconds through the viewer (`viz.viewer.watch`: the physics
stepped to the wall clock, a frame drawn at most every 1/60 s of wall time while the
loop keeps up, at least every 0.1 s whatever the load; chase camera, text) and,
interleaved,
through the bare run loop as fast as it goes (what the machine can do at all, without
a window). Reports, for the viewer, the real-time factor (robot time over wall time)
over each `--window` of wall time, p50 and p99 (the p99 the slowest windows: 1 is real
time, a little more the catching up after a stall), the whole block's factor, and the
frames drawn a second; for the bare loop its factor. Needs a display: on a headless
machine run it under Xvfb (software OpenGL):

    xvfb-run -a .venv/bin/python benchmarks/bench_viewer.py [--seconds 10] [--blocks 2]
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
from wheelleg.viz.viewer import Window, watch


def block(seconds: float, viewer: bool) -> tuple[float, np.ndarray, np.ndarray, int]:
    """Real-time factor over the block, and each cycle's wall [s] and robot time [s]
    stamps, and the frames handed to the window, over `seconds` of robot time."""
    loop = prepare(load_scenario("balance_drive"))
    wall: list[float] = []
    robot: list[float] = []

    def stamp(lp) -> None:
        wall.append(time.perf_counter())
        robot.append(lp.robot.time_s)

    windows = []

    def launch(*args, **kwargs):
        windows.append(Window(*args, **kwargs))
        return windows[-1]

    loop.after_step.append(stamp)
    cycles = round(seconds / loop.robot.dt_s)
    t0 = time.perf_counter()
    done = (watch(loop, cycles, keep_open=False, launch=launch) if viewer
            else loop.run(cycles))
    elapsed = time.perf_counter() - t0
    assert done == cycles
    frames = windows[0].frames if windows else 0
    return done * loop.robot.dt_s / elapsed, np.asarray(wall), np.asarray(robot), frames


def window_factors(wall: np.ndarray, robot: np.ndarray, window_s: float) -> np.ndarray:
    """Robot time over wall time in consecutive windows of `window_s` [s] of wall time."""
    edges = np.arange(wall[0], wall[-1], window_s)
    return np.diff(np.interp(edges, wall, robot)) / window_s


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0, help="robot time a block [s]")
    ap.add_argument("--blocks", type=int, default=2, help="blocks of each, interleaved")
    ap.add_argument("--window", type=float, default=0.5,
                    help="wall time over which a real-time factor is taken [s]")
    args = ap.parse_args()
    pooled = []
    for k in range(args.blocks):
        bare, _, _, _ = block(args.seconds, viewer=False)
        shown, wall, robot, frames = block(args.seconds, viewer=True)
        f = window_factors(wall, robot, args.window)
        pooled.append(f)
        print(f"block {k}: bare loop {bare:.2f}x real time; viewer {shown:.2f}x over the "
              f"block, per {args.window:g} s window p50 {np.percentile(f, 50):.2f}x, "
              f"p1 {np.percentile(f, 1):.2f}x, p99 {np.percentile(f, 99):.2f}x; "
              f"{frames / (wall[-1] - wall[0]):.0f} frames/s")
    f = np.concatenate(pooled)
    print(f"pooled over {f.size} windows: p50 {np.percentile(f, 50):.2f}x, "
          f"p1 {np.percentile(f, 1):.2f}x, p99 {np.percentile(f, 99):.2f}x real time")


if __name__ == "__main__":
    main()
    sys.stdout.flush()
    # GLFW's teardown at interpreter exit segfaults at times under Xvfb here.
    os._exit(0)
