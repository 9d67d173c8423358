"""Every benchmark in one table: control cycle per mode, where a cycle's time goes,
gain update, QP solve, closed-loop real-time factor per built-in scenario (in process,
and as whole `wheelleg run` processes), campaign throughput, peak memory.

    .venv/bin/python benchmarks/run_all.py [--seconds 5] [--rounds 3] [--trials 16]
                                           [--workers 2] [--out runs]

Prints the table and writes it to OUT/benchmarks.md, with every number in
OUT/benchmarks.json. Five to six minutes on the project's 2-core machine, and the whole
processes of `--rounds` rounds (146 s simulated a round) on top. Timings are
p50/p99 over many samples and ratios, never single times; the load average is
recorded with them, since a busy machine stretches the tails.
"""

from __future__ import annotations

import os

# One BLAS thread, as in the control process; set before numpy is imported.
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import resource  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from collections import defaultdict  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402
from unittest import mock  # noqa: E402

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import quadprog  # noqa: E402

# The sibling scripts: run as a script, this folder is on sys.path.
from bench_breakdown import PARTS, breakdown  # noqa: E402
from bench_campaign import measure as campaign_benchmark  # noqa: E402
from bench_control_cycle import cycles  # noqa: E402
from bench_gain_update import sequence  # noqa: E402
from bench_sim_loop import raw_block  # noqa: E402
from bench_standup import QP_TARGET_US, standup_round  # noqa: E402
from wheelleg.control.lqr import GainSchedule, exact_gain  # noqa: E402
from wheelleg.eval.runner import prepare, run_scenario  # noqa: E402
from wheelleg.models.wheeled_inverted_pendulum import WipParams  # noqa: E402
from wheelleg.planning import crawl_path  # noqa: E402
from wheelleg.scenarios import builtin_names, load_scenario  # noqa: E402

CYCLE_SCENARIOS: dict[str, float | None] = {
    "balance_drive": None,
    "crawl_tunnel": None,
    "kneel": 10.0,
    "crawl_to_kneel": None,
    "kneel_to_crawl": None,
    "stand_recovery": 6.0,
}
"""Built-ins whose closed loop times the control cycle, and their window [s] (None:
the `--seconds` window). Kneeling runs whole: lowering takes its first 6.5 s, and the
fall, landing and hold that follow are the kneel controller's own work. The stand-up
runs to a second after its hand-over to balance."""
BREAKDOWN_SCENARIOS = ("balance_drive", "crawl_tunnel", "kneel")
"""Built-ins whose cycles are broken down into their parts (`bench_breakdown.py`)."""
PROCESS_SCENARIOS = ("balance_drive", "crawl_tunnel", "kneel", "mission")
"""Built-ins whose real-time factor is also counted as whole `wheelleg run` processes
(issue 19's figure: >= 15x on one core)."""
CYCLE_TARGET_US = 200.0
"""Control cycle p99 target of issue 6 [us]."""
QP_SCENARIOS = ("crawl_tunnel", "crawl_low")
"""Built-ins with a tunnel path: the crawl path's smoothing QP is solved for them."""
QP_REPEATS = 20
"""Times each path is planned for the QP's statistics."""
GAIN_REPEATS = 3
"""Times the gain-update sequence is run for the schedule's statistics (SciPy: once)."""


def percentiles(x: np.ndarray) -> dict[str, float]:
    """n, p50, p99, max and the tail ratio p99/p50 of samples `x` (their unit)."""
    p50, p99 = np.percentile(x, [50, 99])
    return {"n": int(x.size), "p50": float(p50), "p99": float(p99), "max": float(x.max()),
            "p99_over_p50": float(p99 / p50)}


def host_speed(steps: int = 5000) -> dict[str, float]:
    """Raw `mj_step` [us] of crawl_rest's model, no Python around it: the yardstick of
    how fast this host runs today (p50 23 us on the quietest day seen, 89 us on the
    slowest), against which the cycle times below are also given."""
    sim = prepare(load_scenario("crawl_rest")).robot
    return percentiles(raw_block(sim, steps) / 1e3)


def control_cycles(seconds: float, rounds: int) -> dict[str, Any]:
    """Supervisor `step` [us] per mode, pooled over the modes' scenarios and `rounds`
    passes through them. The host's noise comes and goes over minutes (the same code
    has given a round's p99 anywhere from 140 to 270 us from one minute to the next), so
    the pooled p99 is the figure and each round's p99 shows the spread around it."""
    pooled: dict[str, list[np.ndarray]] = defaultdict(list)
    per_round: dict[str, list[float]] = defaultdict(list)
    sources: dict[str, list[str]] = defaultdict(list)
    for _ in range(rounds):
        this_round: dict[str, list[np.ndarray]] = defaultdict(list)
        for name, window in CYCLE_SCENARIOS.items():
            for mode, t_us in cycles(name, window or seconds).items():
                this_round[mode].append(t_us)
                if name not in sources[mode]:
                    sources[mode].append(name)
        for mode, parts in this_round.items():
            pooled[mode] += parts
            per_round[mode].append(float(np.percentile(np.concatenate(parts), 99)))
    return {mode: {**percentiles(np.concatenate(parts)), "scenarios": sources[mode],
                   "p99_per_round": per_round[mode]}
            for mode, parts in pooled.items()}


def gain_update() -> dict[str, Any]:
    """`GainSchedule.update` [us] along a squat-to-stand, against SciPy's exact solve."""
    seq = sequence()
    schedule = GainSchedule()
    clock = time.perf_counter_ns
    ours = []
    for _ in range(GAIN_REPEATS):
        schedule.reset()
        schedule.update(*seq[0])  # the start-up exact solve, outside the loop
        for a in seq[1:]:
            t0 = clock()
            schedule.update(*a)
            ours.append((clock() - t0) / 1e3)
    exact, err = [], []
    schedule.reset()
    for a in seq:
        t0 = clock()
        K = exact_gain(WipParams.from_robot(*a))
        exact.append((clock() - t0) / 1e3)
        err.append(np.linalg.norm(schedule.update(*a) - K) / np.linalg.norm(K))
    ours_s, exact_s = percentiles(np.array(ours)), percentiles(np.array(exact))
    return {"schedule": ours_s, "scipy_exact": exact_s,
            "speedup_p50": exact_s["p50"] / ours_s["p50"],
            "speedup_p99": exact_s["p99"] / ours_s["p99"],
            "max_relative_error": float(max(err))}


def qp_solve() -> dict[str, Any]:
    """The crawl path's smoothing QP (`planning.crawl_path.smoothest_line`, quadprog), the
    stack's only QP: each quadprog call [us] timed inside a real path planning."""
    real = quadprog.solve_qp
    out: dict[str, Any] = {}
    for name in QP_SCENARIOS:
        scenario = load_scenario(name)
        times: list[float] = []
        sizes: list[tuple[int, int]] = []

        def timed(G, a, C, d, meq=0, times=times, sizes=sizes):
            t0 = time.perf_counter_ns()
            result = real(G, a, C, d, meq)
            times.append((time.perf_counter_ns() - t0) / 1e3)
            sizes.append((G.shape[0], C.shape[1]))
            return result

        with mock.patch.object(crawl_path.quadprog, "solve_qp", timed):
            for _ in range(QP_REPEATS):
                crawl_path.crawl_path(scenario)
        out[name] = {**percentiles(np.array(times)), "variables": sizes[0][0],
                     "constraints": sizes[0][1]}
    return out


def standup_qp(rounds: int) -> dict[str, Any]:
    """The stand-up QP (30)-(31) of `stand_recovery`, solved every cycle of its second
    stage: `StandupQp.solve` [us] and quadprog's call inside it [us], the rounds pooled."""
    parts = [standup_round()[:2] for _ in range(rounds)]
    return {"solve": percentiles(np.concatenate([p[0] for p in parts])),
            "quadprog": percentiles(np.concatenate([p[1] for p in parts]))}


def realtime_factors() -> dict[str, Any]:
    """Each built-in run whole through the runner (telemetry and metrics, no plots):
    simulated time over wall time [-]."""
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name in builtin_names():
            m = run_scenario(load_scenario(name), Path(tmp) / name, plots=False).metrics
            out[name] = {"sim_time_s": m["sim_time_s"], "wall_time_s": m["wall_time_s"],
                         "realtime_factor": m["realtime_factor"], "success": m["success"]}
    return out


def cycle_breakdowns(seconds: float) -> dict[str, Any]:
    """Per scenario of `BREAKDOWN_SCENARIOS`: each part's mean [us] and in raw steps of
    the same run, its share, p50 and p99 [us] (`bench_breakdown.breakdown`)."""
    out = {}
    for name in BREAKDOWN_SCENARIOS:
        r = breakdown(name, seconds)
        raw50 = float(np.percentile(r["raw_step_us"], 50))
        total = r["parts_us"]["cycle"].mean()
        flush = r["parts_us"]["telemetry_flush"].sum() / r["cycles"]
        parts = {}
        for part in PARTS:
            x = r["parts_us"][part]
            mean = x.sum() / r["cycles"] - (flush if part == "telemetry" else 0.0)
            parts[part] = {"mean_us": mean, "raw_steps": mean / raw50, "share": mean / total,
                           "p50_us": float(np.percentile(x, 50)),
                           "p99_us": float(np.percentile(x, 99))}
        out[name] = {"cycles": r["cycles"], "raw_step_p50_us": raw50,
                     "cycle_us": percentiles(r["parts_us"]["cycle"]), "parts": parts}
    return out


def process_realtime_factors(rounds: int) -> dict[str, Any]:
    """Each of `PROCESS_SCENARIOS` run `rounds` times as a whole `wheelleg run` process
    (no plots), scenarios interleaved: simulated time over the process's wall time,
    interpreter start-up and imports included [-]."""
    walls: dict[str, list[float]] = defaultdict(list)
    sim_time: dict[str, float] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(rounds):
            for name in PROCESS_SCENARIOS:
                out = Path(tmp) / name
                t0 = time.perf_counter()
                subprocess.run([sys.executable, "-m", "wheelleg", "run", name, "--no-plots",
                                "--out", str(out)], check=False, capture_output=True)
                walls[name].append(time.perf_counter() - t0)
                sim_time[name] = json.loads((out / "metrics.json").read_text())["sim_time_s"]
    return {name: {"sim_time_s": sim_time[name], "wall_time_s": percentiles(np.array(w)),
                   "realtime_factor_p50": sim_time[name] / float(np.percentile(w, 50)),
                   "realtime_factor_best": sim_time[name] / min(w)}
            for name, w in walls.items()}


def campaign(trials: int, workers: int) -> dict[str, Any]:
    """A default-randomization local campaign of crawl_rest (5 s simulated a trial),
    and the peak resident memory [MiB] of its largest worker (`bench_campaign`)."""
    return campaign_benchmark("crawl_rest", trials, workers)


def _rss_mib(who: int) -> float:
    return resource.getrusage(who).ru_maxrss / 1024.0  # Linux reports KiB


def rows(r: dict[str, Any]) -> list[tuple[str, str, str, str]]:
    """(benchmark, case, result, detail) lines of the table."""
    raw = r["host_mj_step_us"]
    out = [("host speed", "raw mj_step, crawl_rest",
            f"p50 {raw['p50']:.1f} us, p99 {raw['p99']:.1f} us",
            f"{raw['n']} steps; the yardstick of the cycle times in raw steps")]
    for mode, s in r["control_cycle_us"].items():
        ok = "ok" if s["p99"] <= CYCLE_TARGET_US else "OVER"
        out.append(("control cycle", mode, f"p50 {s['p50']:.0f} us, p99 {s['p99']:.0f} us",
                    f"{s['n']} cycles ({', '.join(s['scenarios'])}); p99/p50 "
                    f"{s['p99_over_p50']:.1f}; p99 {s['p99'] / raw['p50']:.1f} raw steps; "
                    f"max {s['max']:.0f} us; p99 of each of {len(s['p99_per_round'])} rounds "
                    f"{min(s['p99_per_round']):.0f}-{max(s['p99_per_round']):.0f} us; "
                    f"p99 <= {CYCLE_TARGET_US:.0f} us: {ok}"))
    for name, b in r["cycle_breakdown"].items():
        parts = b["parts"]
        out.append(("cycle breakdown", name,
                    f"p50 {b['cycle_us']['p50']:.0f} us, p99 {b['cycle_us']['p99']:.0f} us",
                    f"{b['cycles']} cycles, raw step {b['raw_step_p50_us']:.1f} us in the same "
                    "run; mean per part in raw steps (share): " + ", ".join(
                        f"{p} {s['raw_steps']:.2f} ({100 * s['share']:.0f}%)"
                        for p, s in parts.items())))
    g = r["gain_update_us"]
    out.append(("gain update", "GainSchedule.update",
                f"p50 {g['schedule']['p50']:.1f} us, p99 {g['schedule']['p99']:.1f} us",
                f"{g['schedule']['n']} updates, h 0.48 -> 0.72 m; SciPy exact p50 "
                f"{g['scipy_exact']['p50']:.0f} us, p99 {g['scipy_exact']['p99']:.0f} us: "
                f"{g['speedup_p50']:.0f}x / {g['speedup_p99']:.0f}x faster; max rel. error "
                f"{g['max_relative_error']:.1e}"))
    for name, q in r["qp_solve_us"].items():
        out.append(("QP solve", f"crawl path, {name}",
                    f"p50 {q['p50'] / 1e3:.2f} ms, p99 {q['p99'] / 1e3:.2f} ms",
                    f"quadprog, {q['variables']} variables, {q['constraints']} constraints, "
                    f"{q['n']} solves; once per path at start, not in the cycle"))
    sq = r["standup_qp_us"]
    ok = "ok" if sq["solve"]["p99"] <= QP_TARGET_US else "OVER"
    out.append(("QP solve", "stand-up (30)-(31), stand_recovery",
                f"p50 {sq['solve']['p50']:.0f} us, p99 {sq['solve']['p99']:.0f} us",
                f"{sq['solve']['n']} solves in the cycle, 9 variables; quadprog's call alone "
                f"p50 {sq['quadprog']['p50']:.0f} us, p99 {sq['quadprog']['p99']:.0f} us; "
                f"p99 <= {QP_TARGET_US:.0f} us: {ok}"))
    for name, s in r["realtime_factor"].items():
        out.append(("real-time factor", name, f"{s['realtime_factor']:.1f}x",
                    f"{s['sim_time_s']:.0f} s simulated in {s['wall_time_s']:.1f} s"
                    + ("" if s["success"] else "; expectations failed")))
    for name, s in r["process_realtime_factor"].items():
        w = s["wall_time_s"]
        out.append(("real-time factor, process", name, f"{s['realtime_factor_p50']:.1f}x",
                    f"whole `wheelleg run --no-plots`, {w['n']} runs: {s['sim_time_s']:.0f} s "
                    f"simulated in p50 {w['p50']:.1f} s (best {s['realtime_factor_best']:.1f}x); "
                    "target >= 15x"))
    c = r["campaign"]
    t = c["trial_wall_s"]
    out.append(("campaign", f"{c['scenario']}, {c['workers']} local workers",
                f"{c['trials_per_min']:.0f} trials/min",
                f"{c['trials']} trials in {c['wall_time_s']:.1f} s (one trial p50 "
                f"{t['p50']:.2f} s, {c['trial_raw_steps_per_cycle']:.1f} raw steps a cycle, "
                f"p99 {t['p99']:.2f} s; paid once {c['startup_s']:.0f} s); "
                f"200 trials ~ {c['minutes_for_200']:.1f} min"))
    out.append(("peak memory", "this process", f"{r['peak_rss_mib']:.0f} MiB",
                "max RSS, with every in-process run above"))
    w, d = c["largest_worker_peak_rss_mib"], c["driver_rss_at_start_mib"]
    out.append(("peak memory", "largest campaign worker",
                f"{w:.0f} MiB" if w > d else f"<= {d:.0f} MiB",
                f"max RSS of the pool's workers (the driver held {d:.0f} MiB when it "
                "started them)"))
    return out


def cpu_model() -> str:
    """The processor's name as Linux reports it (platform.processor() is often empty)."""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def markdown(r: dict[str, Any]) -> str:
    h = r["host"]
    lines = [f"Benchmarks, {h['cpus']} CPUs ({h['cpu']}), Python {h['python']}, "
             f"MuJoCo {h['mujoco']}; "
             f"load average {h['load_before'][0]:.1f} before, {h['load_after'][0]:.1f} after; "
             f"{r['wall_time_s']:.0f} s in all.", "",
             "| benchmark | case | result | detail |", "|---|---|---|---|"]
    lines += [f"| {a} | {b} | {c} | {d} |" for a, b, c, d in rows(r)]
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=5.0,
                    help="simulated window per scenario for the cycle timings [s]")
    ap.add_argument("--rounds", type=int, default=3,
                    help="passes through the cycle scenarios, interleaved and pooled")
    ap.add_argument("--trials", type=int, default=16, help="campaign trials")
    ap.add_argument("--workers", type=int, default=2, help="campaign workers")
    ap.add_argument("--out", type=Path, default=Path("runs"), help="folder for the results")
    args = ap.parse_args()
    t0 = time.perf_counter()
    host = {"cpus": os.cpu_count(), "cpu": cpu_model(), "python": platform.python_version(),
            "mujoco": mujoco.__version__, "load_before": os.getloadavg()}
    r: dict[str, Any] = {"host": host}
    # The campaign first, while this process is small (see `campaign`).
    r["campaign"] = campaign(args.trials, args.workers)
    r["host_mj_step_us"] = host_speed()
    r["control_cycle_us"] = control_cycles(args.seconds, args.rounds)
    r["cycle_breakdown"] = cycle_breakdowns(args.seconds)
    r["gain_update_us"] = gain_update()
    r["qp_solve_us"] = qp_solve()
    r["standup_qp_us"] = standup_qp(args.rounds)
    r["realtime_factor"] = realtime_factors()
    r["process_realtime_factor"] = process_realtime_factors(args.rounds)
    r["peak_rss_mib"] = _rss_mib(resource.RUSAGE_SELF)
    host["load_after"] = os.getloadavg()
    r["wall_time_s"] = time.perf_counter() - t0
    table = markdown(r)
    print(table, end="")
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "benchmarks.md").write_text(table, encoding="utf-8")
    (args.out / "benchmarks.json").write_text(json.dumps(r, indent=2) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
