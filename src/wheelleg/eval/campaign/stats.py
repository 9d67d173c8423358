"""A campaign's statistics: the trials' table, the success rate with its Wilson
interval, metric percentiles, and each failure with the command that reproduces it."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from wheelleg.eval.campaign.draw import Trial
from wheelleg.scenarios.schema import Scenario

Z_95 = 1.959963984540054
"""Standard normal quantile of 0.975: the two-sided 95 % interval."""


def wilson_interval(successes: int, n: int, z: float = Z_95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (95 % by default); (0, 1) when
    n = 0. Unlike the normal approximation it stays inside [0, 1] and is not empty
    at 0 or n successes."""
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z / denom * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    # Exact ends at 0 and n successes, where rounding would leave them off by 1e-17.
    return (0.0 if successes == 0 else centre - half, 1.0 if successes == n else centre + half)


def scalar_metrics(metrics: dict[str, Any]) -> dict[str, Any]:
    """The scalar entries of a trial's metrics.json, control_cycle_us flattened."""
    out = {k: v for k, v in metrics.items()
           if k != "scenario" and (v is None or isinstance(v, bool | int | float | str))}
    for stat, value in (metrics.get("control_cycle_us") or {}).items():
        out[f"control_cycle_us_{stat}"] = value
    failed = [e["name"] for e in metrics.get("expectations", []) if not e["ok"]]
    out["failed_expectations"] = ", ".join(failed)
    return out


def reproduce_command(path: Path, seed: int, engine: str = "mujoco") -> str:
    """The one line that re-runs a trial from its scenario file (on `engine`)."""
    on = "" if engine == "mujoco" else f" --engine {engine}"
    return f"wheelleg run {path.resolve()} --seed {seed}{on}"


def table(rows: list[dict[str, Any]]) -> pa.Table:
    """trials.parquet: the union of the rows' keys (a trial that errored has fewer
    metrics), null where a row has none."""
    columns: dict[str, None] = {}
    for row in rows:
        columns.update(dict.fromkeys(row))
    return pa.table({c: [row.get(c) for row in rows] for c in columns})


def numeric(values: list[Any]) -> np.ndarray:
    """The finite numbers among `values` (booleans and null excluded)."""
    nums = [float(v) for v in values
            if isinstance(v, int | float) and not isinstance(v, bool)]
    arr = np.asarray(nums, dtype=float)
    return arr[np.isfinite(arr)]


def summary(scenario: Scenario, trials: list[Trial], rows: list[dict[str, Any]],
            paths: list[Path], info: dict[str, Any]) -> dict[str, Any]:
    """summary.json (docs/campaigns.md): what ran (`info`), the success rate and its
    Wilson 95 % interval, p5/p50/p95 of every numeric metric, the failures."""
    n = len(rows)
    ok = sum(bool(r["success"]) for r in rows)
    lo, hi = wilson_interval(ok, n)
    draw_keys = {k for t in trials for k in t.draw}
    skip = {"trial", "seed", *draw_keys}
    stats = {}
    for key in table(rows).column_names:
        values = numeric([r.get(key) for r in rows]) if key not in skip else np.empty(0)
        if values.size:
            p5, p50, p95 = np.percentile(values, [5, 50, 95])
            stats[key] = {"p5": float(p5), "p50": float(p50), "p95": float(p95),
                          "n": int(values.size)}
    failures = [{"trial": r["trial"], "seed": r["seed"],
                 "failed": r.get("error") or r.get("failed_expectations")
                 or ("incomplete" if not r["completed"] else ""),
                 "run_dir": str(paths[r["trial"]].parent.resolve()),
                 "reproduce": reproduce_command(paths[r["trial"]], r["seed"],
                                                info.get("engine", "mujoco"))}
                for r in rows if not r["success"]]
    return {
        "scenario": scenario.name,
        **info,
        "trials_run": n,
        "success": {"count": ok, "rate": ok / n if n else None, "wilson95": [lo, hi]},
        "completed": sum(bool(r["completed"]) for r in rows),
        "fell": sum(bool(r.get("fell")) for r in rows),
        "metrics": stats,
        "failures": failures,
    }
