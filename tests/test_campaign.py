"""Campaigns: the Wilson interval, the randomization spec and its errors, the drawn
trials, a small campaign on the local pool and on Ray giving the same results, and
every trial reproducible from its scenario file."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
import yaml
from scipy.optimize import brentq

from wheelleg.cli import main
from wheelleg.control.com_height import ComHeightConfig, band_filters
from wheelleg.control.types import Mode
from wheelleg.eval.campaign import (
    DEFAULT_SPEC_YAML,
    CampaignError,
    PerturbationSpec,
    PushSpec,
    RandomizationSpec,
    SensorSpec,
    default_spec,
    load_spec,
    make_trials,
    run_campaign,
    wilson_interval,
)
from wheelleg.eval.campaign.report import label, unit
from wheelleg.eval.campaign.spec import numeric_key
from wheelleg.eval.runner import prepare
from wheelleg.robot.dynamics import Dynamics
from wheelleg.scenarios import Scenario, load_scenario
from wheelleg.scenarios.loader import SAFE_DUMPER, builtin_names, scenario_yaml
from wheelleg.scenarios.schema import Perturbation, Sensors

DOCS = Path(__file__).resolve().parents[1] / "docs" / "campaigns.md"

# 0.3 s of the crawling posture held: a trial that is not pushed stays put, one pushed
# by 2000 N for 50 ms (100 N s on 55 kg) slides well beyond the 1 cm bound.
TINY = """\
description: "crawling posture held for 0.3 s"
duration_s: 0.3
robot:
  initial: {mode: hold, pose: crawl}
disturbances:
  pushes:
    - {t_s: 0.01, force_n: [0.0, 0.0, -1.0], duration_s: 0.01}
expectations:
  - {metric: fell, equals: false}
  - {metric: drift_m, max: 0.01}
"""
SPEC = DEFAULT_SPEC_YAML.split("pushes:")[0] + """\
pushes:
  count: [0, 1]
  force_n: [2000.0, 2000.0]
  duration_s: [0.05, 0.05]
"""
TIMING_METRICS = ("wall_time_s", "realtime_factor", "control_cycle_us_p50",
                  "control_cycle_us_p99", "control_cycle_us_max")
"""Trial columns that measure the machine, not the robot: they differ between runs."""
N_TRIALS = 4
SEED = 5
"""Campaign seed of the small campaigns: among its 4 trials some are pushed, some not."""


@pytest.fixture(scope="module")
def tiny(tmp_path_factory) -> tuple[Scenario, RandomizationSpec]:
    folder = tmp_path_factory.mktemp("tiny")
    (folder / "tiny.yaml").write_text(TINY)
    (folder / "spec.yaml").write_text(SPEC)
    return load_scenario(folder / "tiny.yaml"), load_spec(folder / "spec.yaml")


@pytest.fixture(scope="module")
def local_campaign(tiny, tmp_path_factory):
    scenario, spec = tiny
    out = tmp_path_factory.mktemp("campaign") / "local"
    return run_campaign(scenario, N_TRIALS, out, spec=spec, seed=SEED, workers=2,
                        progress=False)


# --- Wilson interval -------------------------------------------------------------------


@pytest.mark.parametrize(("k", "n", "lo", "hi"), [
    (8, 10, 0.4902, 0.9433),    # the textbook example (Wilson 1927; Newcombe 1998)
    (0, 10, 0.0, 0.2775),       # upper end z²/(n + z²)
    (10, 10, 0.7225, 1.0),
    (81, 263, 0.2553, 0.3662),  # Newcombe (1998), Table I
])
def test_wilson_interval_known_values(k, n, lo, hi):
    assert wilson_interval(k, n) == pytest.approx((lo, hi), abs=5e-5)


@pytest.mark.parametrize(("k", "n"), [(1, 7), (99, 100), (198, 200), (37, 50)])
def test_wilson_interval_inverts_the_score_test(k, n):
    # Its ends are the p whose score statistic |k/n - p| / sqrt(p (1-p) / n) is 1.96.
    def score(p):
        return abs(k / n - p) / math.sqrt(p * (1 - p) / n) - 1.959963984540054

    lo, hi = wilson_interval(k, n)
    assert lo == pytest.approx(brentq(score, 1e-12, k / n), abs=1e-9)
    assert hi == pytest.approx(brentq(score, k / n, 1 - 1e-12), abs=1e-9)


def test_wilson_interval_of_nothing_is_everything():
    assert wilson_interval(0, 0) == (0.0, 1.0)


def test_wilson_interval_holds_the_rate_and_ends_exactly_at_0_and_1():
    # The success plots draw rate - low and high - rate as error bars: never negative.
    for n in range(1, 300):
        assert wilson_interval(0, n)[0] == 0.0 and wilson_interval(n, n)[1] == 1.0
        for k in range(n + 1):
            lo, hi = wilson_interval(k, n)
            assert 0.0 <= lo <= k / n <= hi <= 1.0


# --- the randomization spec ------------------------------------------------------------

BAD_SPECS = {
    "typo": ("perturbation: {mas_scale: [0.9, 1.1]}\n",
             "perturbation.mas_scale: unknown key (did you mean 'mass_scale'?)"),
    "reversed": ("perturbation: {mass_scale: [1.1, 0.9]}\n",
                 "perturbation.mass_scale[1]: must be at least the range's min (1.1), got 0.9"),
    "not_a_range": ("perturbation: {friction_scale: 0.8}\n",
                    "perturbation.friction_scale: must be a range [min, max], got 0.8"),
    "three_ends": ("sensors: {noise_scale: [0, 1, 2]}\n",
                   "sensors.noise_scale: must be a range [min, max]"),
    "zero_mass": ("perturbation: {mass_scale: [0.0, 1.0]}\n",
                  "perturbation.mass_scale[0]: must be at least 0.5, got 0.0"),
    "beyond_the_key": ("perturbation: {friction_scale: [0.5, 6.0]}\n",
                       "perturbation.friction_scale[1]: must be at most 5, got 6.0"),
    "vector_check": ("perturbation: {com_offset_m: [[0, 0.3], [0, 0], [0, 0]]}\n",
                     "perturbation.com_offset_m: the ranges' max ends: must be within 0.2 m"),
    "vector_of_two": ("perturbation: {com_offset_m: [[0, 1], [0, 1]]}\n",
                      "perturbation.com_offset_m: must be a list of 3 ranges"),
    "latency": ("sensors: {latency_ms: [0, 60]}\n",
                "sensors.latency_ms[1]: must be at most 50, got 60"),
    "latency_float": ("sensors: {latency_ms: [0, 1.5]}\n", "sensors.latency_ms[1]:"),
    "nan": ("sensors: {noise_scale: [0, .nan]}\n",
            "sensors.noise_scale[1]: must be a finite number"),
    "command_latency": ("sensors: {command_latency_ms: [1, 11]}\n",
                        "sensors.command_latency_ms[1]: must be at most 10, got 11"),
    "push_magnitude": ("pushes: {duration_s: [0.1, 0.2]}\n",
                       "pushes.force_n: missing required key"),
    "push_body": ("pushes: {force_n: [1, 2], duration_s: [0.1, 0.2], body: head}\n",
                  "pushes.body: must be a robot body"),
    "push_time": ("pushes: {force_n: [1, 2], duration_s: [0.1, 0.2], t_fraction: [0.5, 1.5]}\n",
                  "pushes.t_fraction[1]: must be at most 1, got 1.5"),
    "top_level": ("- mass_scale\n", "the top level must be a mapping of keys, got list"),
    "malformed": ("perturbation: {mass_scale: [0.9, 1.1\n", "malformed YAML"),
    "duplicate": ("sensors: {}\nsensors: {}\n", "duplicate key 'sensors'"),
}


@pytest.mark.parametrize("name", sorted(BAD_SPECS))
def test_bad_spec_is_one_line_naming_file_and_key(tmp_path, name):
    text, expected = BAD_SPECS[name]
    path = tmp_path / f"{name}.yaml"
    path.write_text(text)
    with pytest.raises(CampaignError) as info:
        load_spec(path)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(f"{path}: ")
    assert expected in message


def test_missing_spec_file(tmp_path):
    with pytest.raises(CampaignError, match=r"nope\.yaml: file not found$"):
        load_spec(tmp_path / "nope.yaml")


def test_empty_spec_randomizes_nothing(tmp_path, tiny):
    path = tmp_path / "empty.yaml"
    path.write_text("# nothing\n")
    spec = load_spec(path)
    assert spec == RandomizationSpec()
    (trial,) = make_trials(tiny[0], spec, 1, seed=0)
    assert trial.draw == {}
    assert trial.scenario.model_dump(exclude={"seed"}) == tiny[0].model_dump(exclude={"seed"})


def test_docs_show_the_default_spec():
    text = DOCS.read_text()
    blocks = re.findall(r"```yaml\n(.*?)```", text, flags=re.S)
    assert yaml.safe_load(blocks[0]) == yaml.safe_load(DEFAULT_SPEC_YAML)
    for block in blocks:  # every example spec in the docs is valid
        RandomizationSpec.model_validate(yaml.safe_load(block))
    for key in (*RandomizationSpec.model_fields, *PerturbationSpec.model_fields,
                *SensorSpec.model_fields, *PushSpec.model_fields):
        assert f"`{key}`" in text, f"docs/campaigns.md does not document {key}"


def test_the_spec_has_a_range_for_each_numeric_scenario_key():
    for spec, model in ((PerturbationSpec, Perturbation), (SensorSpec, Sensors)):
        numeric = [k for k, f in model.model_fields.items() if numeric_key(f.annotation)]
        assert list(spec.model_fields) == numeric
        for key in numeric:
            assert spec.model_fields[key].description == model.model_fields[key].description


def _bounds(info) -> dict[str, float]:
    return {b: getattr(m, b) for m in info.metadata for b in ("ge", "gt", "le", "lt")
            if getattr(m, b, None) is not None}


@pytest.mark.parametrize("group", ["perturbation", "sensors"])
def test_each_range_end_is_held_to_its_scenario_key_bounds(group, tmp_path):
    # The key's default is a value it accepts; a step past any bound of the key is not.
    def load(ranges):
        path = tmp_path / "spec.yaml"
        path.write_text(yaml.safe_dump({group: ranges}))
        return load_spec(path)

    model = {"perturbation": Perturbation, "sensors": Sensors}[group]
    checked = 0
    for key, info in model.model_fields.items():
        kind = numeric_key(info.annotation)
        if kind is None or kind[1]:
            continue
        d = info.default
        if d is None:  # set by the sensor model (the latencies): the lowest value accepted
            d = _bounds(info)["ge"]
        load({key: [d, d]})
        for bound, value in _bounds(info).items():
            end, beyond = (0, value - 1) if bound in ("ge", "gt") else (1, value + 1)
            rng = [beyond, d] if end == 0 else [d, beyond]
            with pytest.raises(CampaignError, match=re.escape(f"{group}.{key}[{end}]: must be")):
                load({key: rng})
            checked += 1
    assert checked >= 3


def test_the_split_draws_the_trials_main_drew():
    # The spec and the draws moved into eval/campaign/; main's draws of a fixed seed,
    # recorded before the move, must come out unchanged, to the last bit.
    golden = json.loads((Path(__file__).parent / "data" / "campaign_draws_main.json")
                        .read_text())
    spec = RandomizationSpec.model_validate(yaml.safe_load(golden["spec"]))
    # Push times are drawn over the run: the scenario as long as when they were recorded.
    scenario = load_scenario(golden["scenario"]).model_copy(update={"duration_s": 10.0})
    trials = make_trials(scenario, spec, len(golden["trials"]), golden["seed"])
    assert [{"index": t.index, "seed": t.seed, "draw": t.draw} for t in trials] == \
        golden["trials"]
    assert any(t.draw["push_count"] == 2 for t in trials)


# --- drawing trials --------------------------------------------------------------------


def test_draws_are_seeded_within_their_ranges_and_applied(tiny):
    scenario, spec = tiny
    spec = default_spec()
    trials = make_trials(scenario, spec, 50, seed=11)
    assert [t.draw for t in trials] == [t.draw for t in make_trials(scenario, spec, 50, seed=11)]
    assert trials[0].draw != make_trials(scenario, spec, 1, seed=12)[0].draw
    # Trial k depends on (seed, k) only: a shorter campaign draws the same first trials.
    assert [t.draw for t in make_trials(scenario, spec, 3, seed=11)] == [
        t.draw for t in trials[:3]]
    assert len({t.seed for t in trials}) == 50
    for t in trials:
        p, s = t.scenario.robot.perturbation, t.scenario.sensors
        assert t.scenario.seed == t.seed
        assert 0.95 <= p.mass_scale <= 1.05 and p.mass_scale == t.draw["mass_scale"]
        assert all(abs(c) <= 0.01 for c in p.com_offset_m)
        assert p.com_offset_m[1] == t.draw["com_offset_y_m"]
        assert 0.7 <= p.friction_scale <= 1.3 and 0.9 <= p.torque_limit_scale <= 1.0
        assert 0 <= s.latency_ms <= 15 and s.latency_ms == t.draw["latency_ms"]
        assert s.command_latency_ms in (1, 2) and s.model == "realistic"
        assert 1.0 <= s.noise_scale <= 1.5
        assert all(abs(b) <= 0.00087 for b in s.gyro_bias_radps)
        drawn = t.scenario.disturbances.pushes[1:]  # after the scenario's own push
        assert t.scenario.disturbances.pushes[0] == scenario.disturbances.pushes[0]
        assert len(drawn) == t.draw["push_count"] <= 1
        for push in drawn:
            assert 0.2 * 0.3 <= push.t_s <= 0.8 * 0.3 and 0.1 <= push.duration_s <= 0.2
            assert 20.0 <= math.hypot(*push.force_n[:2]) <= 50.0 and push.force_n[2] == 0.0
    assert min(t.draw["latency_ms"] for t in trials) <= 1
    assert max(t.draw["latency_ms"] for t in trials) >= 14
    assert {t.draw["push_count"] for t in trials} == {0, 1}
    azimuths = [math.atan2(p.force_n[1], p.force_n[0]) for t in trials
                for p in t.scenario.disturbances.pushes[1:]]
    assert min(azimuths) < -math.pi / 2 and max(azimuths) > math.pi / 2  # all directions


def test_a_null_spec_key_keeps_the_scenario_value(tiny):
    scenario = tiny[0].model_copy(update={"robot": tiny[0].robot.model_copy(update={
        "perturbation": tiny[0].robot.perturbation.model_copy(update={"mass_scale": 1.3})})})
    spec = RandomizationSpec.model_validate({"perturbation": {"friction_scale": [0.5, 0.6]}})
    (trial,) = make_trials(scenario, spec, 1, seed=0)
    assert trial.scenario.robot.perturbation.mass_scale == 1.3
    assert 0.5 <= trial.scenario.robot.perturbation.friction_scale <= 0.6
    assert set(trial.draw) == {"friction_scale"}


def test_a_draw_the_scenario_refuses_is_a_campaign_error(tiny):
    # Only a spec built without validation can draw this; the re-validation catches it.
    spec = RandomizationSpec.model_construct(
        perturbation=PerturbationSpec.model_construct(mass_scale=(-2.0, -1.0)),
        sensors=SensorSpec.model_construct(), pushes=None)
    with pytest.raises(CampaignError, match=r"^trial 0: .*robot\.perturbation\.mass_scale: "
                                            r"must be at least 0.5"):
        make_trials(tiny[0], spec, 1, seed=0)


def test_scenario_yaml_round_trips_every_builtin(tmp_path):
    for name in ("crawl_rest", "passive_fall"):
        scenario = load_scenario(name)
        path = tmp_path / f"{name}.yaml"
        path.write_text(scenario_yaml(scenario))
        assert load_scenario(path).model_dump(exclude={"source"}) == scenario.model_dump(
            exclude={"source"})


def test_scenario_yaml_is_the_text_of_pyyamls_own_emitter():
    # libyaml's emitter writes the files where PyYAML has it; every built-in and a draw
    # of each (floats of every size, pushes, offsets) must come out as the Python one's.
    if SAFE_DUMPER is yaml.SafeDumper:
        pytest.skip("PyYAML without libyaml: the Python emitter is the one in use")
    for name in builtin_names():
        base = load_scenario(name)
        for scenario in (base, make_trials(base, default_spec(), 1, seed=3)[0].scenario):
            data = scenario.model_dump(mode="json", exclude={"name", "source"},
                                       exclude_none=True)
            assert scenario_yaml(scenario) == yaml.dump(
                data, Dumper=yaml.SafeDumper, sort_keys=False, allow_unicode=True,
                default_flow_style=None, width=10**6), name


def test_trials_in_one_worker_share_no_robot():
    # A worker runs trial after trial in one process, with what is designed once per
    # process cached (the config types' hints, the CoM height filters' band). Two
    # trials of different robots built there one after the other: each simulated robot
    # is its own draw, the controllers the nominal model's with each trial's bus.
    base = load_scenario("kneel")
    a, b = (t.scenario for t in make_trials(base, default_spec(), 2, seed=11))
    pa, pb = (a.robot.perturbation, b.robot.perturbation)
    assert pa.mass_scale != pb.mass_scale and pa.link_length_scale != pb.link_length_scale
    loops = [prepare(s) for s in (a, b)]
    masses = [float(loop.robot.model.body_mass.sum()) for loop in loops]
    assert masses[0] / masses[1] == pytest.approx(pa.mass_scale / pb.mass_scale, rel=1e-12)
    nominal_mass = Dynamics().total_mass_kg
    thighs = [loop.robot.params.geometry.thigh for loop in loops]
    assert thighs[0] / thighs[1] == pytest.approx(pa.link_length_scale / pb.link_length_scale)
    sups = [loop.controller for loop in loops]
    assert all(s.dynamics.total_mass_kg == nominal_mass for s in sups)
    assert sups[0].dynamics is not sups[1].dynamics
    assert [s.estimator.config.command_latency_s for s in sups] == [
        a.sensors.command_latency_ms * 1e-3, b.sensors.command_latency_ms * 1e-3]
    ids = [s.controller(Mode.BALANCE).com_height for s in sups]
    assert np.array_equal(ids[0]._sos, ids[1]._sos)
    assert not np.shares_memory(ids[0]._sos, ids[1]._sos)
    assert not np.shares_memory(ids[0]._filters, ids[1]._filters)
    # The band's sections shared within the process cannot be written into ...
    sections = band_filters(ids[0].config, 0.001)
    assert sections[0] is band_filters(ComHeightConfig(), 0.001)[0]
    with pytest.raises(ValueError, match="read-only"):
        sections[0][0, 0] = 0.0
    # ... and another band or period is designed anew.
    assert not np.array_equal(band_filters(ComHeightConfig(sway_hz=2.0), 0.001)[0],
                              sections[0])
    assert not np.array_equal(band_filters(ComHeightConfig(), 0.002)[0], sections[0])


# --- a small campaign ------------------------------------------------------------------


def _check_campaign(result, spec: RandomizationSpec) -> None:
    out = result.out_dir
    table = pq.read_table(out / "trials.parquet").to_pylist()
    summary = json.loads((out / "summary.json").read_text())
    assert [r["trial"] for r in table] == list(range(N_TRIALS)) and table == result.rows
    assert summary["trials_run"] == N_TRIALS and not summary["interrupted"]
    pushed = [r["push_count"] == 1 for r in table]
    assert any(pushed) and not all(pushed), "pick a SEED with both kinds of trial"
    for row, trial_dir in zip(table, sorted((out / "trials").iterdir()), strict=True):
        metrics = json.loads((trial_dir / "metrics.json").read_text())
        scenario = load_scenario(trial_dir / "tiny.yaml")
        assert scenario.seed == row["seed"] == metrics["seed"]
        assert scenario.robot.perturbation.mass_scale == row["mass_scale"]
        assert scenario.sensors.latency_ms == row["latency_ms"]
        lo, hi = spec.perturbation.friction_scale
        assert lo <= row["friction_scale"] <= hi
        for key in ("success", "completed", "fell", "drift_m", "body_contacts"):
            assert row[key] == metrics[key]
        # The robot stays put unless the 2000 N push hits it.
        assert row["success"] == (row["push_count"] == 0) == (row["drift_m"] <= 0.01)
        assert row["completed"] and row["sim_time_s"] == pytest.approx(0.3)
        # Telemetry is kept for failing trials only.
        assert (trial_dir / "telemetry.parquet").exists() == (not row["success"])
        assert row["failed_expectations"] == ("" if row["success"] else "drift_m")
    ok = sum(r["success"] for r in table)
    assert summary["success"]["count"] == ok
    assert summary["success"]["rate"] == ok / N_TRIALS
    assert summary["success"]["wilson95"] == list(wilson_interval(ok, N_TRIALS))
    drift = [r["drift_m"] for r in table]
    assert summary["metrics"]["drift_m"]["p50"] == pytest.approx(np.median(drift))
    assert summary["metrics"]["drift_m"]["p95"] <= max(drift)
    failures = {f["trial"]: f for f in summary["failures"]}
    assert set(failures) == {r["trial"] for r in table if not r["success"]}
    for k, f in failures.items():
        assert f["seed"] == table[k]["seed"] and f["failed"] == "drift_m"
        assert f["reproduce"] == (f"wheelleg run {(out / 'trials').resolve()}/{k:04d}/tiny.yaml "
                                  f"--seed {f['seed']}")
    _check_report(result, table, summary)
    assert result.exit_code == 1


def _check_report(result, table, summary) -> None:
    """The report page: its summary, failures and metric table agree with summary.json,
    and each figure it shows is a PNG in figures/ (every one of them shown)."""
    out = result.out_dir
    assert result.report == out / "report.html" and not (out / "plots").exists()
    md = (out / "report.md").read_text()
    page = (out / "report.html").read_text()
    ok, n = summary["success"]["count"], summary["trials_run"]
    lo, hi = summary["success"]["wilson95"]
    assert f"| succeeded | {ok} ({100 * ok / n:.1f} %) |" in md
    assert f"| Wilson 95 % interval | {100 * lo:.1f}-{100 * hi:.1f} % |" in md
    for f in summary["failures"]:
        row = table[f["trial"]]
        cause = f"drift_m: drift_m = {row['drift_m']:.4g} (expected <= 0.01)"
        assert f"| {f['trial']} | {f['seed']} | {cause} | {f['reproduce']} |" in md
    drift = summary["metrics"]["drift_m"]
    assert (f"| drift_m | m | {drift['p5']:.4g} | {drift['p50']:.4g} | {drift['p95']:.4g} | "
            f"{drift['n']} |") in md
    shown = re.findall(r"!\[[^]]*\]\((figures/[^)]+)\)", md)
    assert shown == re.findall(r"<img src='(figures/[^']+)'", page)
    assert sorted(shown) == sorted(f"figures/{p.name}" for p in (out / "figures").iterdir())
    judged = md.split("## Judged metrics")[1].split("\n## ")[0]
    assert "figures/hist_drift_m.png" in judged  # the one numeric metric the scenario bounds
    assert {"figures/success_vs_mass_scale.png", "figures/success_vs_push_count.png",
            "figures/hist_body_contacts.png"} <= set(shown)
    from PIL import Image

    for name in shown:
        with Image.open(out / name) as image:
            assert image.format == "PNG" and image.size == (500, 350)


@pytest.mark.parametrize(("key", "expected"), [
    ("drift_m", "m"), ("v_rmse_mps", "m/s"), ("yaw_rate_rmse_radps", "rad/s"),
    ("imu_accel_noise_mps2", "m/s²"), ("latency_ms", "ms"), ("control_cycle_us_p99", "µs"),
    ("push_impulse_max_ns", "N s"), ("push_force_max_n", "N"), ("fall_time_s", "s"),
    ("mass_scale", "-"), ("body_contacts", "count"), ("push_count", "count"),
    ("pitch_max_abs_rad", "rad"), ("realtime_factor", None),
])
def test_axis_units_come_from_the_key(key, expected):
    assert unit(key) == expected
    assert label(key) == (f"{key} [{expected}]" if expected else key)


def test_local_campaign_writes_consistent_results(local_campaign, tiny):
    _check_campaign(local_campaign, tiny[1])
    assert local_campaign.summary["backend"] == "local"
    assert local_campaign.summary["workers"] == 2


def test_ray_campaign_gives_the_local_results(local_campaign, tiny, tmp_path):
    ray = pytest.importorskip("ray", reason="ray is not installed (the [ray] extra)")
    scenario, spec = tiny
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        result = run_campaign(scenario, N_TRIALS, tmp_path / "ray", spec=spec, seed=SEED,
                              backend="ray", progress=False)
    finally:
        ray.shutdown()
    _check_campaign(result, spec)
    assert result.summary["backend"] == "ray"

    def robot_only(rows):
        return [{k: v for k, v in r.items() if k not in TIMING_METRICS} for r in rows]

    assert robot_only(result.rows) == robot_only(local_campaign.rows)


def test_a_trial_reproduces_from_its_scenario_file(local_campaign, tmp_path, capsys):
    failed = local_campaign.summary["failures"][0]
    trial_dir = Path(failed["run_dir"])
    args = failed["reproduce"].split()[1:]  # wheelleg run <file> --seed S
    assert main([*args, "--out", str(tmp_path / "again")]) == 1
    capsys.readouterr()
    first = json.loads((trial_dir / "metrics.json").read_text())
    again = json.loads((tmp_path / "again" / "metrics.json").read_text())
    timing = {"wall_time_s", "realtime_factor", "control_cycle_us"}
    assert {k: v for k, v in again.items() if k not in timing} == {
        k: v for k, v in first.items() if k not in timing}
    # Without --seed too: the file's seed is the trial's.
    assert main(["run", args[1], "--out", str(tmp_path / "plain")]) == 1
    capsys.readouterr()
    plain = json.loads((tmp_path / "plain" / "metrics.json").read_text())
    assert plain["drift_m"] == first["drift_m"] and plain["seed"] == first["seed"]


# --- the command line ------------------------------------------------------------------


@pytest.mark.parametrize(("extra", "expected"), [
    (["--trials", "0"], "--trials: must be at least 1, got 0"),
    (["--trials", "2", "--workers", "0"], "--workers: must be at least 1, got 0"),
    (["--trials", "2", "--address", "1.2.3.4:6379"], "--address: only with --backend ray"),
    (["--trials", "2", "--randomize", "SPEC"], "bad.yaml: perturbation.mass_scale: "
                                               "must be a range"),
])
def test_campaign_bad_input_is_one_line_exit_2(tmp_path, capsys, extra, expected):
    (tmp_path / "bad.yaml").write_text("perturbation: {mass_scale: 1.0}\n")
    (tmp_path / "tiny.yaml").write_text(TINY)
    out = tmp_path / "out"
    extra = [str(tmp_path / "bad.yaml") if a == "SPEC" else a for a in extra]
    code = main(["campaign", str(tmp_path / "tiny.yaml"), "--out", str(out), *extra])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and expected in err
    assert not out.exists()


def test_campaign_refuses_a_used_folder(tmp_path, capsys):
    (tmp_path / "tiny.yaml").write_text(TINY)
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "old.txt").write_text("x")
    code = main(["campaign", str(tmp_path / "tiny.yaml"), "--trials", "1",
                 "--out", str(tmp_path / "out")])
    assert code == 2 and "already exists and is not an empty folder" in capsys.readouterr().err
