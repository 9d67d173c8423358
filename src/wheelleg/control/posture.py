"""Whole-body postures solved on the dynamics library."""

from __future__ import annotations

from math import acos, cos, sin, sqrt

import numpy as np

from wheelleg.models.crawl_kinematics import crawl_posture
from wheelleg.models.kneel import kneel_target
from wheelleg.models.reachability import Unreachable
from wheelleg.robot.dynamics import Dynamics
from wheelleg.robot.joints import N_ACTUATED, arm, leg
from wheelleg.robot.params import RobotParams
from wheelleg.robot.rotations import pitch_quat


def tilt_rad(quat_wxyz: np.ndarray, pitch_rad: float) -> float:
    """Angle [rad] between the world vertical and the torso axis that is vertical when
    the torso is pitched `pitch_rad` [rad] about y, whatever its heading: how far the
    attitude `quat_wxyz` (w, x, y, z; the estimate's, or the truth's in evaluation) has
    tipped from that nominal one."""
    w, x, y, z = quat_wxyz.tolist()
    # Third row of the rotation matrix times the nominal vertical (-sin p, 0, cos p).
    up = (-2.0 * (x * z - w * y) * sin(pitch_rad)
          + (1.0 - 2.0 * (x * x + y * y)) * cos(pitch_rad))
    return acos(min(max(up, -1.0), 1.0))


def knee_clearance(dyn: Dynamics) -> float:
    """Estimated height of the lower knee pad above the ground [m]: the knee axes in
    Sigma_w from the attitude and joint angles `dyn` was last updated with, the drive
    wheels on flat ground (Sigma_w's origin is R_w above it, a pad's lowest point its
    radius below the knee axis)."""
    g = dyn.params.geometry
    z = min(dyn.frame_position(f"{s}_calf")[2] for s in dyn.params.sides)
    return float(z + g.wheel_radius - g.knee_pad_radius)


def arm_posture(q: np.ndarray, params: RobotParams) -> None:
    """Write the balancing arm posture of the parameter file into `q`."""
    for side in params.sides:
        q[list(arm(side))] = params.posture.arm_stand


def balanced_stance(h_ref_m: float, dyn: Dynamics, torso_pitch_rad: float = 0.0,
                    tol_m: float = 1e-6) -> np.ndarray:
    """Joint angles [rad] that put the body CoM `h_ref_m` [m] straight above the wheel
    axis with the torso at `torso_pitch_rad` [rad], arms in their balancing posture.

    Newton's method on the CoM Jacobian (29) over the two legs' hip pitch and knee
    (moved together), the torso attitude held: this is the posture the balance
    controller keeps the body in, so the CoM stays over the axle (P_CoM_x = 0).
    """
    params = dyn.params
    g = params.geometry
    reach = g.thigh + g.calf
    cos_psi = min(max((h_ref_m - 0.03) / reach, 0.3), 0.999)
    psi = acos(cos_psi)
    q = np.zeros(N_ACTUATED)
    arm_posture(q, params)
    hips = [leg(s)[1] for s in params.sides]
    knees = [leg(s)[2] for s in params.sides]
    x = np.array([-psi, 2 * psi])
    quat = pitch_quat(torso_pitch_rad)
    knee_lo, knee_hi = next(j.range_rad for j in params.joints if j.name.endswith("knee"))
    for _ in range(30):
        q[hips], q[knees] = x[0], x[1]
        dyn.update(quat, q)
        p = dyn.body_com()
        r = np.array([p[0], p[2] - h_ref_m])
        if sqrt(r @ r) < tol_m:
            break
        J = dyn.com_jacobian()[:, 3:]
        Jr = np.column_stack((J[[0, 2]][:, hips].sum(1), J[[0, 2]][:, knees].sum(1)))
        x = x - np.linalg.solve(Jr, r)
    else:
        raise Unreachable(f"no balanced stance with CoM height {h_ref_m:.3f} m")
    if not knee_lo <= x[1] <= knee_hi:
        raise Unreachable(f"CoM height {h_ref_m:.3f} m needs knee {np.degrees(x[1]):.0f} deg, "
                          f"outside its range")
    return q


DEFAULT_COM_HEIGHT_M = {"stand": 0.72, "squat": 0.48}
"""Balanced CoM height of the standing poses when the scenario gives none [m]
(Figure 20's end and start)."""
DEFAULT_TORSO_HEIGHT_M = 0.35
"""Crawling torso height when the scenario gives none [m]."""


def support_feet(pose: str, params: RobotParams) -> list[str]:
    """The feet (joint names of wheels and knee pads) a named pose stands on."""
    wheels = [f"{s}_wheel" for s in params.sides]
    if pose == "crawl":
        return wheels + [f"{s}_wrist_wheel" for s in params.sides]
    if pose == "kneel":
        return wheels + [f"{s}_knee" for s in params.sides]
    return wheels


def initial_posture(pose: str, dyn: Dynamics, com_height_m: float | None = None,
                    torso_height_m: float | None = None) -> tuple[np.ndarray, float]:
    """Joint angles [rad] and torso pitch [rad] of a named starting pose."""
    if pose in DEFAULT_COM_HEIGHT_M:
        h = com_height_m or DEFAULT_COM_HEIGHT_M[pose]
        return balanced_stance(h, dyn), 0.0
    if pose == "crawl":
        posture = crawl_posture(torso_height_m or DEFAULT_TORSO_HEIGHT_M, dyn.params)
        return np.asarray(posture.q_rad), np.pi / 2
    if pose == "kneel":
        solution = kneel_target(dyn.params)
        return np.asarray(solution.q_rad), solution.torso_pitch_rad
    raise Unreachable(f"no starting posture {pose!r} yet")
