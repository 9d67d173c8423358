"""The robot description: one parameter file, three models that agree."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from wheelleg.control.posture import balanced_stance
from wheelleg.robot.dynamics import Dynamics, build_pinocchio, least_norm
from wheelleg.robot.joints import ACTUATED
from wheelleg.robot.mjcf import compile_robot
from wheelleg.robot.params import DEFAULT
from wheelleg.robot.rotations import pitch_quat
from wheelleg.robot.urdf import urdf_string

RNG = np.random.default_rng(7)


@pytest.fixture(scope="module")
def mj():
    m = compile_robot(ground=False)
    return m, mujoco.MjData(m)


@pytest.fixture(scope="module")
def pino():
    model = build_pinocchio()
    return model, model.createData()


def random_state(m: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray]:
    """A random MuJoCo configuration and the same one in Pinocchio's convention."""
    quat = RNG.normal(size=4)
    quat /= np.linalg.norm(quat)
    joints = RNG.uniform(-1.5, 1.5, m.nq - 7)
    pos = RNG.normal(size=3)
    q_mj = np.concatenate((pos, quat, joints))
    q_pin = np.concatenate((pos, quat[[1, 2, 3, 0]], joints))
    return q_mj, q_pin


def test_paper_masses():
    links = DEFAULT.links()
    assert DEFAULT.total_mass_kg == pytest.approx(55.0)
    assert links["wheel"].mass_kg == pytest.approx(1.75)
    assert links["wheel"].inertia_kgm2[1] == pytest.approx(0.0142)
    assert DEFAULT.geometry.wheel_radius + DEFAULT.geometry.thigh + DEFAULT.geometry.calf \
        + DEFAULT.geometry.upper_body == pytest.approx(1.61, abs=0.005)


def test_joint_ranges_are_table_1(mj):
    m, _ = mj
    table1 = {"shoulder_pitch": (-90, 90), "shoulder_roll": (0, 80), "elbow": (30, 150),
              "hip_pitch": (-90, 30), "hip_roll": (-20, 60), "knee": (0, 135)}
    for name in ACTUATED:
        kind = name.split("_", 1)[1]
        if kind == "wheel":
            continue
        jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
        assert np.degrees(m.jnt_range[jid]) == pytest.approx(table1[kind])


def test_mujoco_and_pinocchio_agree(mj, pino):
    m, d = mj
    model, data = pino
    assert pin.computeTotalMass(model) == pytest.approx(m.body_mass.sum(), abs=1e-12)
    for _ in range(10):
        q_mj, q_pin = random_state(m)
        d.qpos[:] = q_mj
        mujoco.mj_forward(m, d)
        com = pin.centerOfMass(model, data, q_pin)
        np.testing.assert_allclose(com, d.subtree_com[1], atol=1e-8)
        M_pin = pin.crba(model, data, q_pin)
        M_pin = np.triu(M_pin) + np.triu(M_pin, 1).T
        M_mj = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, M_mj)
        # MuJoCo's free joint takes its linear velocity in the world frame, Pinocchio in
        # the base frame: v_mj = T v_pin.
        T = np.eye(m.nv)
        T[:3, :3] = d.xmat[1].reshape(3, 3)
        np.testing.assert_allclose(T.T @ M_mj @ T, M_pin, atol=1e-8)


def test_urdf_loads_with_same_mass_and_com(tmp_path, mj, pino):
    path = tmp_path / "bhr_w.urdf"
    path.write_text(urdf_string())
    urdf = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
    model, data = pino
    assert pin.computeTotalMass(urdf) == pytest.approx(pin.computeTotalMass(model), abs=1e-9)
    assert urdf.nv == model.nv
    for _ in range(5):
        _, q = random_state(mj[0])
        # The URDF's continuous wheels are (cos, sin) pairs in Pinocchio.
        q_urdf = np.zeros(urdf.nq)
        q_urdf[:7] = q[:7]
        for jid in range(2, model.njoints):
            value = q[model.idx_qs[jid]]
            u = urdf.getJointId(model.names[jid])
            i = urdf.idx_qs[u]
            if urdf.nqs[u] == 2:
                q_urdf[i:i + 2] = np.cos(value), np.sin(value)
            else:
                q_urdf[i] = value
        c_urdf = pin.centerOfMass(urdf, urdf.createData(), q_urdf)
        np.testing.assert_allclose(c_urdf, pin.centerOfMass(model, data, q), atol=1e-9)


def test_com_jacobian_matches_finite_differences():
    dyn = Dynamics()
    quat = RNG.normal(size=4)
    quat /= np.linalg.norm(quat)
    q = RNG.uniform(-0.8, 0.8, len(ACTUATED))
    dyn.update(quat, q)
    J = dyn.com_jacobian()
    R0 = dyn.R_w.copy()
    p0 = R0 @ dyn.body_com()
    eps = 1e-7
    for k in range(len(ACTUATED)):
        dq = q.copy()
        dq[k] += eps
        dyn.update(quat, dq)
        # The CoM's motion relative to the axle, seen in the axes of Sigma_w at q.
        moved = R0.T @ (dyn.R_w @ dyn.body_com() - p0) / eps
        np.testing.assert_allclose(moved, J[:, 3 + k], atol=1e-5)
    # Torso columns: pitch about the axle (which does not turn Sigma_w itself).
    q = balanced_stance(0.6, dyn)
    quat = pitch_quat(0.3)
    dyn.update(quat, q)
    J, p0 = dyn.com_jacobian(), dyn.body_com()
    dyn.update(pitch_quat(0.3 + eps), q)
    np.testing.assert_allclose((dyn.body_com() - p0) / eps, J[:, 1], atol=1e-5)


@pytest.mark.parametrize("feet", [1, 2, 3, 4, 6])
def test_least_norm_is_numpys_minimum_norm_least_squares(feet):
    """Full column rank, and the support problem's shape: the base rows of vertical
    contact forces span only z force and two moments, so four feet or more are rank 3."""
    for full_rank in (True, False):
        A = RNG.normal(size=(6, feet))
        if not full_rank:
            A[0:2], A[5] = 0.0, 0.0
        b = RNG.normal(size=6)
        np.testing.assert_allclose(least_norm(A, b), np.linalg.lstsq(A, b, rcond=None)[0],
                                   rtol=1e-10, atol=1e-12)


def test_pendulum_inertias_match_mujoco():
    """h, I_theta, I_gamma (12)-(14) against MuJoCo's own body inertias."""
    dyn = Dynamics()
    q = balanced_stance(0.6, dyn)
    pend = dyn.pendulum()
    m = compile_robot(ground=False)
    d = mujoco.MjData(m)
    d.qpos[3:7] = pitch_quat(0.0)
    jadr = [m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)] for n in ACTUATED]
    d.qpos[jadr] = q
    mujoco.mj_forward(m, d)
    names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b) for b in range(m.nbody)]
    body = [b for b in range(1, m.nbody) if names[b] not in ("left_wheel", "right_wheel")]
    axle = 0.5 * (d.xpos[names.index("left_wheel")] + d.xpos[names.index("right_wheel")])
    inertia = np.zeros((3, 3))
    for b in body:
        R = d.ximat[b].reshape(3, 3)
        r = d.xipos[b] - axle
        inertia += R @ np.diag(m.body_inertia[b]) @ R.T
        inertia += m.body_mass[b] * (r @ r * np.eye(3) - np.outer(r, r))
    assert pend.h_m == pytest.approx(0.6, abs=1e-6)
    assert pend.I_theta_kgm2 == pytest.approx(inertia[1, 1], rel=1e-9)
    # (14) keeps only P_x^2 of the parallel-axis term; the body is symmetric, P_y = 0.
    assert pend.I_gamma_kgm2 == pytest.approx(inertia[2, 2], rel=1e-9)


@pytest.mark.parametrize("h", [0.48, 0.72])
def test_paper_com_heights_are_balanced_postures(h):
    """Figure 20: the body CoM goes from 0.48 m to 0.72 m above the wheel axis."""
    dyn = Dynamics()
    q = balanced_stance(h, dyn)
    p = dyn.body_com()
    assert p[2] == pytest.approx(h, abs=1e-5)
    assert abs(p[0]) < 1e-5
    for name, value in zip(ACTUATED, q, strict=True):
        spec = next(j for j in DEFAULT.joints if j.name == name)
        assert spec.range_rad[0] <= value <= spec.range_rad[1]
