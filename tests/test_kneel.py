"""Kneeling down from balance (paper, Section 4.1.2, Experiment 5.3): the knee-contact
detector, the kneeling metrics on hand-made telemetry, and the whole kneel in closed loop
on the simulated robot."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from closed_loop import closed_loop, still_observation
from wheelleg.control.balance import BalanceConfig, BalanceController
from wheelleg.control.estimator import IDX, Estimator
from wheelleg.control.kneel import PHASES, KneelConfig, KneelController
from wheelleg.control.posture import initial_posture
from wheelleg.control.types import Mode, OperatorCommand
from wheelleg.eval.kneel_metrics import kneel_metrics
from wheelleg.models.kneel import kneel_target, stable_region
from wheelleg.robot.dynamics import Dynamics
from wheelleg.robot.joints import N_ACTUATED, WHEELS
from wheelleg.robot.params import DEFAULT
from wheelleg.robot.rotations import pitch_quat
from wheelleg.scenarios.schema import Scenario
from wheelleg.sim.simulation import Simulation
from wheelleg.viz.plots import plot_com

G = DEFAULT.geometry
KNEEL = kneel_target(DEFAULT)
REGION = stable_region(DEFAULT)


def controller() -> KneelController:
    estimator = Estimator(Dynamics())
    return KneelController(estimator, BalanceController(estimator))


def pitch_to(ctl: KneelController, q: np.ndarray, start: float, end: float, t0: float,
             seconds: float = 0.5) -> float:
    """The robot pitching at a constant rate from `start` to `end` [rad] over `seconds`,
    read by the controller's estimator; the time at the end [s]."""
    n = round(seconds / 1e-3)
    rate = (end - start) / seconds
    for k in range(1, n + 1):
        ctl.estimator.update(still_observation(q, start + rate * k * 1e-3, t0 + k * 1e-3,
                                               rate))
    return t0 + n * 1e-3


# -- the knee-contact detector and the controller's start ------------------------------


def test_knee_clearance_is_the_pad_height_from_attitude_and_joints():
    ctl = controller()
    ctl.estimator.update(still_observation(KNEEL.q_rad, KNEEL.torso_pitch_rad))
    assert ctl.knee_clearance() == pytest.approx(0.0, abs=1e-4)
    # Standing, against MuJoCo's own placement of the same posture.
    q, pitch = initial_posture("stand", Dynamics())
    sim = Simulation(Scenario.model_validate({"description": "t", "duration_s": 1.0}))
    sim.place(q, pitch)
    pads = [sim.data.geom_xpos[mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_GEOM,
                                                 f"{s}_knee")][2] for s in DEFAULT.sides]
    ctl = controller()
    ctl.estimator.update(still_observation(q, pitch))
    assert ctl.knee_clearance() == pytest.approx(min(pads) - G.knee_pad_radius, abs=1e-6)
    assert ctl.knee_clearance() > 0.3


def test_start_holds_the_kneeling_posture_when_the_knees_are_down():
    ctl = controller()
    ctl.start(still_observation(KNEEL.q_rad, KNEEL.torso_pitch_rad))
    assert ctl.phase == "kneeling"
    cmd = ctl.step(still_observation(KNEEL.q_rad, KNEEL.torso_pitch_rad, 0.001),
                   OperatorCommand())
    body = [i for i in range(N_ACTUATED) if "wheel" not in DEFAULT.actuated_joints[i].name]
    np.testing.assert_allclose(cmd.q_ref[body], np.asarray(KNEEL.q_rad)[body])
    # The feed-forward carries the weight on wheels and knee pads: with it the PD has
    # nothing to correct in the still, exact posture.
    dyn = Dynamics()
    dyn.update(pitch_quat(KNEEL.torso_pitch_rad), np.asarray(KNEEL.q_rad))
    tau, f = dyn.support_torques([f"{s}_{k}" for s in DEFAULT.sides for k in ("wheel", "knee")])
    np.testing.assert_allclose(cmd.tau_ff[body], tau[body], atol=1e-9)
    assert f.sum() == pytest.approx(DEFAULT.total_mass_kg * 9.81, rel=1e-9)
    standing = controller()
    q, pitch = initial_posture("stand", Dynamics())
    standing.start(still_observation(q, pitch))
    assert standing.phase == "lower"


def test_falling_backward_while_tipping_is_a_failed_kneel():
    ctl = controller()
    q, _ = initial_posture("stand", Dynamics())
    ctl.start(still_observation(q, 0.0))
    t = pitch_to(ctl, q, 0.0, -1.0, 0.0)  # leaning far back
    assert not ctl.falling()  # still lowering on the balance controller: its own check
    ctl.phase = "tip"
    assert ctl.falling()
    pitch_to(ctl, q, -1.0, 0.0, t)
    assert not ctl.falling()


def test_rocked_back_onto_its_wheels_the_wheels_roll_back_under_it():
    """Kneeling, then rocking back about the axle at 0.6 rad/s until the pads are 7 cm
    up and the CoM 6 cm ahead of the axle, heading back: the wheels are asked to roll
    back by the speed that puts the capture point where the kneeling posture's CoM rests
    again; on the pads they stay where they are."""
    ctl, c = controller(), KneelConfig()
    q, pitch = np.asarray(KNEEL.q_rad), KNEEL.torso_pitch_rad
    ctl.start(still_observation(q, pitch))
    cmd = ctl.step(still_observation(q, pitch, 0.001), OperatorCommand())
    wheels = list(WHEELS)
    np.testing.assert_array_equal(cmd.dq_ref[wheels], 0.0)
    t = pitch_to(ctl, q, pitch, pitch - 0.2, 0.001, seconds=0.3)
    rolled = q.copy()
    rolled[wheels] = -0.4  # the wheels have turned back against the calves
    obs = still_observation(rolled, pitch - 0.2, t + 0.001, -0.2 / 0.3)
    obs.dq[wheels] = (-0.3, -0.3)  # and still turn, which the ask adds to
    cmd = ctl.step(obs, OperatorCommand())
    x = ctl.estimator.x
    T = np.sqrt(x[IDX["com_z_m"]] / 9.81)
    short = KNEEL.com_m[0] - (x[IDX["com_x_m"]] + x[IDX["com_vx_mps"]] * T)
    assert ctl.knee_clearance() > 0.05 and 0.0 < x[IDX["com_x_m"]] < 0.08
    assert short > 0.01
    np.testing.assert_allclose(cmd.dq_ref[wheels], -0.3 - short / (T * G.wheel_radius))
    np.testing.assert_allclose(cmd.q_ref[wheels], -0.4)  # the speed gain alone acts
    # Back on the pads, still: the wheels stop where they are.
    t = pitch_to(ctl, rolled, pitch - 0.2, pitch, t + 0.001, seconds=0.3)
    for k in range(1, 300):
        ctl.estimator.update(still_observation(rolled, pitch, t + k * 1e-3))
    assert ctl.knee_clearance() < c.contact_clearance_m
    cmd = ctl.step(still_observation(rolled, pitch, t + 0.3), OperatorCommand())
    np.testing.assert_array_equal(cmd.dq_ref[wheels], 0.0)
    np.testing.assert_allclose(cmd.q_ref[wheels], -0.4)


def test_landed_and_rocked_back_over_the_wheels_is_a_failed_kneel():
    """Landed from the fall, the robot tilting back past the balance's fall tilt behind
    the axle has gone over its wheels, which the kneel says; placed kneeling (no fall),
    the same tilt is not judged so."""
    q, pitch = np.asarray(KNEEL.q_rad), KNEEL.torso_pitch_rad
    for landed in (True, False):
        ctl = controller()
        ctl.start(still_observation(q, pitch))
        ctl.impact_com_velocity_mps = (0.6, 0.0) if landed else None
        t = pitch_to(ctl, q, pitch, pitch - 0.9, 0.0)
        assert not ctl.falling()  # rocking back, the CoM still ahead of the fall tilt
        pitch_to(ctl, q, pitch - 0.9, pitch - 1.3, t)
        assert ctl.estimator.x[IDX["theta_rad"]] < -BalanceConfig().fall_theta_rad
        assert ctl.falling() is landed
        said = [e.message for e in ctl.events]
        assert any(m.startswith("kneel: back over the wheels") for m in said) is landed


def test_the_lowering_height_must_be_a_balanced_stance():
    estimator = Estimator(Dynamics())
    with pytest.raises(ValueError, match="outside the balanced stances"):
        KneelController(estimator, BalanceController(estimator),
                        KneelConfig(lower_com_height_m=BalanceConfig().h_min_m - 0.01))


# -- the metrics, on hand-made telemetry ----------------------------------------------


def hand_made_telemetry() -> dict[str, np.ndarray]:
    """3 s at 1 kHz: the CoM moves forward and down until the knees touch at 1.0 s,
    rings, and rests from 1.5 s at x = 0.10 m, z = 0.24 m."""
    t = np.arange(3000) * 1e-3
    x = np.where(t < 1.0, 0.1 * t, 0.1 + 0.01 * np.exp(-(t - 1.0) / 0.1)
                 * np.cos(40 * (t - 1.0)))
    x[t >= 1.5] = 0.1
    z = np.where(t < 1.0, 0.34 - 0.1 * t, 0.24)
    tel = {"time_s": t, "mode": np.array(["kneel"] * t.size), "com_x_m": x, "com_z_m": z,
           "com_vx_mps": np.gradient(x, t), "com_vz_mps": np.gradient(z, t),
           "contacts_knee": (t >= 1.0).astype(float),
           "knee_force_n": np.where(t >= 1.0, 170.0, 0.0)}
    tel["knee_force_n"][1005] = 900.0
    for side in DEFAULT.sides:
        tel[f"foot_{side}_wrist_wheel_z_m"] = np.full(t.size, 0.2)
    return tel


def test_kneel_metrics_from_hand_made_telemetry():
    scenario = Scenario.model_validate({"description": "t", "duration_s": 3.0, "operator": {
        "timeline": [{"t_s": 0.2, "request": "kneel"}]}})
    tel = hand_made_telemetry()
    m = kneel_metrics(tel, scenario)
    assert m["kneel_com_x_m"] == pytest.approx(0.1)
    assert m["stable_region_m"] == pytest.approx(list(REGION))
    assert m["kneel_margin_rear_m"] == pytest.approx(0.1 - REGION[0])
    assert m["kneel_margin_front_m"] == pytest.approx(REGION[1] - 0.1)
    assert m["kneel_margin_paper_m"] == pytest.approx(0.1 - 0.078)
    assert m["impact_vx_mps"] == pytest.approx(tel["com_vx_mps"][1000])
    assert m["impact_vz_mps"] == pytest.approx(tel["com_vz_mps"][1000])
    assert m["knee_impact_force_peak_N"] == 900.0
    assert m["knee_impact_force_peak_bw"] == pytest.approx(900.0 / (55.0 * 9.81))
    # The ringing decays below 2 mm at exp(-t / 0.1) = 0.2, t = 0.161 s (at a cosine
    # peak); the last excursion beyond it ends just after.
    assert 0.14 < m["settle_time_s"] < 0.17
    assert m["wrist_wheel_contacts"] == 0
    tel["foot_left_wrist_wheel_z_m"][2000:2100] = 0.0
    assert kneel_metrics(tel, scenario)["wrist_wheel_contacts"] == 1
    del tel["knee_force_n"]
    assert kneel_metrics(tel, scenario)["knee_impact_force_peak_N"] is None
    assert kneel_metrics(tel, scenario)["knee_impact_force_peak_bw"] is None


# -- closed loop -------------------------------------------------------------------------


def test_kneels_from_balanced_standing_onto_wheels_and_knee_pads(tmp_path):
    scenario = Scenario.model_validate({
        "description": "test", "duration_s": 9.0,
        "robot": {"initial": {"mode": "balance", "pose": "stand"}},
        "operator": {"timeline": [{"t_s": 0.0, "request": "kneel"}]}})
    loop, tel = closed_loop(scenario, telemetry=tmp_path / "telemetry.parquet")
    ctl = loop.controller.controller(Mode.KNEEL)
    assert (tel["mode"] == "kneel").all()
    m = kneel_metrics(tel, scenario)
    # The CoM rests in the stable region (24) with 20 mm to spare at both ends.
    p_min, p_max = m["stable_region_m"]
    assert p_min + 0.02 <= m["kneel_com_x_m"] <= p_max - 0.02
    assert m["kneel_com_x_m"] > 0.078  # the paper's figure
    # A soft landing: the CoM comes down at most 0.5 m/s when the pads touch, and the
    # pads take at most 2.5 times the robot's weight (stiff legs: 3.5).
    assert abs(m["impact_vz_mps"]) <= 0.5
    assert m["knee_impact_force_peak_bw"] <= 2.5
    assert m["settle_time_s"] is not None and m["settle_time_s"] < 2.0
    # Only the wheels and knee pads touch the ground, and at the end both do.
    assert tel["contacts_body"].max() == 0 and tel["contacts_floor_hit"].max() == 0
    assert m["wrist_wheel_contacts"] == 0
    end = tel["time_s"] > tel["time_s"][-1] - 0.5
    for side in DEFAULT.sides:
        for foot in ("wheel", "knee"):
            assert np.abs(tel[f"foot_{side}_{foot}_z_m"][end]).max() < 0.005
    # The controller went through its phases, saw the contact from its own estimate
    # and settled.
    assert ctl.phase == PHASES[-1] and ctl.done
    i = np.flatnonzero(tel["contacts_knee"] > 0)[0]
    assert ctl.impact_com_velocity_mps == pytest.approx(
        (tel["com_vx_mps"][i], tel["com_vz_mps"][i]), abs=0.1)
    # Kneeling, the pads carry what the static model says they carry.
    dyn = Dynamics()
    dyn.update(pitch_quat(KNEEL.torso_pitch_rad), np.asarray(KNEEL.q_rad))
    _, f = dyn.support_torques([f"{s}_{k}" for k in ("wheel", "knee") for s in DEFAULT.sides])
    assert tel["knee_force_n"][end].mean() == pytest.approx(f[2:].sum(), rel=0.1)
    assert m["knee_impact_force_peak_N"] > f[2:].sum()
    plot_com(tel, tmp_path / "kneel.png", "kneel", tuple(m["stable_region_m"]))
    assert (tmp_path / "kneel.png").stat().st_size > 10_000
