"""The MuJoCo backend: sensors, drives, disturbances and the world builder."""

from __future__ import annotations

import json
from math import cos, radians, sin

import mujoco
import numpy as np
import pytest

from closed_loop import closed_loop, open_loop
from wheelleg.control.types import Command
from wheelleg.eval.runner import run_scenario
from wheelleg.interface import RobotStopped
from wheelleg.robot.joints import INDEX, N_ACTUATED
from wheelleg.robot.params import DEFAULT, DRIVE_FOLDBACK_START
from wheelleg.robot.tree import ROOT
from wheelleg.scenarios.geometry import centreline, exit_pose
from wheelleg.scenarios.schema import Scenario
from wheelleg.sim.drives import Drives
from wheelleg.sim.simulation import Simulation


def scenario(**extra) -> Scenario:
    return Scenario.model_validate({"description": "test", "duration_s": 1.0,
                                    "robot": {"initial": {"mode": "passive"}}, **extra})


def test_push_delivers_its_impulse():
    """Without gravity or contact, the robot's momentum changes by force x duration."""
    push = {"t_s": 0.01, "body": "torso", "force_n": [100.0, -40.0, 20.0], "duration_s": 0.05,
            "point_m": [0.0, 0.1, 0.3]}
    sim = Simulation(scenario(disturbances={"pushes": [push]}))
    sim.model.opt.gravity[:] = 0.0
    sim.place(np.zeros(N_ACTUATED), 0.0)
    sim.data.qpos[2] += 1.0
    open_loop(sim, 100)
    mujoco.mj_subtreeVel(sim.model, sim.data)
    momentum = sim.model.body_mass.sum() * sim.data.subtree_linvel[1]
    np.testing.assert_allclose(momentum, 0.05 * np.array(push["force_n"]), rtol=0.03)


def test_drives_limit_torque_by_speed_and_elbow_angle():
    drives = Drives(DEFAULT)
    cmd = Command()
    cmd.tau_ff[:] = 1e4
    q, dq = np.zeros(N_ACTUATED), np.zeros(N_ACTUATED)
    knee = INDEX["left_knee"]
    elbow = INDEX["left_elbow"]
    q[elbow] = radians(80)
    tau = drives.torques(cmd, q, dq)
    assert tau[knee] == pytest.approx(250.0)
    assert tau[elbow] == pytest.approx(DEFAULT.elbow_curve.peak_nm)
    # Half the no-load speed: half the torque in the direction of motion, full braking.
    dq[knee] = 6.0
    assert drives.torques(cmd, q, dq)[knee] == pytest.approx(125.0)
    cmd.tau_ff[:] = -1e4
    assert drives.torques(cmd, q, dq)[knee] == pytest.approx(-250.0)
    # Figure 4: the rated torque is above 45 N m between 50 and 110 degrees only.
    curve = DEFAULT.elbow_curve
    assert curve.rated(radians(51)) > 45 and curve.rated(radians(109)) > 45
    assert curve.rated(radians(45)) < 45 and curve.rated(radians(115)) < 45
    cmd.tau_ff[:] = np.nan
    assert np.all(drives.torques(cmd, q, dq) == 0.0) and drives.nonfinite


HOLD_DT_S = 0.01
"""Step of the drive model in `_hold` [s]: the thermal time constants are 60-120 s, so
10 ms cycles follow the I^2 t lag to well within the tests' 1 % (and take a tenth of
the 1 ms cycles' time)."""


def _hold(joint: str, torque_nm: float, q_rad: float, seconds: float,
          ) -> tuple[np.ndarray, np.ndarray]:
    """Ask one drive for `torque_nm` at rest at `q_rad` for `seconds`: (given torque,
    thermal state) per `HOLD_DT_S` cycle."""
    drives = Drives(DEFAULT, dt_s=HOLD_DT_S)
    cmd = Command()
    cmd.tau_ff[INDEX[joint]] = torque_nm
    q, dq = np.zeros(N_ACTUATED), np.zeros(N_ACTUATED)
    q[INDEX[joint]] = q_rad
    out = [(drives.torques(cmd, q, dq)[INDEX[joint]], drives.heat[INDEX[joint]])
           for _ in range(round(seconds / HOLD_DT_S))]
    return np.array([o[0] for o in out]), np.array([o[1] for o in out])


def test_a_drive_gives_its_peak_for_a_while_then_folds_back_to_rated():
    """The elbow at 147 deg (the low crawl's angle) asked for 1.9 times its Figure 4
    rating: its I^2 t state (1.9^2 through a first-order lag) reaches the fold-back
    start h0 after -tau ln(1 - h0 / 1.9^2); the limit, folding from 3 to 1 times rated
    as the state goes from h0 to 1, crosses the demand at h0 + (1 - h0) 1.1 / 2, and
    the drive ends at its rating."""
    curve, elbow = DEFAULT.elbow_curve, next(j for j in DEFAULT.joints
                                             if j.name == "left_elbow")
    q = radians(147.0)
    rated = curve.rated(q)
    given, heat = _hold("left_elbow", 1.9 * rated, q, 150.0)
    h0 = DRIVE_FOLDBACK_START
    cross = h0 + (1 - h0) * (3.0 - 1.9) / (3.0 - 1.0)
    full = np.flatnonzero(given < 1.9 * rated - 1e-9)[0] * HOLD_DT_S
    assert full == pytest.approx(-elbow.thermal_tau_s * np.log(1 - cross / 1.9**2), rel=0.01)
    assert np.flatnonzero(heat > h0)[0] * HOLD_DT_S == pytest.approx(
        -elbow.thermal_tau_s * np.log(1 - h0 / 1.9**2), rel=0.01)
    assert given[-1] == pytest.approx(rated, rel=0.01) and heat[-1] == pytest.approx(1.0,
                                                                                     abs=0.01)
    # At its rating it holds for ever; at the knee's 64 N m squat (0.7 rated) too.
    given, heat = _hold("left_elbow", rated, q, 400.0)
    assert given.min() == pytest.approx(rated) and heat[-1] < 1.0
    given, heat = _hold("left_knee", 64.0, 0.0, 400.0)
    assert given.min() == pytest.approx(64.0) and heat[-1] == pytest.approx((64 / 90) ** 2,
                                                                            rel=0.01)


def test_every_drive_has_a_rating_under_its_peak():
    for j in DEFAULT.actuated_joints:
        assert 0.25 * j.torque_max_nm <= j.torque_rated_nm < j.torque_max_nm, j.name
        assert 10.0 <= j.thermal_tau_s <= 600.0, j.name


def test_a_fold_back_is_an_event_and_a_metric(tmp_path, monkeypatch):
    """Crawl held at the lowest torso height with drives already hot: the elbows fold
    back, which the run log says and metrics.json counts, with each joint's torque
    against its rating."""
    from wheelleg.eval import runner
    from wheelleg.sim.engines import make_robot

    def hot(*args, **kwargs):  # drives that have already worked hard
        sim = make_robot(*args, **kwargs)
        sim.drives.heat[:] = 0.89
        return sim

    monkeypatch.setattr(runner, "make_robot", hot)
    sc = scenario(duration_s=3.0, robot={"initial": {"mode": "hold", "pose": "crawl",
                                                     "torso_height_m": 0.31}})
    result_dir = tmp_path / "run"
    metrics = run_scenario(sc, result_dir, plots=False).metrics
    events = [json.loads(x) for x in (result_dir / "events.jsonl").read_text().splitlines()]
    folds = [e for e in events if "folds back" in e["message"]]
    assert {e["data"]["joint"] for e in folds} >= {"left_elbow", "right_elbow"}
    assert metrics["drive_foldbacks"] >= 1 and metrics["drive_heat_max"] > 0.9
    elbow = metrics["joint_torque"]["left_elbow"]
    assert set(elbow) == {"rms_nm", "peak_nm", "rated_nm", "rms_over_rated", "peak_over_rated"}
    assert elbow["rms_over_rated"] > 1.5 and elbow["peak_nm"] > elbow["rated_nm"]


def _ray(sim: Simulation, start, direction) -> float:
    geomid = np.zeros(1, dtype=np.int32)
    return mujoco.mj_ray(sim.model, sim.data, np.asarray(start, float),
                         np.asarray(direction, float), None, 1, -1, geomid)


@pytest.mark.parametrize("segments", [[{"straight_m": 2.0}],
                                      [{"arc_radius_m": 2.5, "angle_deg": 90.0}]])
def test_tunnel_has_its_clearance_and_width(segments):
    tunnel = {"start": {"x_m": 1.0, "y_m": 0.5, "yaw_deg": 30.0}, "clearance_m": 0.6,
              "width_m": 0.8, "segments": segments}
    sim = Simulation(scenario(world={"tunnels": [tunnel]}))
    sim.place(np.zeros(N_ACTUATED), 0.0, x_m=-3.0)
    line = centreline(sim.scenario.world.tunnels[0])
    for i in (len(line) // 4, len(line) // 2, 3 * len(line) // 4):
        p = line[i]
        heading = np.arctan2(*(line[i + 1] - line[i - 1])[::-1])
        left = np.array((-sin(heading), cos(heading), 0.0))
        assert _ray(sim, (*p, 0.1), (0, 0, 1)) == pytest.approx(0.5, abs=1e-6)
        assert _ray(sim, (*p, 0.3), left) == pytest.approx(0.4, abs=0.004)
        assert _ray(sim, (*p, 0.3), -left) == pytest.approx(0.4, abs=0.004)


def test_curved_tunnel_exit_is_where_the_arc_ends():
    sc = scenario(world={"tunnels": [{"clearance_m": 0.6, "width_m": 0.8, "segments": [
        {"straight_m": 2.0}, {"arc_radius_m": 2.5, "angle_deg": 90.0}, {"straight_m": 1.0}]}]})
    end = exit_pose(sc.world.tunnels[0])
    assert (end.x, end.y) == pytest.approx((4.5, 3.5), abs=1e-9)
    assert end.yaw == pytest.approx(np.pi / 2)


def test_ankle_force_sensors_and_accelerometer_feel_the_weight():
    """Balanced at rest, the two ankles carry the body (all but the wheels) and the IMU
    reads +g along the torso's z axis."""
    sc = scenario()
    sc.robot.initial.mode = "balance"
    loop, _ = closed_loop(sc, 0.5)
    obs = loop.robot.observe()
    body_weight = DEFAULT.masses.body_kg * 9.81
    carried = np.linalg.norm(obs.ankle_force_n, axis=1)
    assert carried.sum() == pytest.approx(body_weight, rel=0.02)
    assert carried[0] == pytest.approx(carried[1], rel=0.02)
    np.testing.assert_allclose(obs.imu_accel_mps2, [0.0, 0.0, 9.81], atol=0.05)


def test_an_unwanted_contact_is_named_in_the_events(tmp_path):
    """Crawling into a tunnel narrower than the shoulders: the upper arms touch the
    walls, and each touch is logged once, with the part, the wall and the point (the
    robot sets off after its 2 s of standstill that calibrate the gyro)."""
    width = 0.5
    sc = Scenario.model_validate({
        "description": "too narrow", "duration_s": 3.5,
        "world": {"tunnels": [{"start": {"x_m": 1.2}, "clearance_m": 0.6, "width_m": width,
                               "segments": [{"straight_m": 2.0}]}]},
        "robot": {"initial": {"mode": "crawl", "pose": "crawl", "x_m": 0.6}},
        "operator": {"path": {"follow_tunnel": 0, "speed_mps": 0.35}}})
    result = run_scenario(sc, tmp_path / "run", plots=False)
    events = [json.loads(line) for line in (tmp_path / "run" / "events.jsonl").open()]
    touches = [e for e in events if e["kind"] == "contact"]
    assert result.metrics["tunnel_contacts"] >= 1
    assert touches
    pairs = [(e["t_s"], e["data"]["part"], e["data"]["with"]) for e in touches]
    assert len(pairs) == len(set(pairs))
    for e in touches:
        assert e["data"]["part"].endswith("upper_arm")
        assert e["data"]["with"].startswith("tunnel0_wall")
        assert abs(e["data"]["point_m"][1]) == pytest.approx(width / 2, abs=5e-3)


def test_a_numerically_unsound_step_is_reported_as_diverged(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo writes its warning to MUJOCO_LOG.TXT here
    sim = Simulation(scenario())
    sim.step()
    assert not sim.diverged
    torso = mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_BODY, ROOT)
    sim.data.xfrc_applied[torso, 0] = np.nan  # a non-finite force: MuJoCo resets the state
    with pytest.raises(RobotStopped, match="simulation diverged"):
        sim.step()
    assert sim.diverged
