"""The crawling controller (Section 3.3.2): on hand-made observations (refusals, wheel
speeds for a speed and a turn, the torso height's rate limit, differential drive below
the hip roll's radius), then in closed loop down a straight tunnel."""

from __future__ import annotations

from functools import cache
from math import pi, radians

import numpy as np
import pytest

from closed_loop import closed_loop
from wheelleg.control.crawl import CrawlConfig, CrawlController
from wheelleg.control.estimator import Estimator
from wheelleg.control.posture import support_feet
from wheelleg.control.types import Mode, Observation, OperatorCommand
from wheelleg.loop import RunLoop
from wheelleg.models.crawl_kinematics import (
    crawl_posture,
    hip_roll_for_radius,
    max_turn_hip_roll,
    min_turn_radius,
    reach,
    wheel_speeds_for_turn,
)
from wheelleg.robot.dynamics import Dynamics
from wheelleg.robot.joints import INDEX, WHEELS
from wheelleg.robot.params import DEFAULT
from wheelleg.robot.rotations import pitch_quat
from wheelleg.scenarios.schema import Scenario
from wheelleg.sim.simulation import BODY, TUNNEL

DT = 0.001
G = DEFAULT.geometry
H_MIN, H_MAX = reach()
ELBOW = INDEX["left_elbow"]
LEFT, RIGHT = WHEELS
DYN = Dynamics()


def fresh() -> CrawlController:
    """A controller on an estimator of the shared Dynamics (its tables are built once per
    process)."""
    return CrawlController(Estimator(DYN, start_pitch_rad=pi / 2))


@cache
def posture_q(H: float) -> np.ndarray:
    return np.asarray(crawl_posture(H).q_rad)


def crawling(H: float = 0.35, t: float = 0.0) -> Observation:
    """What a robot standing still in the crawling posture at H reports: the torso
    pitched 90 deg, gravity's reaction along its -x."""
    return Observation(time_s=t, imu_gyro_radps=np.zeros(3),
                       imu_accel_mps2=np.array([-9.81, 0.0, 0.0]),
                       q=posture_q(H), dq=np.zeros(14),
                       ankle_force_n=np.zeros((2, 3)), ankle_torque_nm=np.zeros((2, 3)))


def run(ctl: CrawlController, command: OperatorCommand, seconds: float, H: float = 0.35,
        t0: float = 0.0):
    """Step the controller on a still robot for `seconds`; the last command."""
    cmd = None
    for k in range(round(seconds / DT) + 1):
        cmd = ctl.step(crawling(H, t0 + k * DT), command)
    return cmd


def test_starts_from_the_measured_posture_and_holds_it():
    ctl = fresh()
    cmd = run(ctl, OperatorCommand(), 0.1, H=0.40)
    assert ctl.height_m == pytest.approx(0.40, abs=1e-6)
    np.testing.assert_allclose(cmd.q_ref[[i for i in range(14) if i not in WHEELS]],
                               np.delete(crawl_posture(0.40).q_rad, WHEELS), atol=1e-6)
    # Wheels in speed control, limbs in position control.
    assert np.all(cmd.kp[list(WHEELS)] == 0.0) and np.all(cmd.kd[list(WHEELS)] > 0.0)
    assert np.all(np.delete(cmd.kp, WHEELS) > 0.0)
    np.testing.assert_allclose(cmd.dq_ref, 0.0, atol=1e-9)


@pytest.mark.parametrize("H", [H_MIN, 0.352, 0.45])
def test_feed_forward_is_the_static_support_within_the_elbow_limit(H):
    cmd = run(fresh(), OperatorCommand(), 0.01, H=H)
    posture = crawl_posture(H)
    DYN.update(pitch_quat(pi / 2), np.asarray(posture.q_rad))
    tau = DYN.support_torques(support_feet("crawl", DEFAULT))[0]
    tau[list(WHEELS)] = 0.0
    np.testing.assert_allclose(cmd.tau_ff, tau, atol=0.01 * np.abs(tau).max())
    # Holding the front takes the elbows' ball screws much of their peak (Figure 4).
    assert 0.3 < abs(cmd.tau_ff[ELBOW]) / DEFAULT.elbow_curve.limit(posture.q_rad[ELBOW]) < 1


@pytest.mark.parametrize(("H", "culprit"), [(0.25, "elbow"), (0.52, "legs cannot")])
def test_unreachable_height_is_refused_once_and_the_height_kept(H, culprit):
    ctl = fresh()
    run(ctl, OperatorCommand(torso_height_m=H), 0.5)
    assert ctl.height_m == pytest.approx(0.35) and ctl.height_target_m == pytest.approx(0.35)
    assert len(ctl.events) == 1
    event = ctl.events[0]
    assert event.kind == "refused" and culprit in event.message
    assert event.data["request"] == "torso_height_m" and event.data["value"] == H
    # A reachable command is taken again, and a later refusal is logged anew.
    run(ctl, OperatorCommand(torso_height_m=0.36), 0.1, t0=0.6)
    assert ctl.height_target_m == pytest.approx(0.36)
    run(ctl, OperatorCommand(torso_height_m=H), 0.1, t0=0.8)
    assert len(ctl.events) == 2


def test_too_much_hip_roll_is_refused():
    ctl = fresh()
    run(ctl, OperatorCommand(v_mps=0.2, hip_roll_rad=radians(30)), 0.2)
    assert [e.data["request"] for e in ctl.events] == ["hip_roll_rad"]
    assert ctl.hip_roll_rad == pytest.approx(0.0)


def test_torso_height_moves_at_its_rate_limit():
    ctl = fresh()
    run(ctl, OperatorCommand(torso_height_m=0.45), 1.0)
    assert ctl.height_m == pytest.approx(0.35 + CrawlConfig().height_rate_mps * 1.0, abs=1e-6)
    cmd = run(ctl, OperatorCommand(torso_height_m=0.45), 0.5, t0=1.001)
    h = ctl.height_m
    # The posture is the crawling posture of the held height, moving at its rate.
    limbs = [i for i in range(14) if i not in WHEELS]
    np.testing.assert_allclose(cmd.q_ref[limbs], np.asarray(crawl_posture(h).q_rad)[limbs],
                               atol=2e-3)
    dq = (np.asarray(crawl_posture(h).q_rad) - crawl_posture(h - 1e-4).q_rad) / 1e-4
    np.testing.assert_allclose(cmd.dq_ref[limbs], CrawlConfig().height_rate_mps * dq[limbs],
                               rtol=0.05, atol=1e-3)
    run(ctl, OperatorCommand(torso_height_m=0.45), 1.0, t0=1.6)
    assert ctl.height_m == pytest.approx(0.45)


def test_straight_speed_is_reached_at_the_acceleration_limit():
    ctl = fresh()
    cmd = run(ctl, OperatorCommand(v_mps=0.3), 0.2)
    assert ctl.v_ref_mps == pytest.approx(CrawlConfig().accel_mps2 * 0.2, rel=0.01)
    cmd = run(ctl, OperatorCommand(v_mps=0.3), 1.0, t0=0.201)
    np.testing.assert_allclose(cmd.dq_ref[list(WHEELS)], 0.3 / G.wheel_radius)
    assert ctl.hip_roll_rad == pytest.approx(0.0, abs=1e-9)


def test_a_wide_turn_is_hip_roll_with_the_wheels_following():
    ctl = fresh()
    v, R = 0.3, 4.0
    cmd = run(ctl, OperatorCommand(v_mps=v, yaw_rate_radps=v / R), 2.0)
    p = crawl_posture(0.35)
    beta = hip_roll_for_radius(R, p.alpha2_rad, p.beta2_rad)
    assert not ctl.differential
    assert ctl.hip_roll_rad == pytest.approx(beta, abs=2e-3)
    # Left hip abducts, right adducts: both legs swing left, the robot turns left.
    assert cmd.q_ref[INDEX["left_hip_roll"]] == pytest.approx(beta, abs=2e-3)
    assert cmd.q_ref[INDEX["right_hip_roll"]] == pytest.approx(-beta, abs=2e-3)
    np.testing.assert_allclose(cmd.dq_ref[[LEFT, RIGHT]],
                               wheel_speeds_for_turn(v, R, DEFAULT, ctl.hip_roll_rad))
    # The outer (right) wheel runs faster by the yaw rate times the track.
    dv = (cmd.dq_ref[RIGHT] - cmd.dq_ref[LEFT]) * G.wheel_radius
    assert dv == pytest.approx(v / R * G.wheel_distance * np.cos(beta), rel=1e-6)


def test_hip_roll_moves_at_its_rate_limit():
    ctl = fresh()
    run(ctl, OperatorCommand(v_mps=0.3, yaw_rate_radps=-0.3 / 3.5), 0.2)
    assert ctl.hip_roll_rad == pytest.approx(-CrawlConfig().hip_roll_rate_radps * 0.2, abs=1e-6)


def test_tighter_than_hip_roll_turns_drives_the_wheels_differentially():
    ctl = fresh()
    p = crawl_posture(0.35)
    r_min = min_turn_radius(p.alpha2_rad, p.beta2_rad)
    v, R = 0.3, 2.2
    assert r_min > R
    cmd = run(ctl, OperatorCommand(v_mps=v, yaw_rate_radps=-v / R), 2.0)
    assert ctl.differential
    assert ctl.hip_roll_rad == pytest.approx(-max_turn_hip_roll())
    left, right = cmd.dq_ref[[LEFT, RIGHT]] * G.wheel_radius
    # Turning right: the left wheel is the outer one; the speeds differ by the yaw rate
    # times the track, more than the hip roll's own turn would ask for.
    assert left - right == pytest.approx(v / R * G.wheel_distance * np.cos(ctl.hip_roll_rad))
    assert left - right > v / r_min * G.wheel_distance
    assert (left + right) / 2 == pytest.approx(v)


def test_no_turn_on_the_spot():
    ctl = fresh()
    cmd = run(ctl, OperatorCommand(v_mps=0.0, yaw_rate_radps=0.5), 0.5)
    np.testing.assert_allclose(cmd.dq_ref[list(WHEELS)], 0.0)
    assert ctl.hip_roll_rad == pytest.approx(0.0, abs=1e-9)


# --- closed loop ------------------------------------------------------------------------


def test_crawls_down_a_straight_tunnel_lowering_its_torso():
    """Lowering the torso from 0.40 m to 0.35 m on the way in, the robot follows the
    centreline of a 0.45 m high tunnel on its pose estimate, touching nothing (setting
    off after the 2 s of standstill that calibrate the gyro)."""
    scenario = Scenario.model_validate({
        "description": "test", "duration_s": 11.5,
        "world": {"tunnels": [{"start": {"x_m": 1.5}, "clearance_m": 0.45, "width_m": 0.8,
                               "segments": [{"straight_m": 2.0}]}]},
        "robot": {"initial": {"mode": "crawl", "torso_height_m": 0.40}},
        "operator": {"timeline": [{"t_s": 0.0, "torso_height_m": 0.35}],
                     "path": {"follow_tunnel": 0, "speed_mps": 0.3}},
    })
    base = []
    contacts = []

    def record(loop: RunLoop) -> None:
        sim, ctl = loop.robot, loop.controller.controller(Mode.CRAWL)
        contacts.append(sim.contact_counts(TUNNEL).sum() + sim.contact_counts(BODY).sum())
        est = ctl.estimator
        torso = est.dyn.to_wheel_frame((0.0, 0.0, 0.0))
        base.append((sim.time_s, *sim.data.qpos[:3], *est.pose.point((torso[0], torso[1]))))

    loop, _ = closed_loop(scenario, after_step=(record,))
    ctl = loop.controller.controller(Mode.CRAWL)
    t, x, y, z, x_odo, y_odo = np.asarray(base).T
    contacts = sum(contacts)
    assert contacts == 0
    # Lowered within 1 s at the rate limit, then held: the torso is at 0.35 m.
    assert ctl.height_m == pytest.approx(0.35)
    assert np.abs(z[t > 1.5] - 0.35).max() < 5e-3
    # Along the centreline, at the path's speed.
    assert x[-1] > 2.3
    assert np.abs(y).max() < 0.01
    steady = (t > 5.0) & (t < 10.0)
    assert np.gradient(x, t)[steady].mean() == pytest.approx(0.3, abs=0.01)
    # The pose estimate has drifted little from the truth over the 2.5 m.
    assert np.hypot(x - x_odo, y - y_odo).max() < 0.02
