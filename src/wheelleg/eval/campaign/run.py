"""A campaign from start to end: check the options, draw the trials, write their
scenario files, run them, and write trials.parquet, summary.json and the report."""

from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import pyarrow.parquet as pq
from tqdm import tqdm

from wheelleg.eval.campaign.draw import make_trials, write_trial_scenario
from wheelleg.eval.campaign.report import write_report
from wheelleg.eval.campaign.spec import CampaignError, RandomizationSpec, default_spec
from wheelleg.eval.campaign.stats import scalar_metrics, summary, table
from wheelleg.eval.campaign.workers import run_local, run_ray
from wheelleg.scenarios.schema import Scenario
from wheelleg.sim.engines import engine_problem


@dataclass
class CampaignResult:
    """What a campaign ended with."""

    out_dir: Path
    rows: list[dict[str, Any]]  # trials.parquet, in trial order
    summary: dict[str, Any] = field(default_factory=dict)  # summary.json
    report: Path | None = None  # report.html (report.md beside it); None: no trial ran

    @property
    def exit_code(self) -> int:
        """0 every trial succeeded, 1 some failed, 130 stopped by Ctrl-C."""
        if self.summary.get("interrupted"):
            return 130
        return 0 if all(r["success"] for r in self.rows) else 1


def _check_options(trials: int, out_dir: Path, backend: str, workers: int | None,
                   address: str | None) -> None:
    if trials < 1:
        raise CampaignError(f"--trials: must be at least 1, got {trials}")
    if workers is not None and workers < 1:
        raise CampaignError(f"--workers: must be at least 1, got {workers}")
    if backend not in ("local", "ray"):
        raise CampaignError(f"--backend: must be local or ray, got {backend!r}")
    if address and backend != "ray":
        raise CampaignError("--address: only with --backend ray")
    if backend == "ray":
        try:
            import ray  # noqa: F401
        except ImportError:
            raise CampaignError("--backend ray: ray is not installed "
                                "(pip install 'wheelleg[ray]')") from None
    if out_dir.exists() and (not out_dir.is_dir() or any(out_dir.iterdir())):
        raise CampaignError(f"{out_dir}: already exists and is not an empty folder")


def run_campaign(scenario: Scenario, trials: int, out_dir: Path,
                 spec: RandomizationSpec | None = None, seed: int | None = None,
                 backend: Literal["local", "ray"] = "local", workers: int | None = None,
                 address: str | None = None, keep_telemetry: bool = False,
                 progress: bool = True, engine: str = "mujoco") -> CampaignResult:
    """Runs `trials` randomized trials of `scenario` and writes the campaign folder
    `out_dir` (docs/campaigns.md). `seed` defaults to the scenario's; `workers` to
    the CPU count (local) or the cluster's CPUs (Ray); every trial on the physics
    `engine`. Raises CampaignError, before writing anything, when an option is bad or
    a draw is invalid."""
    _check_options(trials, out_dir, backend, workers, address)
    problem = engine_problem(engine, scenario)
    if problem is not None:
        raise CampaignError(problem)
    seed = scenario.seed if seed is None else seed
    if seed < 0:
        raise CampaignError(f"--seed: must be at least 0, got {seed}")
    spec = default_spec() if spec is None else spec
    drawn = make_trials(scenario, spec, trials, seed)

    wall0 = time.perf_counter()
    width = max(4, len(str(trials - 1)))
    dirs = [out_dir / "trials" / f"{t.index:0{width}d}" for t in drawn]
    paths = [write_trial_scenario(t, d, seed) for t, d in zip(drawn, dirs, strict=True)]
    with tqdm(total=trials, desc=scenario.name, unit="trial", disable=not progress) as bar:
        if backend == "local":
            n_workers = workers or os.cpu_count() or 1
            results, interrupted = run_local(drawn, dirs, n_workers, keep_telemetry, engine,
                                             bar)
        else:
            n_workers = workers
            results, interrupted = run_ray(drawn, dirs, workers, address, keep_telemetry,
                                           engine, bar)
    wall = time.perf_counter() - wall0

    rows = [{"trial": t.index, "seed": t.seed, **t.draw, **scalar_metrics(results[t.index])}
            for t in drawn if t.index in results]
    if rows:
        pq.write_table(table(rows), out_dir / "trials.parquet")
    info = {"campaign_seed": seed, "trials": trials, "backend": backend, "engine": engine,
            "address": address, "workers": n_workers, "interrupted": interrupted,
            "wall_time_s": wall, "trials_per_min": 60.0 * len(rows) / wall,
            "spec": spec.model_dump(mode="json")}
    result = summary(scenario, drawn, rows, paths, info)
    (out_dir / "summary.json").write_text(json.dumps(result, indent=2) + "\n",
                                          encoding="utf-8")
    report = None
    if rows:
        draw_keys = [k for k in drawn[0].draw if k != "pushes"]
        report = write_report(out_dir, scenario, rows, result, draw_keys)
    return CampaignResult(out_dir, rows, result, report)
