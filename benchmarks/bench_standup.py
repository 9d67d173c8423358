"""Standing recovery's cost: the QP (30)-(31) solve and the stand-up control cycle, timed
inside the closed loop of `stand_recovery`.

    .venv/bin/python benchmarks/bench_standup.py [--rounds 3]

Prints, over the rounds pooled: each stand-up QP solve [us] (`StandupQp.solve`: the
cycle's entries written, quadprog's call and the check of the solution's equalities),
quadprog's call alone [us], the stand-up mode's control cycle (the supervisor's `step`)
[us], quadprog's floor [us] (its call on a problem of one variable and one constraint,
back to back: what any solve through its Python entry costs on this host), and the raw
`mj_step` [us]; all but the last also in those raw steps, the yardstick of
benchmarks/run_all.py.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse
import time
from unittest import mock

import numpy as np
import quadprog

from bench_sim_loop import raw_block
from wheelleg.control import standup_qp
from wheelleg.control.types import Mode
from wheelleg.eval.runner import prepare
from wheelleg.scenarios import load_scenario

QP_TARGET_US = 50.0
"""The stand-up QP's solve p99 target of issue 13 [us]."""
WINDOW_S = 6.0
"""Simulated time of `stand_recovery` timed [s]: the request at 0.5 s, the hand-over to
balance some 4.6 s later."""


def standup_round() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One stand-up through the run loop: solve times [us], quadprog's calls [us], the
    stand-up mode's cycles [us] (the loop's own timing of the supervisor)."""
    loop = prepare(load_scenario("stand_recovery"))
    calls: list[float] = []
    real = quadprog.solve_qp

    def timed(*args, **kwargs):
        t0 = time.perf_counter_ns()
        try:
            return real(*args, **kwargs)
        finally:
            calls.append((time.perf_counter_ns() - t0) / 1e3)

    modes: list[str] = []
    loop.after_command.append(lambda lp: modes.append(lp.controller.mode.value))
    with mock.patch.object(standup_qp.quadprog, "solve_qp", timed):
        loop.run(round(WINDOW_S / loop.robot.dt_s))
    standing_up = np.array(modes) == "standup"
    solves = np.asarray(loop.controller.controller(Mode.STANDUP).catch.solve_us)
    return solves, np.asarray(calls), loop.cycle_ns[standing_up] / 1e3


def quadprog_floor(n: int) -> np.ndarray:
    """`n` calls of quadprog on min x^2 / 2 subject to x >= 1, each timed [us]."""
    G, a, C, b = np.eye(1), np.zeros(1), np.ones((1, 1)), np.ones(1)
    out = np.empty(n)
    clock = time.perf_counter_ns
    for k in range(n):
        t0 = clock()
        quadprog.solve_qp(G, a, C, b)
        out[k] = clock() - t0
    return out / 1e3


def measure(rounds: int) -> dict[str, dict[str, float]]:
    """The five figures, each {n, p50, p99, max}, the rounds pooled."""
    parts = [standup_round() for _ in range(rounds)]
    floor = quadprog_floor(5000)
    raw = raw_block(prepare(load_scenario("crawl_rest")).robot, 5000) / 1e3

    def stats(x: np.ndarray) -> dict[str, float]:
        p50, p99 = np.percentile(x, [50, 99])
        return {"n": int(x.size), "p50": float(p50), "p99": float(p99), "max": float(x.max())}

    return {"qp_solve_us": stats(np.concatenate([p[0] for p in parts])),
            "quadprog_call_us": stats(np.concatenate([p[1] for p in parts])),
            "standup_cycle_us": stats(np.concatenate([p[2] for p in parts])),
            "quadprog_floor_us": stats(floor),
            "host_mj_step_us": stats(raw)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3, help="stand-ups timed, pooled")
    args = ap.parse_args()
    r = measure(args.rounds)
    raw = r["host_mj_step_us"]["p50"]
    for name, s in r.items():
        extra = ""
        if name != "host_mj_step_us":
            extra = f"  (p50 {s['p50'] / raw:.1f}, p99 {s['p99'] / raw:.1f} raw mj_steps)"
        if name == "qp_solve_us":
            ok = "ok" if s["p99"] <= QP_TARGET_US else "OVER"
            extra += f"  (p99 <= {QP_TARGET_US:.0f} us: {ok})"
        print(f"{name:18s} n {s['n']:6d}  p50 {s['p50']:7.1f}  p99 {s['p99']:7.1f}  "
              f"max {s['max']:8.1f}{extra}")
    print(f"load average {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
