"""Robustness campaigns: one scenario run N times, each trial with randomly drawn model
errors, sensor imperfections and pushes, on a local process pool or on Ray.

A randomization spec (YAML, validated like the scenarios) gives a range for each
perturbation key; each trial draws from it with a generator seeded from the campaign
seed and the trial's index, so a campaign is reproducible. Each trial's full resolved
scenario is written as `OUT/trials/<k>/<scenario>.yaml`, a file the normal loader
reads: `wheelleg run` on it reproduces the trial exactly. The documentation of the
spec and of the outputs is docs/campaigns.md.
"""

from __future__ import annotations

import json
import math
import multiprocessing
import os
import shutil
import signal
import tempfile
import time
from collections.abc import Iterator
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import yaml
from pydantic import (
    AfterValidator,
    BeforeValidator,
    Field,
    NonNegativeFloat,
    PositiveFloat,
    ValidationError,
    field_validator,
)
from tqdm import tqdm

from wheelleg.eval.runner import run_scenario
from wheelleg.scenarios.loader import UniqueKeyLoader, describe_error, load_scenario, yaml_problem
from wheelleg.scenarios.schema import (
    ROBOT_BODIES,
    KeyPathError,
    Scenario,
    StrictModel,
    Vec3,
    show_value,
)

Z_95 = 1.959963984540054
"""Standard normal quantile of 0.975: the two-sided 95 % interval."""

BLAS_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
"""Environment variables that size the BLAS/OpenMP thread pools."""


class CampaignError(Exception):
    """A campaign that cannot start; `str()` is one line naming the file or option,
    the key (when there is one) and the problem."""


# --- the randomization spec ----------------------------------------------------------


def _pair(value: Any) -> Any:
    # Without this, a 3-element list is reported as "[2]: unexpected item".
    if not isinstance(value, list | tuple) or len(value) != 2:
        raise KeyPathError((), f"must be a range [min, max], got {show_value(value)}")
    return value


def _ordered(value: tuple[float, float]) -> tuple[float, float]:
    if value[0] > value[1]:
        raise KeyPathError((1,), f"must be at least the range's min ({value[0]:g}), "
                                 f"got {value[1]:g}")
    return value


def _triple(value: Any) -> Any:
    if not isinstance(value, list | tuple) or len(value) != 3:
        raise KeyPathError((), f"must be a list of 3 ranges [[min, max], x3], "
                               f"got {show_value(value)}")
    return value


def _range(bound: Any) -> Any:
    """A [min, max] range, min <= max, each end of type `bound`."""
    return Annotated[tuple[bound, bound], BeforeValidator(_pair), AfterValidator(_ordered)]


Range = _range(float)
PositiveRange = _range(PositiveFloat)
NonNegativeRange = _range(NonNegativeFloat)
FractionRange = _range(Annotated[float, Field(ge=0.0, le=1.0)])
LatencyRange = _range(Annotated[int, Field(ge=0, le=50)])
CountRange = _range(Annotated[int, Field(ge=0, le=20)])
Range3 = Annotated[tuple[Range, Range, Range], BeforeValidator(_triple)]


class PerturbationSpec(StrictModel):
    """Ranges of `robot.perturbation` keys, drawn uniformly; null keeps the scenario's."""

    mass_scale: PositiveRange | None = Field(None, description="Factor on link masses [-].")
    com_offset_m: Range3 | None = Field(
        None, description="Torso CoM offset per axis x, y, z, torso frame [m].")
    link_length_scale: PositiveRange | None = Field(
        None, description="Factor on link lengths [-].")
    friction_scale: NonNegativeRange | None = Field(
        None, description="Factor on the robot's contact friction [-].")
    torque_limit_scale: PositiveRange | None = Field(
        None, description="Factor on every motor torque limit [-].")


class SensorSpec(StrictModel):
    """Ranges of `sensors` keys, drawn uniformly; null keeps the scenario's."""

    imu_attitude_noise_rad: NonNegativeRange | None = Field(
        None, description="IMU attitude noise std [rad].")
    imu_gyro_noise_radps: NonNegativeRange | None = Field(
        None, description="IMU rate noise std [rad/s].")
    imu_gyro_bias_radps: Range3 | None = Field(
        None, description="IMU rate bias per axis x, y, z [rad/s].")
    imu_accel_noise_mps2: NonNegativeRange | None = Field(
        None, description="IMU acceleration noise std [m/s²].")
    encoder_noise_rad: NonNegativeRange | None = Field(
        None, description="Joint position noise std [rad].")
    encoder_velocity_noise_radps: NonNegativeRange | None = Field(
        None, description="Joint velocity noise std [rad/s].")
    latency_ms: LatencyRange | None = Field(
        None, description="Observation delay, integer, ends included [ms].")


class PushSpec(StrictModel):
    """Random horizontal pushes, added to the scenario's own."""

    count: CountRange = Field((1, 1), description="Pushes per trial, integer, ends included.")
    force_n: NonNegativeRange = Field(description="Force magnitude [N].")
    duration_s: PositiveRange = Field(description="How long each push lasts [s].")
    t_fraction: FractionRange = Field(
        (0.2, 0.8), description="Start time, as a fraction of the scenario's duration_s [-].")
    azimuth_deg: Range = Field(
        (0.0, 360.0), description="Direction in the ground plane, from world +x, "
                                  "counter-clockwise [deg].")
    body: str = Field("torso", description="Robot body pushed, one of ROBOT_BODIES.")
    point_m: Vec3 = Field((0.0, 0.0, 0.0), description="Point of application, body frame [m].")

    @field_validator("body")
    @classmethod
    def _robot_body(cls, body: str) -> str:
        if body not in ROBOT_BODIES:
            raise KeyPathError((), f"must be a robot body ({', '.join(ROBOT_BODIES)}), "
                                   f"got {body!r}")
        return body


class RandomizationSpec(StrictModel):
    """What each trial of a campaign draws. A key left out is not randomized."""

    perturbation: PerturbationSpec = Field(
        default_factory=PerturbationSpec, description="Model errors (robot.perturbation).")
    sensors: SensorSpec = Field(
        default_factory=SensorSpec, description="Sensor imperfections (sensors).")
    pushes: PushSpec | None = Field(None, description="Random pushes; null: none.")


DEFAULT_SPEC_YAML = """\
perturbation:
  mass_scale: [0.95, 1.05]
  com_offset_m: [[-0.01, 0.01], [-0.01, 0.01], [-0.01, 0.01]]
  link_length_scale: [0.99, 1.01]
  friction_scale: [0.7, 1.3]
  torque_limit_scale: [0.9, 1.0]
sensors:
  imu_attitude_noise_rad: [0.0, 0.002]
  imu_gyro_noise_radps: [0.0, 0.01]
  imu_gyro_bias_radps: [[-0.002, 0.002], [-0.002, 0.002], [-0.002, 0.002]]
  imu_accel_noise_mps2: [0.0, 0.05]
  encoder_noise_rad: [0.0, 0.0005]
  encoder_velocity_noise_radps: [0.0, 0.01]
  latency_ms: [0, 3]
pushes:
  count: [0, 1]
  force_n: [20.0, 50.0]
  duration_s: [0.1, 0.2]
  t_fraction: [0.2, 0.8]
  azimuth_deg: [0.0, 360.0]
  body: torso
  point_m: [0.0, 0.0, 0.0]
"""
"""The spec used without --randomize (docs/campaigns.md shows and explains it)."""


def _validate_spec(data: Any, label: str) -> RandomizationSpec:
    if not isinstance(data, dict):
        raise CampaignError(f"{label}: the top level must be a mapping of keys, "
                            f"got {type(data).__name__}")
    try:
        return RandomizationSpec.model_validate(data)
    except ValidationError as e:
        errors = e.errors()
        key, problem = describe_error(errors[0])
        if len(errors) > 1:
            problem += f" (and {len(errors) - 1} more problem{'s' if len(errors) > 2 else ''})"
        raise CampaignError(": ".join(" ".join(p.split()) for p in (label, key, problem) if p)
                            ) from None


def default_spec() -> RandomizationSpec:
    """The built-in randomization spec, `DEFAULT_SPEC_YAML`."""
    return _validate_spec(yaml.safe_load(DEFAULT_SPEC_YAML), "default spec")


def load_spec(path: str | Path) -> RandomizationSpec:
    """Reads a randomization spec file; raises CampaignError with a one-line message
    "<file>: <key path>: <problem>"."""
    label = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise CampaignError(f"{label}: file not found") from None
    except (OSError, UnicodeDecodeError) as e:
        reason = e.strerror if isinstance(e, OSError) else str(e)
        raise CampaignError(f"{label}: cannot read file ({reason})") from None
    try:
        data = yaml.load(text, Loader=UniqueKeyLoader)  # a SafeLoader: plain data only
    except yaml.YAMLError as e:
        problem, where = yaml_problem(e)
        raise CampaignError(": ".join(p for p in (label, where, problem) if p)) from None
    return _validate_spec({} if data is None else data, label)


# --- drawing the trials --------------------------------------------------------------


@dataclass(frozen=True)
class Trial:
    """One randomized run of a campaign."""

    index: int
    seed: int  # the run's seed (sensor noise), also the scenario file's `seed`
    draw: dict[str, Any]  # the drawn values, flat: one trials.parquet column each
    scenario: Scenario  # the base scenario with the draw applied, validated


def _axis_keys(key: str) -> list[str]:
    """com_offset_m -> com_offset_x_m, com_offset_y_m, com_offset_z_m (unit stays last)."""
    stem, unit = key.rsplit("_", 1)
    return [f"{stem}_{axis}_{unit}" for axis in "xyz"]


def _draw_group(spec: StrictModel, rng: np.random.Generator) -> dict[str, Any]:
    """{scenario key: drawn value} for every range set in `spec`, in field order."""
    out: dict[str, Any] = {}
    for key in type(spec).model_fields:
        rng_range = getattr(spec, key)
        if rng_range is None:
            continue
        if isinstance(rng_range[0], tuple):
            out[key] = [float(rng.uniform(lo, hi)) for lo, hi in rng_range]
        elif isinstance(rng_range[0], int):
            out[key] = int(rng.integers(rng_range[0], rng_range[1], endpoint=True))
        else:
            out[key] = float(rng.uniform(*rng_range))
    return out


def _draw_pushes(spec: PushSpec, duration_s: float,
                 rng: np.random.Generator) -> list[dict[str, Any]]:
    pushes = []
    for _ in range(int(rng.integers(spec.count[0], spec.count[1], endpoint=True))):
        magnitude = float(rng.uniform(*spec.force_n))
        azimuth = math.radians(rng.uniform(*spec.azimuth_deg))
        pushes.append({
            "t_s": float(rng.uniform(*spec.t_fraction)) * duration_s,
            "body": spec.body,
            "force_n": [magnitude * math.cos(azimuth), magnitude * math.sin(azimuth), 0.0],
            "duration_s": float(rng.uniform(*spec.duration_s)),
            "point_m": list(spec.point_m),
        })
    return sorted(pushes, key=lambda p: p["t_s"])


def _columns(perturbation: dict[str, Any], sensors: dict[str, Any],
             pushes: list[dict[str, Any]] | None) -> dict[str, Any]:
    """The drawn values as flat trials.parquet columns."""
    cols: dict[str, Any] = {}
    for key, value in {**perturbation, **sensors}.items():
        if isinstance(value, list):
            cols.update(zip(_axis_keys(key), value, strict=True))
        else:
            cols[key] = value
    if pushes is not None:
        forces = [math.hypot(*p["force_n"][:2]) for p in pushes]
        cols["push_count"] = len(pushes)
        cols["push_force_max_n"] = max(forces, default=0.0)
        cols["push_impulse_max_ns"] = max(
            (f * p["duration_s"] for f, p in zip(forces, pushes, strict=True)), default=0.0)
        cols["pushes"] = json.dumps(pushes)
    return cols


def _trial_seeds(seed: int, index: int) -> tuple[np.random.Generator, int]:
    """The draw generator and the run seed of trial `index`: independent streams that
    depend only on (campaign seed, index), so any trial can be redrawn alone."""
    draw_ss, run_ss = np.random.SeedSequence(seed, spawn_key=(index,)).spawn(2)
    return np.random.default_rng(draw_ss), int(run_ss.generate_state(1)[0])


def make_trials(scenario: Scenario, spec: RandomizationSpec, n: int, seed: int) -> list[Trial]:
    """The `n` trials of a campaign: each draw applied to `scenario` and validated.
    A drawn value the scenario schema refuses raises CampaignError."""
    trials = []
    for k in range(n):
        rng, run_seed = _trial_seeds(seed, k)
        perturbation = _draw_group(spec.perturbation, rng)
        sensors = _draw_group(spec.sensors, rng)
        pushes = None if spec.pushes is None else _draw_pushes(spec.pushes, scenario.duration_s,
                                                               rng)
        data = scenario.model_copy(update={"seed": run_seed}).model_dump()
        data["robot"]["perturbation"].update(perturbation)
        data["sensors"].update(sensors)
        data["disturbances"]["pushes"] += pushes or []
        try:
            # Validated whole (model_copy(update=) alone checks nothing): a bad draw
            # fails here, before any trial runs.
            trial = Scenario.model_validate(data)
        except ValidationError as e:
            key, problem = describe_error(e.errors()[0])
            raise CampaignError(f"trial {k}: the drawn scenario is invalid: {key}: {problem}"
                                ) from None
        trials.append(Trial(k, run_seed, _columns(perturbation, sensors, pushes), trial))
    return trials


def scenario_yaml(scenario: Scenario) -> str:
    """The scenario as a YAML file the loader reads back to an equal scenario (name and
    source are not keys: they come from the file's name and path)."""
    data = scenario.model_dump(mode="json", exclude={"name", "source"}, exclude_none=True)
    # Flow style for the innermost lists and mappings; no line wrapping of descriptions.
    return yaml.safe_dump(data, sort_keys=False, allow_unicode=True, default_flow_style=None,
                          width=10**6)


def _write_trial_scenario(trial: Trial, trial_dir: Path, campaign_seed: int) -> Path:
    trial_dir.mkdir(parents=True, exist_ok=True)
    path = trial_dir / f"{trial.scenario.name}.yaml"
    header = (f"# Trial {trial.index} of a campaign of {trial.scenario.name} "
              f"(campaign seed {campaign_seed}), every draw resolved:\n"
              f"# `wheelleg run` on this file reproduces it (seed {trial.seed}).\n")
    path.write_text(header + scenario_yaml(trial.scenario), encoding="utf-8")
    loaded = load_scenario(path)
    # The file is the reproduction recipe: it must load back to exactly this trial.
    if loaded.model_dump(exclude={"source"}) != trial.scenario.model_dump(exclude={"source"}):
        raise RuntimeError(f"{path}: does not load back to the trial's scenario")
    return path


# --- running the trials --------------------------------------------------------------


def pin_blas() -> None:
    """One BLAS/OpenMP thread in this process: campaign workers already fill the cores,
    and the controllers' small matrices only lose to threading."""
    for var in BLAS_VARS:
        os.environ[var] = "1"
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        return
    threadpool_limits(limits=1)


def _init_local_worker() -> None:
    pin_blas()
    # Ctrl-C reaches every process of the group: the driver stops the campaign, and a
    # running trial ends cleanly by the runner's own handler; an idle worker ignores it.
    signal.signal(signal.SIGINT, signal.SIG_IGN)


@contextmanager
def _blas_env() -> Iterator[None]:
    """BLAS_VARS set to 1 while worker processes are spawned, so that they inherit it
    before numpy loads its BLAS (the initializer's setting comes after the imports)."""
    old = {v: os.environ.get(v) for v in BLAS_VARS}
    os.environ.update(dict.fromkeys(BLAS_VARS, "1"))
    try:
        yield
    finally:
        for var, value in old.items():
            if value is None:
                os.environ.pop(var, None)
            else:
                os.environ[var] = value


def run_trial(scenario: Scenario, out_dir: Path, keep_telemetry: bool) -> dict[str, Any]:
    """Runs one trial into `out_dir` (plots off) and returns its metrics. The telemetry
    of a successful trial is deleted unless `keep_telemetry`: the trial's scenario
    file reproduces it."""
    result = run_scenario(scenario, out_dir, plots=False)
    if not keep_telemetry and result.exit_code == 0:
        shutil.rmtree(out_dir / "telemetry.parquet", ignore_errors=True)
    return result.metrics


def run_trial_shipped(scenario: Scenario,
                      keep_telemetry: bool) -> tuple[dict[str, Any], dict[str, bytes]]:
    """`run_trial` in a temporary folder, returning its metrics and the files of its
    run folder ({relative path: content}): a Ray worker on another machine does not
    share the driver's disk."""
    pin_blas()
    with tempfile.TemporaryDirectory(prefix="wheelleg-trial-") as tmp:
        root = Path(tmp)
        metrics = run_trial(scenario, root, keep_telemetry)
        files = {p.relative_to(root).as_posix(): p.read_bytes()
                 for p in sorted(root.rglob("*")) if p.is_file()}
    return metrics, files


def _crashed(exc: BaseException) -> dict[str, Any]:
    """The metrics of a trial whose worker failed outside the runner (which catches
    everything inside a run): a worker killed, a broken pool."""
    return {"completed": False, "success": False, "fell": None,
            "error": f"worker failed: {type(exc).__name__}: {exc}"}


def _run_local(trials: list[Trial], dirs: list[Path], workers: int, keep_telemetry: bool,
               bar: tqdm) -> tuple[dict[int, dict[str, Any]], bool]:
    """{trial index: metrics} and whether Ctrl-C stopped the campaign."""
    results: dict[int, dict[str, Any]] = {}
    context = multiprocessing.get_context("spawn")  # fork would copy the driver's threads
    with _blas_env(), ProcessPoolExecutor(max_workers=workers, mp_context=context,
                                          initializer=_init_local_worker) as pool:
        futures: dict[Future, Trial] = {
            pool.submit(run_trial, t.scenario, d, keep_telemetry): t
            for t, d in zip(trials, dirs, strict=True)}
        try:
            for future in as_completed(futures):
                trial = futures[future]
                try:
                    results[trial.index] = future.result()
                except Exception as exc:
                    results[trial.index] = _crashed(exc)
                bar.update()
        except KeyboardInterrupt:
            for future in futures:
                future.cancel()
            return results, True
    return results, False


def _run_ray(trials: list[Trial], dirs: list[Path], workers: int | None, address: str | None,
             keep_telemetry: bool, bar: tqdm) -> tuple[dict[int, dict[str, Any]], bool]:
    """{trial index: metrics} and whether Ctrl-C stopped the campaign. At most
    `workers` trials run at once (default: the cluster's CPUs)."""
    import ray

    started = not ray.is_initialized()
    if started:
        # "local" forces a new instance instead of joining one found on this machine.
        ray.init(address=address or "local", num_cpus=None if address else workers,
                 include_dashboard=False, log_to_driver=False,
                 runtime_env={"env_vars": dict.fromkeys(BLAS_VARS, "1")})
    results: dict[int, dict[str, Any]] = {}
    pending: dict[Any, int] = {}
    try:
        task = ray.remote(num_cpus=1)(run_trial_shipped)
        limit = workers or max(1, int(ray.cluster_resources().get("CPU", 1)))
        queue = list(range(len(trials)))
        while queue or pending:
            while queue and len(pending) < limit:
                k = queue.pop(0)
                pending[task.remote(trials[k].scenario, keep_telemetry)] = k
            done, _ = ray.wait(list(pending), num_returns=1)
            k = pending.pop(done[0])
            try:
                metrics, files = ray.get(done[0])
            except Exception as exc:
                results[trials[k].index] = _crashed(exc)
            else:
                for rel, content in files.items():
                    target = dirs[k] / rel
                    target.parent.mkdir(parents=True, exist_ok=True)
                    target.write_bytes(content)
                results[trials[k].index] = metrics
            bar.update()
    except KeyboardInterrupt:
        for ref in pending:
            ray.cancel(ref)
        return results, True
    finally:
        if started:
            ray.shutdown()
    return results, False


# --- results -------------------------------------------------------------------------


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


def _scalar_metrics(metrics: dict[str, Any]) -> dict[str, Any]:
    """The scalar entries of a trial's metrics.json, control_cycle_us flattened."""
    out = {k: v for k, v in metrics.items()
           if k != "scenario" and (v is None or isinstance(v, bool | int | float | str))}
    for stat, value in (metrics.get("control_cycle_us") or {}).items():
        out[f"control_cycle_us_{stat}"] = value
    failed = [e["name"] for e in metrics.get("expectations", []) if not e["ok"]]
    out["failed_expectations"] = ", ".join(failed)
    return out


def _reproduce(path: Path, seed: int) -> str:
    return f"wheelleg run {path.resolve()} --seed {seed}"


def _table(rows: list[dict[str, Any]]) -> pa.Table:
    # The union of the rows' keys: a trial that errored has fewer metrics.
    columns: dict[str, None] = {}
    for row in rows:
        columns.update(dict.fromkeys(row))
    return pa.table({c: [row.get(c) for row in rows] for c in columns})


def _numeric(values: list[Any]) -> np.ndarray:
    """The finite numbers among `values` (booleans and null excluded)."""
    nums = [float(v) for v in values
            if isinstance(v, int | float) and not isinstance(v, bool)]
    arr = np.asarray(nums, dtype=float)
    return arr[np.isfinite(arr)]


def _summary(scenario: Scenario, trials: list[Trial], rows: list[dict[str, Any]],
             paths: list[Path], info: dict[str, Any]) -> dict[str, Any]:
    n = len(rows)
    ok = sum(bool(r["success"]) for r in rows)
    lo, hi = wilson_interval(ok, n)
    draw_keys = {k for t in trials for k in t.draw}
    skip = {"trial", "seed", *draw_keys}
    stats = {}
    for key in _table(rows).column_names:
        values = _numeric([r.get(key) for r in rows]) if key not in skip else np.empty(0)
        if values.size:
            p5, p50, p95 = np.percentile(values, [5, 50, 95])
            stats[key] = {"p5": float(p5), "p50": float(p50), "p95": float(p95),
                          "n": int(values.size)}
    failures = [{"trial": r["trial"], "seed": r["seed"],
                 "failed": r.get("error") or r.get("failed_expectations")
                 or ("incomplete" if not r["completed"] else ""),
                 "run_dir": str(paths[r["trial"]].parent.resolve()),
                 "reproduce": _reproduce(paths[r["trial"]], r["seed"])}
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


def _plots(rows: list[dict[str, Any]], draw_keys: list[str], metric_keys: list[str],
           out: Path) -> None:
    """Histograms of the numeric metrics; success rate against each drawn value."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    success = np.array([bool(r["success"]) for r in rows])
    for key in metric_keys:
        values = _numeric([r.get(key) for r in rows])
        if not values.size:
            continue
        fig, ax = plt.subplots(figsize=(5, 3.5))
        ax.hist(values, bins=min(30, max(5, values.size // 4)))
        ax.set_xlabel(key)
        ax.set_ylabel("trials")
        ax.set_title(f"{key} over {values.size} trials")
        fig.tight_layout()
        fig.savefig(out / f"hist_{key}.png", dpi=100)
        plt.close(fig)
    for key in draw_keys:
        x = np.array([r.get(key, np.nan) for r in rows], dtype=float)
        if np.unique(x[np.isfinite(x)]).size < 2:
            continue
        # Equal-count bins, so each success rate rests on about as many trials.
        edges = np.unique(np.quantile(x, np.linspace(0, 1, min(8, len(x) // 3 + 1) + 1)))
        which = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, len(edges) - 2)
        fig, ax = plt.subplots(figsize=(5, 3.5))
        jitter = np.random.default_rng(0).uniform(-0.03, 0.03, len(x))
        ax.plot(x, success + jitter, ".", alpha=0.3, color="grey", label="trials")
        for b in range(len(edges) - 1):
            sel = which == b
            if sel.any():
                k, m = int(success[sel].sum()), int(sel.sum())
                lo, hi = wilson_interval(k, m)
                mid = 0.5 * (edges[b] + edges[b + 1])
                ax.errorbar(mid, k / m, yerr=[[k / m - lo], [hi - k / m]], fmt="o",
                            color="C0", capsize=3)
        ax.set_xlabel(key)
        ax.set_ylabel("success rate (Wilson 95 %)")
        ax.set_ylim(-0.1, 1.1)
        fig.tight_layout()
        fig.savefig(out / f"success_vs_{key}.png", dpi=100)
        plt.close(fig)


@dataclass
class CampaignResult:
    """What a campaign ended with."""

    out_dir: Path
    rows: list[dict[str, Any]]  # trials.parquet, in trial order
    summary: dict[str, Any] = field(default_factory=dict)  # summary.json

    @property
    def exit_code(self) -> int:
        """0 every trial succeeded, 1 some failed, 130 stopped by Ctrl-C."""
        if self.summary.get("interrupted"):
            return 130
        return 0 if all(r["success"] for r in self.rows) else 1


def run_campaign(scenario: Scenario, trials: int, out_dir: Path,
                 spec: RandomizationSpec | None = None, seed: int | None = None,
                 backend: Literal["local", "ray"] = "local", workers: int | None = None,
                 address: str | None = None, keep_telemetry: bool = False,
                 progress: bool = True) -> CampaignResult:
    """Runs `trials` randomized trials of `scenario` and writes the campaign folder
    `out_dir` (docs/campaigns.md). `seed` defaults to the scenario's; `workers` to
    the CPU count (local) or the cluster's CPUs (Ray). Raises CampaignError, before
    writing anything, when an option is bad or a draw is invalid."""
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
    seed = scenario.seed if seed is None else seed
    if seed < 0:
        raise CampaignError(f"--seed: must be at least 0, got {seed}")
    spec = default_spec() if spec is None else spec
    drawn = make_trials(scenario, spec, trials, seed)

    wall0 = time.perf_counter()
    width = max(4, len(str(trials - 1)))
    dirs = [out_dir / "trials" / f"{t.index:0{width}d}" for t in drawn]
    paths = [_write_trial_scenario(t, d, seed) for t, d in zip(drawn, dirs, strict=True)]
    with tqdm(total=trials, desc=scenario.name, unit="trial", disable=not progress) as bar:
        if backend == "local":
            n_workers = workers or os.cpu_count() or 1
            results, interrupted = _run_local(drawn, dirs, n_workers, keep_telemetry, bar)
        else:
            n_workers = workers
            results, interrupted = _run_ray(drawn, dirs, workers, address, keep_telemetry, bar)
    wall = time.perf_counter() - wall0

    rows = [{"trial": t.index, "seed": t.seed, **t.draw, **_scalar_metrics(results[t.index])}
            for t in drawn if t.index in results]
    if rows:
        pq.write_table(_table(rows), out_dir / "trials.parquet")
    info = {"campaign_seed": seed, "trials": trials, "backend": backend,
            "address": address, "workers": n_workers, "interrupted": interrupted,
            "wall_time_s": wall, "trials_per_min": 60.0 * len(rows) / wall,
            "spec": spec.model_dump(mode="json")}
    summary = _summary(scenario, drawn, rows, paths, info)
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=2) + "\n",
                                          encoding="utf-8")
    draw_keys = [k for k in drawn[0].draw if k != "pushes"]
    if rows:
        _plots(rows, draw_keys, list(summary["metrics"]), out_dir / "plots")
    return CampaignResult(out_dir, rows, summary)
