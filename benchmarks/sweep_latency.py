"""The largest observation latency each mode passes its scenario's expectations at.

For each mode, its built-in scenario is run with the realistic sensors and the given
command latency, the observation latency rising by `--step` from `--start` until a run
fails its expectations (or `--max` is reached): passing is taken as monotonic in the
latency, and the largest latency passed before the first failure is the mode's figure
(a sweep that never fails says only that the mode passes at least that much).

    .venv/bin/python benchmarks/sweep_latency.py [--command-ms 2] [--start 0] [--step 5]
        [--max 40] [--modes balance,crawl,...] [--out runs/sweep_latency.csv]

Modes and their scenarios: balance (balance_drive: speed, the turn on the spot and
2 m/s), crawl (crawl_tunnel), kneel (kneel: lowering, the fall, the landing),
crawl_to_kneel and kneel_to_crawl (the motion library), stand (stand_recovery: the
lean, the lift-off, the QP's catch and the hand-over to balance), crawl_to_stand (the
same, chained after crawl->kneel, then a 2 m drive). Every trial goes through the
real run pipeline (`run_scenario`); a trial simulates 10-32 s, some 1-3 times that in
wall time on this machine. Prints the table and writes it as CSV.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import tempfile
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

from wheelleg.eval.runner import run_scenario
from wheelleg.scenarios import load_scenario
from wheelleg.scenarios.schema import MAX_LATENCY_MS, Scenario

MODES = {"balance": "balance_drive", "crawl": "crawl_tunnel", "kneel": "kneel",
         "crawl_to_kneel": "crawl_to_kneel", "kneel_to_crawl": "kneel_to_crawl",
         "stand": "stand_recovery", "crawl_to_stand": "crawl_to_stand"}
"""Each mode and the built-in scenario that judges it."""
FIELDS = ("mode", "scenario", "latency_ms", "command_latency_ms", "success", "failed")


def trial(name: str, latency_ms: int, command_ms: int, out: Path) -> dict:
    """One run of built-in `name` at the latencies [ms]: the row of the table."""
    base = load_scenario(name)
    data = base.model_dump(exclude={"name", "source"})
    data["sensors"] = {"model": "realistic", "latency_ms": latency_ms,
                       "command_latency_ms": command_ms}
    scenario = Scenario.model_validate({**data, "name": name})
    m = run_scenario(scenario, out, plots=False).metrics
    # The runner ends a run cleanly on SIGINT/SIGTERM: that run says nothing of the
    # latency, so the sweep stops rather than count it as a failure.
    for line in (out / "events.jsonl").read_text().splitlines():
        event = json.loads(line)
        if event["kind"] == "warning" and event["message"].startswith("stopped by"):
            raise SystemExit(f"{name} at {latency_ms} ms: {event['message']}; sweep ended")
    failed = [e["name"] for e in m["expectations"] if not e["ok"]]
    return {"scenario": name, "latency_ms": latency_ms, "command_latency_ms": command_ms,
            "success": bool(m["completed"] and m["success"]), "failed": " ".join(failed)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--command-ms", type=int, default=2, help="command latency [ms]")
    ap.add_argument("--start", type=int, default=0, help="first observation latency [ms]")
    ap.add_argument("--step", type=int, default=5, help="observation latency step [ms]")
    ap.add_argument("--max", type=int, default=40, help="highest latency tried [ms]")
    ap.add_argument("--modes", default=",".join(MODES), help="comma-separated modes")
    ap.add_argument("--out", type=Path, default=Path("runs/sweep_latency.csv"))
    args = ap.parse_args()
    top = min(args.max, MAX_LATENCY_MS)
    if not 0 <= args.start <= top or args.step < 1:
        ap.error(f"--start must be within 0 .. {top} ms and --step at least 1 ms")
    rows, largest, failed = [], {}, {}
    with tempfile.TemporaryDirectory() as tmp:
        for mode in args.modes.split(","):
            name = MODES[mode]
            largest[mode] = None
            failed[mode] = False
            for latency in range(args.start, top + 1, args.step):
                row = {"mode": mode, **trial(name, latency, args.command_ms,
                                              Path(tmp) / f"{name}-{latency}")}
                rows.append(row)
                print(" ".join(f"{row[k]}" for k in FIELDS), flush=True)
                if not row["success"]:
                    failed[mode] = True
                    break
                largest[mode] = latency
    args.out.parent.mkdir(parents=True, exist_ok=True)
    with args.out.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=FIELDS)
        writer.writeheader()
        writer.writerows(rows)
    print(f"\nlargest observation latency passed, {args.command_ms} ms command latency:")
    for mode, latency in largest.items():
        said = "none" if latency is None else f"{latency} ms"
        if latency is not None and not failed[mode]:
            said = f">= {latency} ms (no failure up to the sweep's end)"
        print(f"  {mode:15s} {MODES[mode]:15s} {said}")


if __name__ == "__main__":
    main()
