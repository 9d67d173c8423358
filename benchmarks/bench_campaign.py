"""Campaign throughput and peak memory on this machine.

Runs one campaign of a single-mode scenario with the default randomization (crawl_rest:
the crawling posture held for 5 s) and reports trials per minute, the time a 200-trial
campaign would take at that rate, and the peak resident memory of the driver and of the
largest worker process (local backend: the pool's workers are this process's children).

    .venv/bin/python benchmarks/bench_campaign.py [--trials 20] [--workers 2] [--backend local]
"""

from __future__ import annotations

import argparse
import json
import resource
import tempfile
import time
from pathlib import Path

import numpy as np

from wheelleg.eval.campaign import run_campaign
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
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        result = run_campaign(scenario, args.trials, Path(tmp) / "campaign", seed=args.seed,
                              backend=args.backend, workers=args.workers, progress=False)
        wall = time.perf_counter() - t0
        trial_walls = [json.loads((d / "metrics.json").read_text())["wall_time_s"]
                       for d in sorted((Path(tmp) / "campaign" / "trials").iterdir())]
    s = result.summary
    per_min = 60.0 * args.trials / wall
    rows = [
        ("scenario", f"{args.scenario} ({scenario.duration_s:g} s simulated)"),
        ("backend, workers", f"{args.backend}, {args.workers}"),
        ("trials", f"{args.trials} ({s['success']['count']} succeeded)"),
        ("campaign wall time", f"{wall:.1f} s"),
        ("throughput", f"{per_min:.1f} trials/min"),
        ("one trial's run, p50 / max", f"{np.median(trial_walls):.2f} / "
                                       f"{max(trial_walls):.2f} s"),
        ("200 trials at this rate", f"{200 / per_min:.1f} min"),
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
