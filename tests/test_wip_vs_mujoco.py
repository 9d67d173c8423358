"""The wheeled inverted pendulum (1)-(7) against MuJoCo's linearization of the robot.

The full robot stands on its wheels on the floor at a balanced stance, its leg and arm
joints held by very stiff springs at the stance angles (the rigid body the paper's model
assumes). Its unstable pole comes from `mjd_transitionFD`; its input matrix from the
response to small wheel torques, since the one-step derivative of soft contacts
understates what the settled contact transmits.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from wheelleg.control.posture import balanced_stance
from wheelleg.models.wheeled_inverted_pendulum import WipParams, linearize
from wheelleg.robot.dynamics import Dynamics
from wheelleg.robot.joints import ACTUATED, INDEX
from wheelleg.robot.mjcf import add_ground, robot_spec
from wheelleg.robot.params import DEFAULT


def rigid_robot(q: np.ndarray, tyre_width_m: float | None = None
                ) -> tuple[mujoco.MjModel, mujoco.MjData]:
    """The robot at rest on its wheels, leg and arm joints sprung stiffly at `q`;
    optionally with drive-wheel tyres of another width [m]."""
    spec = robot_spec()
    add_ground(spec)
    if tyre_width_m is not None:
        for side in DEFAULT.sides:
            geom = spec.geom(f"{side}_wheel")
            geom.size = [geom.size[0], tyre_width_m / 2, 0.0]
    for name, angle in zip(ACTUATED, q, strict=True):
        if not name.endswith("_wheel"):
            joint = spec.joint(name)
            joint.stiffness = [1e6, 0.0, 0.0]
            joint.springref = angle
            joint.damping = [2e3, 0.0, 0.0]
    m = spec.compile()
    d = mujoco.MjData(m)
    adr = [m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)] for n in ACTUATED]
    d.qpos[adr] = q
    mujoco.mj_kinematics(m, d)
    wheel = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "left_wheel")
    d.qpos[2] = DEFAULT.geometry.wheel_radius - d.xpos[wheel, 2] - 5e-4
    for _ in range(300):  # settle into the contacts
        mujoco.mj_step(m, d)
    d.qvel[:] = 0.0
    mujoco.mj_forward(m, d)
    return m, d


def response(m: mujoco.MjModel, d: mujoco.MjData, torques: tuple[float, float]) -> np.ndarray:
    """Mean accelerations [rad/s^2] of body pitch, absolute left and right wheel spin and
    yaw over 5-20 ms of constant wheel torques [N m] from rest (the first milliseconds
    are the soft contacts taking up the load)."""
    d0 = mujoco.MjData(m)
    mujoco.mj_copyData(d0, m, d)
    d0.ctrl[:] = 0.0
    d0.ctrl[[INDEX["left_wheel"], INDEX["right_wheel"]]] = torques
    dof = [m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)]
           for n in ("left_wheel", "right_wheel")]

    def rates() -> np.ndarray:
        # Free joint: body-frame angular velocity; encoders are relative to the body.
        pitch, yaw = d0.qvel[4], d0.qvel[5]
        return np.array([pitch, d0.qvel[dof[0]] + pitch, d0.qvel[dof[1]] + pitch, yaw])

    for _ in range(5):
        mujoco.mj_step(m, d0)
    start = rates()
    for _ in range(15):
        mujoco.mj_step(m, d0)
    return (rates() - start) / (15 * m.opt.timestep)


@pytest.mark.parametrize("h", [0.48, 0.72])
def test_pendulum_matches_mujoco(h):
    dyn = Dynamics()
    q = balanced_stance(h, dyn)
    pend = dyn.pendulum()
    Ac, Bc = linearize(WipParams.from_robot(pend.h_m, pend.I_theta_kgm2, pend.I_gamma_kgm2))
    m, d = rigid_robot(q)
    # The falling mode: the one unstable pole of MuJoCo's linearization (7).
    A = np.zeros((2 * m.nv, 2 * m.nv))
    mujoco.mjd_transitionFD(m, d, 1e-6, True, A, None, None, None)
    lam_mj = np.log(np.linalg.eigvals(A).astype(complex)).real.max() / m.opt.timestep
    assert lam_mj == pytest.approx(np.linalg.eigvals(Ac).real.max(), rel=0.03)
    # Input matrix, split as the model splits (7): the same torque on both wheels
    # drives pitch and forward motion, opposite torques drive yaw.
    g = DEFAULT.geometry
    forward = response(m, d, (1.0, 1.0))
    np.testing.assert_allclose(forward[:3], Bc[3:6].sum(1), rtol=0.03)
    yaw_model = g.wheel_radius / g.wheel_distance * ((Bc[5, 1] - Bc[4, 1]) - (Bc[5, 0] - Bc[4, 0]))
    # The model's wheels touch the ground at a point; MuJoCo's 5 cm tyres touch along a
    # line, whose ends scrub when the robot turns in place. With thin tyres the model
    # holds; with the real ones the robot turns about 11 % slower per N m.
    thin = response(*rigid_robot(q, tyre_width_m=0.004), (-1.0, 1.0))
    assert thin[3] == pytest.approx(yaw_model, rel=0.03)
    assert abs(thin[0]) < 1e-2 * abs(forward[0])
    real = response(m, d, (-1.0, 1.0))
    assert 0.8 * yaw_model < real[3] < yaw_model
