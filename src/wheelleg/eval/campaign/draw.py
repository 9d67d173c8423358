"""Drawing a campaign's trials: a randomization spec applied to a scenario.

Trial k draws from a generator seeded by (campaign seed, k), so any trial can be redrawn
alone and a campaign is reproducible whatever its size, backend or finishing order.
Each trial's resolved scenario is written as a file the normal loader reads back to
exactly that trial: `wheelleg run` on it reproduces the trial.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import BaseModel, ValidationError

from wheelleg.eval.campaign.spec import CampaignError, PushSpec, RandomizationSpec
from wheelleg.scenarios.loader import describe_error, load_scenario, scenario_yaml
from wheelleg.scenarios.schema import Scenario


class InvalidDraw(ValueError):
    """A drawn value the scenario schema refuses; `str()` is "<key path>: <problem>"."""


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


def _draw_group(spec: BaseModel, rng: np.random.Generator) -> dict[str, Any]:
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


def draw_scenario(scenario: Scenario, spec: RandomizationSpec, rng: np.random.Generator,
                  seed: int) -> tuple[Scenario, dict[str, Any]]:
    """`scenario` with one draw of `spec` from `rng` and `seed` as its seed, validated
    whole, and the drawn values as flat columns. Raises `InvalidDraw` when the scenario
    refuses a drawn value."""
    perturbation = _draw_group(spec.perturbation, rng)
    sensors = _draw_group(spec.sensors, rng)
    pushes = None if spec.pushes is None else _draw_pushes(spec.pushes, scenario.duration_s,
                                                           rng)
    data = scenario.model_copy(update={"seed": seed}).model_dump()
    data["robot"]["perturbation"].update(perturbation)
    data["sensors"].update(sensors)
    data["disturbances"]["pushes"] += pushes or []
    try:
        # Validated whole (model_copy(update=) alone checks nothing).
        drawn = Scenario.model_validate(data)
    except ValidationError as e:
        key, problem = describe_error(e.errors()[0])
        raise InvalidDraw(f"{key}: {problem}") from None
    return drawn, _columns(perturbation, sensors, pushes)


def trial_seeds(seed: int, index: int) -> tuple[np.random.Generator, int]:
    """The draw generator and the run seed of trial `index`: independent streams that
    depend only on (campaign seed, index), so any trial can be redrawn alone."""
    draw_ss, run_ss = np.random.SeedSequence(seed, spawn_key=(index,)).spawn(2)
    return np.random.default_rng(draw_ss), int(run_ss.generate_state(1)[0])


def make_trials(scenario: Scenario, spec: RandomizationSpec, n: int, seed: int) -> list[Trial]:
    """The `n` trials of a campaign: each draw applied to `scenario` and validated.
    A drawn value the scenario schema refuses raises CampaignError, before any trial
    runs."""
    trials = []
    for k in range(n):
        rng, run_seed = trial_seeds(seed, k)
        try:
            drawn, columns = draw_scenario(scenario, spec, rng, run_seed)
        except InvalidDraw as e:
            raise CampaignError(f"trial {k}: the drawn scenario is invalid: {e}") from None
        trials.append(Trial(k, run_seed, columns, drawn))
    return trials


def write_trial_scenario(trial: Trial, trial_dir: Path, campaign_seed: int) -> Path:
    """Trial `trial`'s scenario file in `trial_dir`, checked to load back to the trial."""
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
