"""The run-loop benchmark (`bench_sim_loop.py`) of two checkouts, interleaved: "is this
change slower?" answered on one host at one time.

    .venv/bin/python benchmarks/bench_revisions.py BEFORE AFTER [--pairs 3]
        [--steps 5000] [--blocks 10] [--scenario crawl_rest] [--run SCENARIO ...]
        [--standup]

BEFORE and AFTER are checkout folders (e.g. `git worktree add /tmp/before REV`); each
runs its own `benchmarks/bench_sim_loop.py` on its own `src/`, in a fresh process, the
two alternating (before, after, after, before, ...) so that the host's drift hits both
alike. Per run: the run loop's p50 and p99 [us], and the raw `mj_step` p50 measured in
the same process, the yardstick of the host's speed then. Printed: each run, and per
pair the p50 ratio after / before, raw and in raw steps; the median pair is the figure.
With `--run`, each pair also times whole `wheelleg run SCENARIO --no-plots` processes of
each checkout (start-up, imports and set-up included): their real-time factor. With
`--standup`, each pair also runs each checkout's `bench_standup.py --rounds 1`: the
stand-up QP's solve p50 and p99, in us and in raw steps of that process, and their
ratios after / before.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

LINE = re.compile(r"^(raw mj_step|run loop \(no controller\))\s+([\d.]+)\s+([\d.]+)", re.M)
STANDUP = re.compile(r"^(\w+_us)\s+n\s+\d+\s+p50\s+([\d.]+)\s+p99\s+([\d.]+)", re.M)


def run(tree: Path, args: argparse.Namespace) -> dict[str, float]:
    """One `bench_sim_loop.py` of checkout `tree`: loop p50, p99 and raw p50 [us]."""
    env = {**os.environ, "PYTHONPATH": str(tree / "src"), "OPENBLAS_NUM_THREADS": "1",
           "OMP_NUM_THREADS": "1"}
    out = subprocess.run([sys.executable, "benchmarks/bench_sim_loop.py", "--scenario",
                          args.scenario, "--steps", str(args.steps), "--blocks",
                          str(args.blocks)], cwd=tree, env=env, check=True,
                         capture_output=True, text=True).stdout
    found = {name: (float(p50), float(p99)) for name, p50, p99 in LINE.findall(out)}
    loop = found["run loop (no controller)"]
    return {"p50": loop[0], "p99": loop[1], "raw_p50": found["raw mj_step"][0]}


def standup(tree: Path) -> dict[str, tuple[float, float]]:
    """One `bench_standup.py --rounds 1` of checkout `tree`: each figure's p50 and p99 [us]
    (`qp_solve_us`, `quadprog_call_us`, `host_mj_step_us`, ...)."""
    env = {**os.environ, "PYTHONPATH": str(tree / "src")}
    out = subprocess.run([sys.executable, "benchmarks/bench_standup.py", "--rounds", "1"],
                         cwd=tree, env=env, check=True, capture_output=True, text=True).stdout
    return {name: (float(p50), float(p99)) for name, p50, p99 in STANDUP.findall(out)}


def process(tree: Path, scenario: str, out: Path) -> float:
    """Wall time [s] of one whole `wheelleg run scenario --no-plots` of checkout `tree`."""
    env = {**os.environ, "PYTHONPATH": str(tree / "src")}
    t0 = time.perf_counter()
    # The console script: older checkouts have no `python -m wheelleg`.
    entry = "import sys; from wheelleg.cli import main; sys.exit(main())"
    subprocess.run([sys.executable, "-c", entry, "run", scenario, "--no-plots", "--out",
                    str(out)], cwd=tree, env=env, check=False, capture_output=True)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("before", type=Path)
    ap.add_argument("after", type=Path)
    ap.add_argument("--pairs", type=int, default=3)
    ap.add_argument("--scenario", default="crawl_rest")
    ap.add_argument("--steps", type=int, default=5000, help="steps per block")
    ap.add_argument("--blocks", type=int, default=10, help="blocks of each loop")
    ap.add_argument("--run", nargs="*", default=[], metavar="SCENARIO",
                    help="built-ins also run as whole processes in each pair")
    ap.add_argument("--standup", action="store_true",
                    help="also time the stand-up QP (bench_standup.py) in each pair")
    args = ap.parse_args()
    walls: dict[tuple[str, str], list[float]] = {}
    sim_s: dict[str, float] = {}
    ratios, step_ratios = [], []
    qp_ratios: dict[str, list[float]] = {"p50": [], "p99": [], "p50 steps": [], "p99 steps": []}
    print(f"{'pair':>4s} {'tree':6s} {'loop p50 us':>11s} {'p99 us':>8s} {'raw p50 us':>10s}")
    for k in range(args.pairs):
        order = ("before", "after") if k % 2 == 0 else ("after", "before")
        r = {}
        for which in order:
            r[which] = run(getattr(args, which), args)
            print(f"{k:4d} {which:6s} {r[which]['p50']:11.1f} {r[which]['p99']:8.1f} "
                  f"{r[which]['raw_p50']:10.1f}", flush=True)
            for name in args.run:
                with tempfile.TemporaryDirectory() as tmp:
                    wall = process(getattr(args, which), name, Path(tmp) / name)
                    metrics = json.loads((Path(tmp) / name / "metrics.json").read_text())
                sim_s[name] = metrics["sim_time_s"]
                walls.setdefault((name, which), []).append(wall)
                print(f"{k:4d} {which:6s} wheelleg run {name}: {wall:.1f} s, "
                      f"{sim_s[name] / wall:.1f}x real time", flush=True)
            if args.standup:
                r[which]["standup"] = q = standup(getattr(args, which))
                raw = q["host_mj_step_us"][0]
                (s50, s99), (c50, c99) = q["qp_solve_us"], q["quadprog_call_us"]
                floor = ("; its floor p50 {:.1f} p99 {:.1f} us".format(*q["quadprog_floor_us"])
                         if "quadprog_floor_us" in q else "")
                print(f"{k:4d} {which:6s} stand-up QP solve p50 {s50:.1f} p99 {s99:.1f} us "
                      f"({s50 / raw:.2f}, {s99 / raw:.2f} raw steps of {raw:.1f} us); "
                      f"quadprog's call p50 {c50:.1f} p99 {c99:.1f} us{floor}", flush=True)
        if args.standup:
            b, a = r["before"]["standup"], r["after"]["standup"]
            for j, p in enumerate(("p50", "p99")):
                ratio = a["qp_solve_us"][j] / b["qp_solve_us"][j]
                qp_ratios[p].append(ratio)
                qp_ratios[f"{p} steps"].append(ratio * b["host_mj_step_us"][0]
                                                / a["host_mj_step_us"][0])
        ratios.append(r["after"]["p50"] / r["before"]["p50"])
        step_ratios.append((r["after"]["p50"] / r["after"]["raw_p50"])
                           / (r["before"]["p50"] / r["before"]["raw_p50"]))
    print("p50 ratio after / before per pair: " + ", ".join(f"{x:.2f}" for x in ratios)
          + f"; median {np.median(ratios):.2f}x")
    print("in raw steps of the same run: " + ", ".join(f"{x:.2f}" for x in step_ratios)
          + f"; median {np.median(step_ratios):.2f}x")
    if args.standup:
        for p, x in qp_ratios.items():
            print(f"stand-up QP solve {p} ratio after / before per pair: "
                  + ", ".join(f"{y:.2f}" for y in x) + f"; median {np.median(x):.2f}x")
    for name in args.run:
        b, a = walls[(name, "before")], walls[(name, "after")]
        print(f"wheelleg run {name}: real-time factor p50 {sim_s[name] / np.median(b):.1f}x "
              f"before, {sim_s[name] / np.median(a):.1f}x after; wall time ratio after / "
              f"before per pair " + ", ".join(f"{y / x:.2f}" for x, y in zip(b, a, strict=True)))


if __name__ == "__main__":
    main()
