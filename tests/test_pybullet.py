"""The second physics engine (`--engine pybullet`): the robot PyBullet builds from the
exported URDF is MuJoCo's (mass, CoM, every body frame), its sensors read alike at rest,
the same balance controller keeps it up, and what it cannot run is refused."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pybullet", reason="the pybullet package is not installed "
                                       "(pip install 'wheelleg[pybullet]')")

from closed_loop import closed_loop, scissor_rate
from wheelleg.cli import main
from wheelleg.control.events import EventList
from wheelleg.eval.campaign import RandomizationSpec, run_campaign
from wheelleg.eval.campaign.stats import reproduce_command
from wheelleg.eval.metrics import generic_metrics
from wheelleg.eval.runner import prepare
from wheelleg.robot.params import DEFAULT
from wheelleg.scenarios.schema import Scenario

TRUTH = ["com_world_x_m", "com_world_y_m", "com_world_z_m", "com_height_m", "base_z_m",
         *(f"foot_{s}_{part}_{k}_m" for s in DEFAULT.sides
           for part in ("wheel", "wrist_wheel", "knee") for k in "xyz")]


def scenario(pose: str, mode: str, **extra) -> Scenario:
    return Scenario.model_validate({"description": "pybullet", "duration_s": 2.0,
                                    "robot": {"initial": {"mode": mode, "pose": pose,
                                                          "yaw_deg": 30.0, "x_m": 0.4}},
                                    **extra})


@pytest.mark.parametrize(("pose", "mode"), [("stand", "balance"), ("kneel", "kneel"),
                                            ("crawl", "crawl")])
def test_the_robot_pybullet_builds_is_mujocos(pose, mode):
    """Placed in each start pose, both engines' robots weigh 55 kg and have the same CoM
    and body frames (feet, knee pads, hips) to a micrometre: the URDF (the ankle links
    carrying the force-torque sensors) and the placement are the MJCF's."""
    sc = scenario(pose, mode, robot={"initial": {"mode": mode, "pose": pose, "yaw_deg": 30.0,
                                                 "x_m": 0.4},
                                     "perturbation": {"com_offset_m": [0.01, -0.005, 0.02]}})
    cols = {}
    for engine in ("mujoco", "pybullet"):
        robot = prepare(sc, engine=engine).robot
        truth = robot.truth()
        truth.capture(0)
        cols[engine] = truth.columns(1)
        if engine == "pybullet":
            assert robot.total_mass_kg == pytest.approx(DEFAULT.total_mass_kg, abs=1e-9)
    for key in TRUTH:
        assert cols["pybullet"][key][0] == pytest.approx(cols["mujoco"][key][0], abs=1e-6), key


def test_the_sensors_read_alike_at_rest_on_both_engines():
    """Balancing still: the IMU's specific force is g up, the ankles carry the body's
    weight, on both engines (PyBullet's within 2 % of MuJoCo's)."""
    readings = {}
    for engine in ("mujoco", "pybullet"):
        acc, ft = [], []

        def record(lp, acc=acc, ft=ft):
            if lp.observation.time_s > 1.5:
                acc.append(lp.observation.imu_accel_mps2.copy())
                ft.append(lp.observation.ankle_force_n.copy())

        closed_loop(scenario("stand", "balance"), 1.8, after_command=(record,), engine=engine)
        readings[engine] = np.mean(acc, 0), np.mean(ft, 0)
    for engine, (acc, _) in readings.items():
        np.testing.assert_allclose(acc, (0.0, 0.0, 9.81), atol=0.02, err_msg=engine)
    np.testing.assert_allclose(readings["pybullet"][1], readings["mujoco"][1],
                               rtol=0.02, atol=2.0)
    # The calf pushes each wheel assembly down with about half the body's weight.
    body_weight = (DEFAULT.total_mass_kg - 2 * (DEFAULT.masses.wheel_kg
                                                + DEFAULT.masses.ft_sensor_kg)) * 9.81
    assert readings["pybullet"][1][:, 2].sum() == pytest.approx(-body_weight, rel=0.03)


def test_a_short_balance_run_on_pybullet_stays_up(tmp_path):
    """The MuJoCo-tuned balance controller, unchanged, drives off and turns on PyBullet:
    no fall, no body contact, upright, the speed tracked, and the legs' scissoring that
    the turn's step sets off damped out within 0.4 s (a yaw loop that saw only the
    torso let it grow from 0.4 to 2.5 rad/s in that time, docs/engines.md)."""
    sc = scenario("stand", "balance", operator={"timeline": [
        {"t_s": 0.2, "v_mps": 0.6, "ramp_s": 0.5}, {"t_s": 1.0, "yaw_rate_radps": 0.4}]})
    loop, tel = closed_loop(sc, telemetry=tmp_path / "telemetry.parquet", engine="pybullet")
    m = generic_metrics(tel)
    assert not m["fell"] and m["body_contacts"] == 0
    # Leaning into the ramp's 1.2 m/s^2 takes atan(1.2 / 9.81) = 0.12 rad; no more.
    assert m["pitch_max_abs_rad"] < 0.16
    assert tel["com_height_m"].min() > 0.7
    # The speed tracked: the pendulum's lean into the ramp overshoots it by some 0.1 m/s
    # at 1.0-1.2 s on both engines, then settles.
    t, v = tel["time_s"], tel["v_mps"]
    assert v[t > 0.7].max() < 0.6 * 1.2
    assert np.abs(v[t > 1.8] - 0.6).max() < 0.03
    assert tel["yaw_rate_radps"][tel["time_s"] > 1.6].mean() == pytest.approx(0.4, abs=0.1)
    assert np.abs(scissor_rate(tel)[tel["time_s"] > 1.4]).max() < 0.1
    assert isinstance(loop.events, EventList)


def test_what_pybullet_cannot_run_is_refused(tmp_path, capsys):
    faulty = tmp_path / "faulty.yaml"
    faulty.write_text("description: f\nduration_s: 1.0\nrobot: {initial: {mode: balance, "
                      "pose: stand}}\ndisturbances: {faults: [{kind: imu_freeze, t_s: 0.5, "
                      "duration_s: 0.1}]}\n")
    assert main(["run", str(faulty), "--engine", "pybullet", "--out", str(tmp_path / "a")]) == 2
    err = capsys.readouterr().err
    assert "disturbances.faults" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "a").exists()
    assert main(["run", "balance_drive", "--engine", "pybullet", "--video",
                 "--out", str(tmp_path / "b")]) == 2
    assert "--video" in capsys.readouterr().err
    assert not (tmp_path / "b").exists()


def test_a_campaign_runs_its_trials_on_pybullet(tmp_path):
    """Every trial on the chosen engine: the crawling posture held under drawn model
    errors stays put on PyBullet too, and a failing trial's reproduce line would name
    the engine."""
    held = Scenario.model_validate({
        "name": "held", "description": "crawl posture held", "duration_s": 0.3,
        "robot": {"initial": {"mode": "hold", "pose": "crawl"}},
        "expectations": [{"metric": "fell", "equals": False},
                         {"metric": "drift_m", "max": 0.01}]})
    spec = RandomizationSpec.model_validate({"perturbation": {"mass_scale": [0.95, 1.05],
                                                              "friction_scale": [0.7, 1.3]}})
    result = run_campaign(held, 2, tmp_path / "c", spec=spec, seed=1, workers=1,
                          progress=False, engine="pybullet")
    assert result.summary["engine"] == "pybullet" and result.summary["trials_run"] == 2
    assert [r["engine"] for r in result.rows] == ["pybullet", "pybullet"]
    assert all(r["success"] and r["drift_m"] < 0.01 for r in result.rows), result.rows
    line = reproduce_command(tmp_path / "t.yaml", 3, "pybullet")
    assert line.endswith("--seed 3 --engine pybullet")
