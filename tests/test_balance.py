"""Balanced moving on two wheels, in closed loop on the simulated robot."""

from __future__ import annotations

import json

import numpy as np
import pytest

from wheelleg.control.balance import BalanceConfig, FlatReference
from wheelleg.control.types import Mode
from wheelleg.eval.runner import run_scenario
from wheelleg.eval.telemetry import read_telemetry
from wheelleg.models.wheeled_inverted_pendulum import DecoupledLinearization, WipParams
from wheelleg.robot.joints import ACTUATED
from wheelleg.robot.params import DEFAULT, GRAVITY_MPS2
from wheelleg.scenarios.schema import Scenario


def run(tmp_path, duration: float, **keys):
    body = {"description": "test", "duration_s": duration,
            "robot": {"initial": {"mode": "balance", "pose": "stand", "com_height_m": 0.72}}}
    body.update(keys)
    scenario = Scenario.model_validate(body)
    result = run_scenario(scenario, tmp_path, plots=False)
    tel = read_telemetry(tmp_path / "telemetry.parquet")
    events = [json.loads(x) for x in (tmp_path / "events.jsonl").read_text().splitlines()]
    return result.metrics, tel, events


@pytest.mark.parametrize("model", ["ideal", "realistic"])
def test_stands_still_with_the_com_over_the_axle(tmp_path, model):
    """Exact sensors leave the estimate on the truth; the real parts' noise, bias and
    1 ms each way leave the robot standing as still, a few mm/s of jitter."""
    metrics, tel, _ = run(tmp_path, 3.0, sensors={"model": model})
    assert not metrics["fell"] and metrics["body_contacts"] == 0
    assert np.abs(tel["com_x_m"]).max() < 1e-3
    settled = tel["time_s"] > 0.05  # the first steps press the tyres into the floor
    exact = model == "ideal"
    assert np.abs(tel["v_mps"][settled]).max() < (0.01 if exact else 0.02)
    # The estimator sees what really happens, to within the parts' noise.
    np.testing.assert_allclose(tel["est_theta_rad"], tel["theta_rad"],
                               atol=1e-3 if exact else 2e-3)
    np.testing.assert_allclose(tel["est_com_z_m"], tel["com_z_m"],
                               atol=1e-5 if exact else 1e-3)


def test_tracks_a_speed_command_leaning_into_the_acceleration(tmp_path):
    timeline = [{"t_s": 0.5, "v_mps": 1.0, "ramp_s": 1.0}]
    metrics, tel, _ = run(tmp_path, 5.0, operator={"timeline": timeline})
    t, v = tel["time_s"], tel["v_mps"]
    assert not metrics["fell"]
    assert np.abs(v[t > 3.5] - 1.0).max() < 0.03
    # Leans forward while accelerating (Figure 12), and stands up again at cruise.
    accel = (t > 0.8) & (t < 1.4)
    assert tel["theta_rad"][accel].mean() > 0.03
    assert np.abs(tel["theta_rad"][t > 4.0]).max() < 0.01
    np.testing.assert_allclose(tel["est_v_mps"][t > 1], v[t > 1], atol=0.02)


def test_turns_in_place(tmp_path):
    """The torso, which carries the yaw inertia and the yaw loop's measurement, turns at
    the commanded rate; the axle follows it, the legs twisted by a few degrees and
    scissoring a little at their own frequency, not winding up."""
    timeline = [{"t_s": 0.5, "yaw_rate_radps": 1.0, "ramp_s": 0.5}]
    metrics, tel, _ = run(tmp_path, 3.0, operator={"timeline": timeline})
    t = tel["time_s"]
    late = t > 2.0
    assert not metrics["fell"]
    torso, axle = np.unwrap(tel["torso_yaw_rad"]), np.unwrap(tel["yaw_w_rad"])
    assert np.abs(np.gradient(torso, t)[late] - 1.0).max() < 0.05
    assert np.abs(torso - axle)[late].max() < 0.06
    assert np.abs(tel["v_mps"][late]).max() < 0.05


def test_changes_height_keeping_the_com_over_the_axle(tmp_path):
    timeline = [{"t_s": 0.5, "com_height_m": 0.55}]
    metrics, tel, _ = run(tmp_path, 6.0, operator={"timeline": timeline})
    assert not metrics["fell"]
    assert tel["com_z_m"][-1] == pytest.approx(0.55, abs=2e-3)
    assert np.abs(tel["com_x_m"]).max() < 5e-3


def test_unreachable_height_and_stand_are_refused(tmp_path):
    timeline = [{"t_s": 0.3, "com_height_m": 0.95}, {"t_s": 0.6, "request": "stand"}]
    metrics, tel, events = run(tmp_path, 1.5, operator={"timeline": timeline})
    refused = [e for e in events if e["kind"] == "refused"]
    assert len(refused) == 2
    assert "0.950" in refused[0]["message"] and "0.340-0.730" in refused[0]["message"]
    assert "already balancing" in refused[1]["message"]
    assert not metrics["fell"] and set(tel["mode"]) == {"balance"}
    assert tel["com_z_m"][-1] == pytest.approx(0.72, abs=2e-3)


@pytest.mark.parametrize("direction", [1.0, -1.0])
def test_recovers_a_30_Ns_push(tmp_path, direction):
    push = {"t_s": 0.5, "body": "torso", "force_n": [direction * 300.0, 0.0, 0.0],
            "duration_s": 0.1, "point_m": [0.0, 0.0, 0.25]}
    metrics, tel, _ = run(tmp_path, 6.0, disturbances={"pushes": [push]})
    assert not metrics["fell"]
    assert np.sign(tel["v_mps"][600]) == direction  # pushed along, then caught
    assert abs(tel["theta_rad"][-1]) < 0.01 and abs(tel["v_mps"][-1]) < 0.05


def test_a_fall_goes_safe_and_torques_stay_within_limits(tmp_path):
    push = {"t_s": 0.5, "body": "torso", "force_n": [3000.0, 0.0, 0.0], "duration_s": 0.1,
            "point_m": [0.0, 0.0, 0.25]}
    metrics, tel, events = run(tmp_path, 3.0, disturbances={"pushes": [push]})
    assert metrics["fell"]
    faults = [e for e in events if e["kind"] == "fault"]
    assert faults and "fall detected" in faults[0]["message"]
    assert tel["mode"][-1] == "safe"
    limits = {j.name: j.torque_max_nm for j in DEFAULT.actuated_joints}
    limits.update({f"{s}_elbow": DEFAULT.elbow_curve.peak_nm for s in DEFAULT.sides})
    for name in ACTUATED:
        assert np.abs(tel[f"tau_{name}"]).max() <= limits[name] + 1e-9


def test_flat_reference_is_a_steady_acceleration_of_the_model():
    """In a long steady acceleration the reference is the equilibrium of the pitch block
    of (7): theta_dd = 0, phi_dd = a / R_w, solved here from the model's own matrices."""
    config = BalanceConfig()
    ref = FlatReference(DEFAULT, config, 0.001)
    h, I_theta, I_gamma = 0.72, 30.0, 1.2
    a = config.accel_max_mps2
    for _ in range(1900):  # 1.9 s: settled, still inside the 2 s ramp towards 3 m/s
        theta, dtheta, _, u = ref.step(3.0, h, I_theta)
    A, B = DecoupledLinearization(WipParams.from_robot(h, I_theta, I_gamma)).pitch(h, I_theta)
    rows = np.column_stack((A[2:, 0], B[2:, 0]))
    theta_eq, u_eq = np.linalg.solve(rows, [0.0, a / DEFAULT.geometry.wheel_radius])
    # The lags are stepped at 1 ms: their derivatives carry an O(dt / tau) error.
    assert theta == pytest.approx(theta_eq, rel=1e-2)
    assert u == pytest.approx(u_eq, rel=2e-2)
    assert theta > a / GRAVITY_MPS2  # leans more than a / g: the wheels are accelerated too
    assert abs(dtheta) < 1e-3


def test_height_metrics_judge_the_motion_not_the_settling_or_a_push():
    from wheelleg.eval.balance_metrics import height_metrics

    t = np.arange(0.0, 10.0, 0.001)
    z = np.where(t < 3.0, 0.48, np.minimum(0.48 + 0.06 * (t - 3.0), 0.72))
    x = np.zeros_like(t)
    x[t < 0.5] = 0.006  # settling of a robot placed off balance, before the command
    x[(t > 6.0) & (t < 6.5)] = 0.02  # pushed at 6 s
    tel = {"time_s": t, "com_z_m": z, "com_x_m": x, "com_world_x_m": np.zeros_like(t),
           "com_world_y_m": np.zeros_like(t), "yaw_w_rad": np.zeros_like(t)}
    scenario = Scenario.model_validate({
        "description": "synthetic", "duration_s": 10.0,
        "operator": {"timeline": [{"t_s": 3.0, "com_height_m": 0.72}]},
        "disturbances": {"pushes": [{"t_s": 6.0, "force_n": [100.0, 0.0, 0.0],
                                     "duration_s": 0.1}]}})
    m = height_metrics(tel, scenario)
    assert m["com_height_start_m"] == pytest.approx(0.48)
    assert m["com_height_end_m"] == pytest.approx(0.72)
    assert m["com_x_max_abs_m"] == 0.0
    x[(t > 9.0) & (t < 9.1)] = 0.004  # a wobble of the motion itself counts
    assert height_metrics(tel, scenario)["com_x_max_abs_m"] == pytest.approx(0.004)


def test_stands_at_the_true_height_that_its_model_misjudges(tmp_path):
    """Links 1 % short and the torso CoM 1 cm low: at the stance its model has for
    0.72 m the robot stands 12.6 mm lower. Asked for 0.72 m, it sways (once the
    estimator's 2 s calibration is over), learns the error from its ankle force sensors
    and stands at 0.72 m by ground truth."""
    perturbation = {"link_length_scale": 0.99, "com_offset_m": [0.0, 0.0, -0.01]}
    metrics, tel, _ = run(tmp_path, 11.0, operator={"timeline": [{"t_s": 0.0,
                                                                 "com_height_m": 0.72}]},
                          robot={"initial": {"mode": "balance", "pose": "stand",
                                             "com_height_m": 0.72},
                                 "perturbation": perturbation})
    assert not metrics["fell"]
    assert metrics["com_height_end_m"] == pytest.approx(0.72, abs=4e-3)
    # The stance it holds is the model's for some 0.73 m; the sway has stopped.
    assert tel["est_com_z_m"][-500:].mean() > 0.728
    assert np.abs(tel["com_x_m"]).max() < 5e-3
    # The sway (3 mrad at 3.5 Hz: 0.047 rad/s RMS of tilt rate) has stopped; what is
    # left is the real parts' jitter (peaks of 0.014 rad/s).
    assert np.sqrt(np.mean(tel["theta_dot_radps"][-500:] ** 2)) < 0.01


def test_the_identifier_learns_the_height_error_from_newtons_law():
    """The identifier on the simulated robot, swaying: its estimate of the true minus
    the model's CoM height, with 1 cm of torso CoM offset (6.3 mm of body CoM) and with
    none, and with 15 ms of observation latency (paired with the forces' own instant,
    not the prediction over the delay, which took it to -15.7 mm); without a sway it
    learns nothing and says zero. It reads the attitude estimate, not the simulator's
    exact quaternion it read before issue 14, and errs more: after 9 s, -7.8 mm on the
    real parts, -7.7 mm on ideal sensors, -7.8 mm at 15 ms, against the true -6.3 mm (within
    1.5 mm on the exact quaternion)."""
    from wheelleg.eval.runner import prepare

    def learned(dz: float, height_command: bool, sensors: dict | None = None
                ) -> tuple[float, float]:
        timeline = [{"t_s": 0.0, "com_height_m": 0.72}] if height_command else []
        sc = Scenario.model_validate({
            "description": "t", "duration_s": 9.0, "operator": {"timeline": timeline},
            "sensors": sensors or {},
            "robot": {"initial": {"mode": "balance", "pose": "stand", "com_height_m": 0.72},
                      "perturbation": {"com_offset_m": [0.0, 0.0, dz]}}})
        loop = prepare(sc)
        loop.run(9000)
        identifier = loop.controller.controller(Mode.BALANCE).com_height
        return identifier.offset_m, identifier.learned_s

    torso_share = DEFAULT.masses.torso_kg / DEFAULT.masses.body_kg
    for sensors in (None, {"latency_ms": 15, "command_latency_ms": 2}):
        offset, learned_s = learned(-0.01, True, sensors)
        assert offset == pytest.approx(-0.01 * torso_share, abs=2.5e-3) and learned_s > 2.0
    offset, learned_s = learned(0.0, False)
    assert offset == 0.0 and learned_s == 0.0
