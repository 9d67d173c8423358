"""Where a campaign trial's wall time goes, in one process as a local pool worker runs it.

    .venv/bin/python benchmarks/bench_trial.py [SCENARIO] [--trials 3] [--seed S]

The first `--trials` trials of a default-randomization campaign of SCENARIO (default
`kneel`) are drawn and their scenario files written as the driver does, then run one
after the other by the worker's own `run_trial` (plots off, telemetry written only by
a failing trial), with each part timed: the worker's imports (once a worker), the
driver's draw and scenario file, the run's set-up (the simulated robot: MJCF and
MuJoCo model; the start posture; the supervisor: Pinocchio model, tables, gain
schedule), the run loop's parts (sensors, operator, controller, bus and drives,
physics and contact watch, telemetry row, the loop itself), the telemetry's columns,
the metrics, and the files. The first trial also pays what a worker builds once
(numba's cached kernels loaded, the kneeling target solved): it is its own column.
The host's raw `mj_step` (crawl_rest's model, 5000 steps) is measured before the
trials, as the yardstick of the same run: this VM's speed changes from minute to
minute. Each part is wall time; the whole trial's CPU time too, which other jobs on
the cores stretch less.
"""

from __future__ import annotations

import os
import time

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"  # as in a campaign worker
_WALL0 = time.perf_counter()

import wheelleg.eval.campaign.workers as workers  # noqa: E402  (what a worker imports)

IMPORTS_S = time.perf_counter() - _WALL0

import argparse  # noqa: E402
import tempfile  # noqa: E402
from collections import defaultdict  # noqa: E402
from collections.abc import Callable  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402

# The sibling scripts: run as a script, this folder is on sys.path.
from bench_sim_loop import raw_block  # noqa: E402
from wheelleg.control import modes  # noqa: E402
from wheelleg.eval import runner  # noqa: E402
from wheelleg.eval.campaign.draw import make_trials, write_trial_scenario  # noqa: E402
from wheelleg.eval.campaign.spec import default_spec  # noqa: E402
from wheelleg.scenarios import load_scenario  # noqa: E402

SETUP = {"make_robot": "set-up: simulated robot (MJCF, MuJoCo model, sensors)",
         "start_posture": "set-up: start posture",
         "supervisor": "set-up: supervisor (Pinocchio, tables, gain schedule)",
         "Timeline": "set-up: operator timeline"}
"""runner's set-up functions, by name, and their rows."""
AFTER = {"generic_metrics": "metrics: generic", "drive_metrics": "metrics: drives",
         "scenario_metrics": "metrics: the scenario's", "scenario_yaml": "files: scenario.yaml",
         "_write_json": "files: metrics.json"}
"""runner's functions after the loop, and their rows."""
LOOP = {"observe": "loop: sensors (observe)", "apply": "loop: bus and drives (apply)",
        "step": "loop: physics and contact watch (step)"}
"""The robot's methods the loop calls, and their rows."""

Times = dict[str, float]


def _timed(times: Times, row: str, f: Callable) -> Callable:
    clock = time.perf_counter_ns

    def wrapper(*args, **kwargs):
        t0 = clock()
        try:
            return f(*args, **kwargs)
        finally:
            times[row] += (clock() - t0) * 1e-9
    return wrapper


def instrument(times: Times) -> None:
    """Every part of `run_trial` timed into `times` [s] (a wrapper costs some 0.2 us)."""
    for name, row in {**SETUP, **AFTER}.items():
        setattr(runner, name, _timed(times, row, getattr(runner, name)))
    writer = runner.TelemetryWriter
    # Inside the telemetry row but for the last: a chunk is derived as it fills.
    writer.flush = _timed(times, "loop: telemetry row, of it chunks derived", writer.flush)
    writer.columns = _timed(times, "telemetry: columns merged", writer.columns)
    writer.write = _timed(times, "files: telemetry (a failing trial)", writer.write)
    # Inside the loop's controller time: a mode's controller is built as it is entered.
    modes.ModeContext.controller = _timed(times, "loop: controller, of it mode controllers built",
                                          modes.ModeContext.controller)
    run = runner.RunLoop.run

    def timed_run(loop: runner.RunLoop, cycles: int) -> int:
        for name, row in LOOP.items():
            setattr(loop.robot, name, _timed(times, row, getattr(loop.robot, name)))
        loop.operator.at = _timed(times, "loop: operator", loop.operator.at)
        loop.controller.step = _timed(times, "loop: controller", loop.controller.step)
        loop.after_command = [_timed(times, "loop: telemetry row", h)
                              for h in loop.after_command]
        t0 = time.perf_counter()
        try:
            return run(loop, cycles)
        finally:
            times["loop: whole"] += time.perf_counter() - t0
    runner.RunLoop.run = timed_run


def measure(name: str, trials: int, seed: int | None) -> dict[str, Any]:
    """{"raw_step_us", "driver_s" per trial, "trials": [per-trial Times]}."""
    sim = runner.prepare(load_scenario("crawl_rest")).robot
    raw = raw_block(sim, 5000) / 1e3
    scenario = load_scenario(name)
    seed = scenario.seed if seed is None else seed
    t0 = time.perf_counter()
    drawn = make_trials(scenario, default_spec(), trials, seed)
    draw_s = (time.perf_counter() - t0) / trials
    out: list[Times] = []
    times: Times = defaultdict(float)
    instrument(times)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        dirs = [Path(tmp) / f"{t.index:04d}" for t in drawn]
        for t, d in zip(drawn, dirs, strict=True):
            write_trial_scenario(t, d, seed)
        file_s = (time.perf_counter() - t0) / trials
        for t, d in zip(drawn, dirs, strict=True):
            times.clear()
            t0, c0 = time.perf_counter(), time.process_time()
            metrics = workers.run_trial(t.scenario, d, keep_telemetry=False)
            times["whole trial"] = time.perf_counter() - t0
            times["whole trial, CPU"] = time.process_time() - c0
            times["success"] = float(metrics["success"])
            out.append(dict(times))
    return {"raw_step_us": raw, "draw_s": draw_s, "file_s": file_s, "trials": out}


def table(name: str, r: dict[str, Any]) -> list[str]:
    """The split, per part: the first trial's seconds, the later trials' mean and its
    share of their mean trial."""
    # A part one trial did not reach (a failing trial's telemetry file) took it 0 s.
    keys = list(dict.fromkeys(k for t in r["trials"] for k in t))
    for t in r["trials"]:
        for k in keys:
            t.setdefault(k, 0.0)
    first, rest = r["trials"][0], r["trials"][1:] or r["trials"][:1]
    whole = np.mean([t["whole trial"] for t in rest])
    loop_parts = [k for k in first if k.startswith("loop: ") and k != "loop: whole"
                  and ", of it " not in k]
    for t in r["trials"]:  # what the loop spends outside the parts timed
        t["loop: the loop itself"] = t["loop: whole"] - sum(t[k] for k in loop_parts)
    named = [k for k in first if not k.startswith("whole trial") and k not in ("success",
                                                                            "loop: whole")]
    for t in r["trials"]:
        # The run folder's preparation, the event log, the last chunk derived.
        t["rest of run_trial"] = t["whole trial"] - t["loop: whole"] - sum(
            t[k] for k in named if not k.startswith("loop: "))
    raw50 = float(np.percentile(r["raw_step_us"], 50))
    lines = [f"{name}: {len(r['trials'])} trials ({int(sum(t['success'] for t in r['trials']))}"
             f" succeeded); host raw mj_step p50 {raw50:.1f} us, p99 "
             f"{np.percentile(r['raw_step_us'], 99):.1f} us in this run",
             f"worker, once: imports {IMPORTS_S:.2f} s; driver, per trial: draw "
             f"{1e3 * r['draw_s']:.1f} ms, scenario file {1e3 * r['file_s']:.1f} ms",
             f"  {'part':56s} {'first s':>8s} {'later s':>8s} {'share':>6s}"]
    rows = [*sorted(k for k in first if not k.startswith("whole trial") and k != "success"),
            "whole trial", "whole trial, CPU"]
    for k in rows:
        later = float(np.mean([t[k] for t in rest]))
        lines.append(f"  {k:56s} {first[k]:8.3f} {later:8.3f} {100 * later / whole:5.1f}%")
    return lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", nargs="?", default="kneel")
    ap.add_argument("--trials", type=int, default=3)
    ap.add_argument("--seed", type=int, default=None, help="campaign seed (the scenario's)")
    args = ap.parse_args()
    print("\n".join(table(args.scenario, measure(args.scenario, args.trials, args.seed))))


if __name__ == "__main__":
    main()
