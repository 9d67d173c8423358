"""Whether a change left the runs' results exactly as they were: "the speed change
changed nothing", checked bit for bit.

    .venv/bin/python benchmarks/same_results.py BEFORE AFTER [--scenarios S ...]
        [--campaign SCENARIO:TRIALS] [--out DIR]

BEFORE and AFTER are checkout folders (e.g. `git worktree add /tmp/before REV`). Each
scenario runs whole as `wheelleg run S --no-plots` on each checkout's own `src/`, one
process after the other (a completed before-run under `--out` is reused: made once, it
serves many after-runs). Then every entry of `metrics.json` but the timings
(`TIMING`), every line of `events.jsonl` but the timings in it (the stand-up's QP
solve times) and every telemetry column (and its dtype) are compared exactly. With
`--campaign S:N`, a campaign of S (N trials, one worker, the default randomization)
runs on each checkout first and every entry of its `trials.parquet` but the timings is
compared: the trials' metrics. Printed per scenario: the largest absolute difference
over the telemetry (0 when identical) and what differs; the exit status is 1 when
anything does.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

SCENARIOS = ("balance_drive", "kneel", "standup_height", "crawl_tunnel")
"""One built-in per mode family: balancing, kneeling, standing up, crawling."""
TIMING = ("wall_time_s", "realtime_factor", "control_cycle_us")
"""Metrics of the host's speed, not of the run's behaviour."""


def timing(key: str) -> bool:
    """A metric that measures wall time (a timing of the host, in us or s of wall)."""
    return key in TIMING or key.endswith("_us") or "_us_" in key


def _untimed(line: str) -> str:
    """An event's line with the host's timings taken out (the stand-up's QP solve
    times: the `_us` entries of its data and the "76 us" of its message)."""
    event = json.loads(line)
    event["message"] = re.sub(r"\d+(\.\d+)? us\b", "_ us", event["message"])
    if isinstance(event.get("data"), dict):
        event["data"] = {k: v for k, v in event["data"].items() if not timing(k)}
    return json.dumps(event)


def _wheelleg(tree: Path, *args: str) -> None:
    """`wheelleg ARGS` on checkout `tree`'s own source."""
    env = {**os.environ, "PYTHONPATH": str(tree / "src")}
    entry = "import sys; from wheelleg.cli import main; sys.exit(main())"
    subprocess.run([sys.executable, "-c", entry, *args], cwd=tree, env=env, check=False,
                   capture_output=True)


def run(tree: Path, scenario: str, out: Path, reuse: bool) -> None:
    """`wheelleg run scenario --no-plots --out out` on checkout `tree` (`reuse`: unless
    a completed run is there)."""
    metrics = out / "metrics.json"
    if reuse and metrics.exists() and json.loads(metrics.read_text()).get("completed"):
        return
    _wheelleg(tree, "run", scenario, "--no-plots", "--out", str(out))


def run_campaign(tree: Path, scenario: str, trials: int, out: Path, reuse: bool) -> None:
    """`wheelleg campaign scenario --trials trials --workers 1 --out out` on checkout
    `tree` (`reuse`: unless its trials.parquet is there)."""
    if reuse and (out / "trials.parquet").exists():
        return
    if out.exists():
        shutil.rmtree(out)
    _wheelleg(tree, "campaign", scenario, "--trials", str(trials), "--workers", "1",
              "--out", str(out))


def campaign_differences(before: Path, after: Path) -> list[str]:
    """A line per trial and trials.parquet column that differs (but the timings)."""
    rb, ra = (pq.read_table(d / "trials.parquet").to_pylist() for d in (before, after))
    if len(rb) != len(ra):
        return [f"trials.parquet: {len(rb)} -> {len(ra)} trials"]
    out = []
    for b, a in zip(rb, ra, strict=True):
        for key in sorted(set(b) | set(a)):
            # NaN is not equal to itself: compare as text.
            if not timing(key) and repr(b.get(key)) != repr(a.get(key)):
                out.append(f"trial {b['trial']} {key}: {b.get(key)!r} -> {a.get(key)!r}")
    return out


def differences(before: Path, after: Path) -> tuple[float, list[str]]:
    """The largest absolute telemetry difference and a line per thing that differs."""
    out = []
    mb, ma = (json.loads((d / "metrics.json").read_text()) for d in (before, after))
    for key in sorted(set(mb) | set(ma)):
        if not timing(key) and mb.get(key) != ma.get(key):
            out.append(f"metrics.json {key}: {mb.get(key)!r} -> {ma.get(key)!r}")
    eb, ea = ([_untimed(line) for line in (d / "events.jsonl").read_text().splitlines()]
              for d in (before, after))
    if eb != ea:
        k = next((i for i, (x, y) in enumerate(zip(eb, ea, strict=False)) if x != y),
                 min(len(eb), len(ea)))
        out.append(f"events.jsonl: {len(eb)} -> {len(ea)} lines, first difference at "
                   f"line {k + 1}")
    tb, ta = (pq.read_table(d / "telemetry.parquet") for d in (before, after))
    if tb.column_names != ta.column_names:
        out.append(f"telemetry columns: {sorted(set(tb.column_names) ^ set(ta.column_names))}")
    worst = 0.0
    for name in tb.column_names:
        if name not in ta.column_names:
            continue
        b, a = tb.column(name), ta.column(name)
        if name == "mode":
            if b.to_pylist() != a.to_pylist():
                out.append("telemetry mode differs")
            continue
        b, a = b.to_numpy(), a.to_numpy()
        if b.dtype != a.dtype or b.shape != a.shape:
            out.append(f"telemetry {name}: {b.dtype}{b.shape} -> {a.dtype}{a.shape}")
            continue
        # NaN where NaN, the bits of every other value equal.
        same_nan = np.array_equal(np.isnan(b), np.isnan(a))
        d = np.abs(np.where(np.isnan(b), 0.0, b) - np.where(np.isnan(a), 0.0, a))
        diff = float(d.max()) if len(d) else 0.0
        if diff > 0.0 or not same_nan:
            out.append(f"telemetry {name}: max abs difference {diff:.3g}"
                       + ("" if same_nan else ", NaNs differ"))
        worst = max(worst, diff)
    return worst, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("before", type=Path)
    ap.add_argument("after", type=Path)
    ap.add_argument("--scenarios", nargs="+", default=list(SCENARIOS))
    ap.add_argument("--out", type=Path, default=Path("runs/same_results"),
                    help="run folders: OUT/before/S and OUT/after/S")
    ap.add_argument("--campaign", metavar="SCENARIO:TRIALS",
                    help="also a campaign of SCENARIO, TRIALS trials on one worker, its "
                         "trials.parquet compared (OUT/before/campaign-SCENARIO, ...)")
    args = ap.parse_args()
    failed = False
    if args.campaign:
        name, trials = args.campaign.rsplit(":", 1)
        dirs = [(args.out / which / f"campaign-{name}").resolve()
                for which in ("before", "after")]
        for tree, d, reuse in zip((args.before, args.after), dirs, (True, False), strict=True):
            run_campaign(tree.resolve(), name, int(trials), d, reuse)
        if not all((d / "trials.parquet").exists() for d in dirs):
            print(f"campaign {name}: a campaign left no trials.parquet ({dirs})")
            failed = True
        else:
            diffs = campaign_differences(*dirs)
            failed |= bool(diffs)
            print(f"campaign {name}, {trials} trials: "
                  f"{'identical' if not diffs else 'DIFFERENT'}", flush=True)
            for line in diffs:
                print(f"  {line}")
    for name in args.scenarios:
        dirs = [args.out / which / name for which in ("before", "after")]
        for tree, d, reuse in zip((args.before, args.after), dirs, (True, False), strict=True):
            run(tree.resolve(), name, d.resolve(), reuse)
        if not all((d / "metrics.json").exists() for d in dirs):
            print(f"{name}: a run left no metrics.json ({dirs})")
            failed = True
            continue
        worst, diffs = differences(*dirs)
        failed |= bool(diffs)
        print(f"{name}: {'identical' if not diffs else 'DIFFERENT'} "
              f"(telemetry max abs difference {worst:g})", flush=True)
        for line in diffs:
            print(f"  {line}")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
