"""Campaign throughput and peak memory on this machine.

Runs one campaign of a single-mode scenario with the default randomization (default
crawl_rest: the crawling posture held for 5 s) and reports trials per minute, the
time a 200-trial campaign would take at that rate, what is paid once per campaign
(the driver's draws and scenario files, the workers' start: the campaign's wall less
its trials' share), and the peak resident memory of the driver and of the largest
worker process (local backend: the pool's workers are this process's children). The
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

import numpy as np

# The sibling scripts: run as a script, this folder is on sys.path.
from bench_sim_loop import raw_block
from wheelleg.eval.campaign import run_campaign
from wheelleg.eval.runner import prepare
from wheelleg.scenarios import load_scenario


def _peak_mib(who: int) -> float:
    return resource.getrusage(who).ru_maxrss / 1024.0  # Linux reports KiB


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="crawl_rest")
    ap.add_argument("--trials", type=int, default=20)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--backend", choices=("local", "ray"), default="local")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    scenario = load_scenario(args.scenario)
    host = prepare(load_scenario("crawl_rest")).robot
    raw = [raw_block(host, 5000) / 1e3]
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        result = run_campaign(scenario, args.trials, Path(tmp) / "campaign", seed=args.seed,
                              backend=args.backend, workers=args.workers, progress=False)
        wall = time.perf_counter() - t0
        trial_walls = [json.loads((d / "metrics.json").read_text())["wall_time_s"]
                       for d in sorted((Path(tmp) / "campaign" / "trials").iterdir())]
    raw.append(raw_block(host, 5000) / 1e3)
    raw50 = [float(np.percentile(r, 50)) for r in raw]
    s = result.summary
    per_min = 60.0 * args.trials / wall
    # 200 trials take what is paid once plus 200 mean trials shared by the workers.
    per_trial = float(np.mean(trial_walls)) / min(args.workers, args.trials)
    once = max(wall - args.trials * per_trial, 0.0)
    cycles = round(scenario.duration_s / host.dt_s)
    rows = [
        ("scenario", f"{args.scenario} ({scenario.duration_s:g} s simulated)"),
        ("backend, workers", f"{args.backend}, {args.workers}"),
        ("trials", f"{args.trials} ({s['success']['count']} succeeded)"),
        ("campaign wall time", f"{wall:.1f} s"),
        ("throughput", f"{per_min:.1f} trials/min"),
        ("one trial's run, p50 / max", f"{np.median(trial_walls):.2f} / "
                                       f"{max(trial_walls):.2f} s"),
        ("host raw mj_step p50, before / after", f"{raw50[0]:.1f} / {raw50[1]:.1f} us"),
        ("one trial's run p50 in raw steps a cycle",
         f"{np.median(trial_walls) / cycles / (1e-6 * np.mean(raw50)):.1f} "
         f"({cycles} cycles)"),
        ("paid once (draws, files, workers' start)", f"{once:.1f} s"),
        ("200 trials at this rate", f"{200 / per_min:.1f} min "
                                    f"({(once + 200 * per_trial) / 60:.1f} min with the "
                                    "once-paid part once)"),
        ("peak RSS, driver", f"{_peak_mib(resource.RUSAGE_SELF):.0f} MiB"),
        ("peak RSS, largest worker",
         f"{_peak_mib(resource.RUSAGE_CHILDREN):.0f} MiB" if args.backend == "local"
         else "n/a (Ray workers are not this process's children)"),
    ]
    width = max(len(k) for k, _ in rows)
    print(f"{'campaign benchmark':{width}s}  result")
    for key, value in rows:
        print(f"{key:{width}s}  {value}")


if __name__ == "__main__":
    main()
