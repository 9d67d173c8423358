"""Campaign throughput and peak memory on this machine.

Runs one campaign of a single-mode scenario with the default randomization (default
crawl_rest: the crawling posture held for 5 s) and reports trials per minute, the
time a 200-trial campaign would take at that rate, what is paid once per campaign
(the driver's draws and scenario files, the workers' start, the report: the
campaign's wall less its trials' share), and the peak resident memory of the driver
and of the largest worker process (local backend: the pool's workers are this
process's children). `run_all.py` runs it on crawl_rest (`measure`). The
host's raw `mj_step` (crawl_rest's model, 5000 steps before the campaign and 5000
after) is the yardstick of the same run: a trial is also given in raw steps per
simulated cycle, which the host's speed from minute to minute moves less.

    .venv/bin/python benchmarks/bench_campaign.py [--scenario S] [--trials 20]
                                                  [--workers 2] [--backend local]
"""

from __future__ import annotations

import argparse
import json
import resource
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

# The sibling scripts: run as a script, this folder is on sys.path.
from bench_sim_loop import raw_block
from wheelleg.eval.campaign import run_campaign
from wheelleg.eval.runner import prepare
from wheelleg.scenarios import load_scenario


def _peak_mib(who: int) -> float:
    return resource.getrusage(who).ru_maxrss / 1024.0  # Linux reports KiB


def measure(name: str, trials: int, workers: int, backend: str = "local",
            seed: int = 0) -> dict[str, Any]:
    """A default-randomization campaign of built-in `name`: its throughput, what it
    pays once, one trial's run (its wall [s] and raw steps a cycle), the host's raw
    step [us] before and after, and the peak resident memory [MiB] of the driver and
    of the largest local worker."""
    scenario = load_scenario(name)
    host = prepare(load_scenario("crawl_rest")).robot
    # Linux starts a child's max RSS at its parent's RSS when it forks (before the
    # exec of spawn), so a worker's figure is its own only above the driver's now.
    driver_mib = _peak_mib(resource.RUSAGE_SELF)
    raw = [raw_block(host, 5000) / 1e3]
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        result = run_campaign(scenario, trials, Path(tmp) / "campaign", seed=seed,
                              backend=backend, workers=workers, progress=False)
        wall = time.perf_counter() - t0
        trial_walls = np.array([json.loads((d / "metrics.json").read_text())["wall_time_s"]
                                for d in (Path(tmp) / "campaign" / "trials").iterdir()])
    raw.append(raw_block(host, 5000) / 1e3)
    raw50 = [float(np.percentile(r, 50)) for r in raw]
    # Each worker's start-up (imports, first model) and the report are paid once per
    # campaign: 200 trials take that plus 200 mean trials shared by the workers.
    per_trial = float(trial_walls.mean()) / min(workers, trials)
    once = max(wall - trials * per_trial, 0.0)
    cycles = round(scenario.duration_s / host.dt_s)
    return {"scenario": name, "duration_s": scenario.duration_s, "backend": backend,
            "trials": trials, "workers": workers, "wall_time_s": wall,
            "trials_per_min": 60.0 * trials / wall, "startup_s": once,
            "minutes_for_200": (once + 200 * per_trial) / 60.0,
            "trial_wall_s": {"p50": float(np.median(trial_walls)),
                             "p99": float(np.percentile(trial_walls, 99)),
                             "max": float(trial_walls.max())},
            "raw_step_p50_us": raw50, "cycles": cycles,
            "trial_raw_steps_per_cycle": float(np.median(trial_walls)) / cycles
            / (1e-6 * float(np.mean(raw50))),
            "succeeded": result.summary["success"]["count"],
            "driver_rss_at_start_mib": driver_mib,
            "driver_peak_rss_mib": _peak_mib(resource.RUSAGE_SELF),
            "largest_worker_peak_rss_mib": _peak_mib(resource.RUSAGE_CHILDREN)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="crawl_rest")
    ap.add_argument("--trials", type=int, default=20)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--backend", choices=("local", "ray"), default="local")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    c = measure(args.scenario, args.trials, args.workers, args.backend, args.seed)
    t, raw = c["trial_wall_s"], c["raw_step_p50_us"]
    rows = [
        ("scenario", f"{c['scenario']} ({c['duration_s']:g} s simulated)"),
        ("backend, workers", f"{c['backend']}, {c['workers']}"),
        ("trials", f"{c['trials']} ({c['succeeded']} succeeded)"),
        ("campaign wall time", f"{c['wall_time_s']:.1f} s"),
        ("throughput", f"{c['trials_per_min']:.1f} trials/min"),
        ("one trial's run, p50 / max", f"{t['p50']:.2f} / {t['max']:.2f} s"),
        ("host raw mj_step p50, before / after", f"{raw[0]:.1f} / {raw[1]:.1f} us"),
        ("one trial's run p50 in raw steps a cycle",
         f"{c['trial_raw_steps_per_cycle']:.1f} ({c['cycles']} cycles)"),
        ("paid once (workers' start, report)", f"{c['startup_s']:.1f} s"),
        ("200 trials at this rate", f"{200 / c['trials_per_min']:.1f} min "
                                    f"({c['minutes_for_200']:.1f} min with the "
                                    "once-paid part once)"),
        ("peak RSS, driver", f"{c['driver_peak_rss_mib']:.0f} MiB"),
        ("peak RSS, largest worker",
         f"{c['largest_worker_peak_rss_mib']:.0f} MiB" if c["backend"] == "local"
         else "n/a (Ray workers are not this process's children)"),
    ]
    width = max(len(k) for k, _ in rows)
    print(f"{'campaign benchmark':{width}s}  result")
    for key, value in rows:
        print(f"{key:{width}s}  {value}")


if __name__ == "__main__":
    main()
