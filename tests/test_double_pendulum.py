"""The underactuated double pendulum (28) of standing recovery against the full MuJoCo
robot: its mass matrix, gravity and angular momentum (32) in its coordinates, its Coriolis
terms against the mass matrix's Christoffel symbols.

The MuJoCo robot is mapped onto the model's coordinates by their velocity map: dq1 turns
the whole robot rigidly about the wheel-ground contact (the instantaneous motion of
wheels rolling with the calves), dq2 turns the hips with the legs still (the torso turns
back about the hip axis), dq_w turns the wheels against the calves with the body still
(the robot rolls forward). The model's D, G and (32) must equal MuJoCo's full mass
matrix, gravity and angular momentum pulled back through that map: the hinge at the
contact is exact at every instant for all three (the contact lies straight below the
axle, the wheels' kinetic energy is that of a turn about it), so the tolerance is
rounding, 1e-9 of the largest entry. A model missing a part (the wheels' spin, the hip
armature, the arms) would be off by 1e-3 or more.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from wheelleg.control.posture import pitch_quat
from wheelleg.models.double_pendulum import LOCKED, DoublePendulum
from wheelleg.models.kneel import kneel_target
from wheelleg.robot.dynamics import Dynamics
from wheelleg.robot.joints import INDEX
from wheelleg.robot.params import DEFAULT
from wheelleg.scenarios.schema import Scenario
from wheelleg.sim.simulation import Simulation

KNEEL = kneel_target(DEFAULT)
R_W = DEFAULT.geometry.wheel_radius
POSTURES = [  # knee [deg], hip pitch [deg], torso pitch [deg], heading [rad]
    (135.0, 18.8, -47.7, 0.0),   # kneeling
    (135.0, -75.6, 0.0, 0.5),    # the lowest balanced stance
    (100.0, -30.0, -10.0, 1.0),
    (60.0, 10.0, -20.0, -2.0),
]
TOL = 1e-9
"""Relative tolerance: rounding (see the module docstring)."""


@pytest.fixture(scope="module")
def sim() -> Simulation:
    return Simulation(Scenario.model_validate({"description": "t", "duration_s": 1.0}))


def place(sim: Simulation, knee_deg: float, hip_deg: float, pitch_deg: float,
          yaw_rad: float) -> tuple[DoublePendulum, np.ndarray, np.ndarray]:
    """The robot placed in MuJoCo, the model lumped from the dynamics library at the same
    posture, its coordinates, and the map (nv, 3) from their rates to MuJoCo's."""
    q = np.asarray(KNEEL.q_rad).copy()
    for side in DEFAULT.sides:
        q[INDEX[f"{side}_knee"]] = np.radians(knee_deg)
        q[INDEX[f"{side}_hip_pitch"]] = np.radians(hip_deg)
        q[INDEX[f"{side}_wheel"]] = 0.3
    sim.place(q, np.radians(pitch_deg), yaw_rad=yaw_rad)
    m, d = sim.model, sim.data
    dyn = Dynamics()
    dyn.update(d.qpos[3:7].copy(), q)
    model, coords = DoublePendulum.from_dynamics(dyn)
    wheels = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"{s}_wheel") for s in DEFAULT.sides]
    axle = d.xpos[wheels].mean(axis=0)
    y = d.xpos[wheels[0]] - d.xpos[wheels[1]]
    y[2] = 0.0
    y /= np.linalg.norm(y)
    forward = np.cross(y, (0.0, 0.0, 1.0))
    contact = axle - np.array((0.0, 0.0, R_W))
    R_torso = d.xmat[1].reshape(3, 3)
    J = np.zeros((m.nv, 3))
    # Free joint: linear velocity of the torso origin in the world, angular velocity in
    # the torso frame.
    J[0:3, 0], J[3:6, 0] = np.cross(y, d.xpos[1] - contact), R_torso.T @ y
    J[3:6, 1] = R_torso.T @ -R_torso[:, 1]
    J[0:3, 2] = R_W * forward
    for side in DEFAULT.sides:
        for col, joint in ((1, "hip_pitch"), (2, "wheel")):
            jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"{side}_{joint}")
            J[m.jnt_dofadr[jid], col] = 1.0
    return model, coords, J


def mujoco_terms(sim: Simulation, J: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """MuJoCo's mass matrix and gravity pulled back to the model's coordinates."""
    m, d = sim.model, sim.data
    d.qvel[:] = 0.0
    mujoco.mj_forward(m, d)
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    return J.T @ M @ J, J.T @ d.qfrc_bias


@pytest.mark.parametrize("posture", POSTURES)
def test_the_papers_model_matches_mujoco(sim, posture):
    """(28) as the paper has it, the wheels held against the calves: D_r and G_r of
    [q1, q2]."""
    model, q, J = place(sim, *posture)
    D_mj, G_mj = mujoco_terms(sim, J @ LOCKED)
    D_r, _, G_r = model.locked(q)
    scale = np.abs(D_mj).max()
    np.testing.assert_allclose(D_r, D_mj, atol=TOL * scale)
    np.testing.assert_allclose(G_r, G_mj, atol=TOL * max(1.0, np.abs(G_mj).max()))
    assert D_r[0, 0] > D_r[1, 1] > 0  # the whole robot about the contact, the torso about the hip


@pytest.mark.parametrize("posture", POSTURES)
def test_the_model_with_the_wheel_joint_matches_mujoco(sim, posture):
    model, q, J = place(sim, *posture)
    D_mj, G_mj = mujoco_terms(sim, J)
    np.testing.assert_allclose(model.mass_matrix(q), D_mj, atol=TOL * np.abs(D_mj).max())
    np.testing.assert_allclose(model.gravity(q), G_mj, atol=TOL * np.abs(G_mj).max())
    assert model.gravity(q)[2] == 0.0  # the axle's height does not change as it rolls


def test_angular_momentum_about_the_contact_is_32(sim):
    """I1 omega1 + I2 omega2 (32) against MuJoCo's angular momentum of the whole robot
    about the wheel contact, at random rates of the two links (wheels held)."""
    m, d = sim.model, sim.data
    rng = np.random.default_rng(3)
    for posture in POSTURES:
        model, q, J = place(sim, *posture)
        dq = np.array((*rng.uniform(-2.0, 2.0, 2), 0.0))
        d.qvel[:] = J @ dq
        mujoco.mj_forward(m, d)
        mujoco.mj_subtreeVel(m, d)
        wheels = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"{s}_wheel")
                  for s in DEFAULT.sides]
        y = d.xpos[wheels[0]] - d.xpos[wheels[1]]
        y[2] = 0.0
        y /= np.linalg.norm(y)
        contact = d.xpos[wheels].mean(axis=0) - np.array((0.0, 0.0, R_W))
        mass = m.body_subtreemass[1]
        L = d.subtree_angmom[1] + mass * np.cross(d.subtree_com[1] - contact, d.subtree_linvel[1])
        I1, I2 = model.inertia_split(q)
        omega1, omega2 = dq[0], dq[0] - dq[1]  # the torso pitches back as the hips open
        assert I1 * omega1 + I2 * omega2 == pytest.approx(L @ y, rel=1e-9, abs=1e-9)
        assert model.angular_momentum(q, dq) == pytest.approx(L @ y, rel=1e-9, abs=1e-9)
        # (33): turning the hips at kappa times the legs' rate cancels it.
        assert model.angular_momentum(q, np.array((1.0, model.hip_rate_ratio(q), 0.0))) \
            == pytest.approx(0.0, abs=1e-9)


def test_coriolis_terms_are_the_christoffel_symbols_of_the_mass_matrix():
    """C qd = sum_jk (dD_ij/dq_k - 1/2 dD_jk/dq_i) qd_j qd_k, the Euler-Lagrange terms,
    with D differentiated numerically: the rolling of the hinge included."""
    dyn = Dynamics()
    dyn.update(pitch_quat(KNEEL.torso_pitch_rad), np.asarray(KNEEL.q_rad))
    model, _ = DoublePendulum.from_dynamics(dyn)
    rng = np.random.default_rng(5)
    eps = 1e-6
    for _ in range(5):
        q, dq = rng.uniform(-1.5, 1.5, 3), rng.uniform(-3.0, 3.0, 3)
        dD = [(model.mass_matrix(q + eps * e) - model.mass_matrix(q - eps * e)) / (2 * eps)
              for e in np.eye(3)]
        c = [sum((dD[k][i, j] - 0.5 * dD[i][j, k]) * dq[j] * dq[k]
                 for j in range(3) for k in range(3)) for i in range(3)]
        np.testing.assert_allclose(model.coriolis(q, dq) @ dq, c, rtol=1e-6, atol=1e-6)


def test_passive_motion_keeps_its_energy():
    """Without torques (28) conserves kinetic plus potential energy: a check of D, C and
    G together over half a second of free motion from the kneeling posture's model."""
    dyn = Dynamics()
    dyn.update(pitch_quat(KNEEL.torso_pitch_rad), np.asarray(KNEEL.q_rad))
    model, q = DoublePendulum.from_dynamics(dyn)
    dq = np.array((-0.5, 1.0, 0.3))

    def energy(q: np.ndarray, dq: np.ndarray) -> float:
        p1, _, p2 = model.points(q)
        V = model.gravity_mps2 * (model.m1_kg * p1[1] + model.m2_kg * p2[1])
        return 0.5 * dq @ model.mass_matrix(q) @ dq + V

    e0, h = energy(q, dq), 1e-3
    for _ in range(500):  # RK4, half a second
        def f(x):
            return np.concatenate((x[3:], model.accelerations(x[:3], x[3:], np.zeros(3))))
        x = np.concatenate((q, dq))
        k1 = f(x)
        k2 = f(x + h / 2 * k1)
        k3 = f(x + h / 2 * k2)
        k4 = f(x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        q, dq = x[:3], x[3:]
    assert energy(q, dq) == pytest.approx(e0, abs=1e-6 * abs(e0) + 1e-6)


def test_the_median_puts_the_com_over_the_axle():
    dyn = Dynamics()
    dyn.update(pitch_quat(KNEEL.torso_pitch_rad), np.asarray(KNEEL.q_rad))
    model, q = DoublePendulum.from_dynamics(dyn)
    # The model's CoM is the dynamics library's (wheels at the axle: same x).
    assert model.com(q)[0] * model.mass_kg == pytest.approx(
        dyn.body_com()[0] * dyn.body_mass_kg, abs=1e-9)
    for hip in np.radians((29.0, 0.0, -40.0, -75.6)):
        q1 = model.median_q1(hip, 2.0)
        assert model.com(np.array((q1, hip, 0.0)))[0] == pytest.approx(0.0, abs=1e-12)
