"""The dynamics library: a Pinocchio model of the robot for the controllers.

Built from the same kinematic tree as the MuJoCo model (not parsed from a file, so it
cannot inherit a parser's bugs; tests hold the two to the same mass matrix). It gives
the quantities the paper's controllers ask of "the dynamics library": the body CoM and
its velocity in the wheel-axis frame (5)/(23), the CoM Jacobian (29), the body's
composite inertia, and from them h, I_theta, I_gamma (12)-(14).

"Body" means everything but the two drive wheels: the pendulum of the wheeled inverted
pendulum model (paper, Section 3.2.1).

The wheel-axis frame Sigma_w: origin at the midpoint of the two drive-wheel centres,
z up (world vertical), y along the horizontal projection of the axle (left wheel side),
x = y cross z, forward.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from math import hypot

import numpy as np
import pinocchio as pin
from scipy.linalg import lapack

from wheelleg.robot.joints import ACTUATED
from wheelleg.robot.params import DEFAULT, RobotParams
from wheelleg.robot.tree import RobotTree, build_tree
from wheelleg.robot.tree_kinematics import (
    TreeArrays,
    composite_inertia,
    gravity_and_contacts,
    wheel_frame_state,
)

_LOCAL_WORLD_ALIGNED = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_EPS = float(np.finfo(float).eps)


def _joint_model(axis: tuple[float, float, float]) -> pin.JointModel:
    named = {(1.0, 0.0, 0.0): pin.JointModelRX, (0.0, 1.0, 0.0): pin.JointModelRY,
             (0.0, 0.0, 1.0): pin.JointModelRZ}
    if tuple(axis) in named:
        return named[tuple(axis)]()
    return pin.JointModelRevoluteUnaligned(np.asarray(axis, dtype=float))


def _inertia(body_inertial) -> pin.Inertia:
    return pin.Inertia(body_inertial.mass_kg, np.asarray(body_inertial.com_m),
                       np.diag(body_inertial.inertia_kgm2))


def build_pinocchio(params: RobotParams = DEFAULT, tree: RobotTree | None = None) -> pin.Model:
    """The robot as a Pinocchio model: free-flyer torso, then the tree's joints in order.

    Welded bodies (the ankle sensor frames) become frames of their parent joint. Every
    body gets a BODY frame of its own name.
    """
    tree = tree or build_tree(params)
    model = pin.Model()
    model.name = "bhr_w"
    # body name -> (joint id carrying it, placement of the body frame in that joint)
    carrier: dict[str, tuple[int, pin.SE3]] = {}
    armature: list[float] = [0.0] * 6
    for b in tree.bodies:
        if b.parent is None:
            jid = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "root")
            placement = pin.SE3.Identity()
        else:
            parent_jid, parent_pose = carrier[b.parent]
            offset = parent_pose * pin.SE3(np.eye(3), np.asarray(b.pos))
            if b.joint is None:
                jid, placement = parent_jid, offset
            else:
                j = b.joint
                jid = model.addJoint(parent_jid, _joint_model(b.axis), offset, j.name)
                lo, hi = j.range_rad
                big = 1e3
                model.lowerPositionLimit[model.idx_qs[jid]] = lo if np.isfinite(lo) else -big
                model.upperPositionLimit[model.idx_qs[jid]] = hi if np.isfinite(hi) else big
                armature.append(j.armature_kgm2)
                placement = pin.SE3.Identity()
        if b.inertial.mass_kg > 0:
            model.appendBodyToJoint(jid, _inertia(b.inertial), placement)
        model.addFrame(pin.Frame(b.name, jid, placement, pin.FrameType.BODY))
        carrier[b.name] = (jid, placement)
    model.armature = np.asarray(armature)
    return model


@cache
def _gelss_work(rows: int, cols: int) -> int:
    work, _ = lapack.dgelss_lwork(rows, cols, 1)
    return int(work)


def least_norm(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """`numpy.linalg.lstsq(A, b, rcond=None)[0]` for A (m, n), n <= m, b (m,): the
    minimum-norm least-squares solution, singular values below eps max(m, n) times the
    largest dropped. By LAPACK's plain-SVD dgelss, called directly: at these sizes
    (6 x 2 to 6 x 6) numpy's checks around its divide-and-conquer dgelsd cost more than
    the solve, and dgelsd itself takes twice as long as dgelss."""
    rows, cols = A.shape
    _, x, _, _, _, info = lapack.dgelss(A, b[:, None], cond=_EPS * max(rows, cols),
                                        lwork=_gelss_work(rows, cols))
    if info != 0:
        raise np.linalg.LinAlgError(f"dgelss: the SVD did not converge (info {info})")
    return x[:cols, 0]


@dataclass
class Pendulum:
    """The wheeled-inverted-pendulum quantities of the current posture (12)-(14)."""

    h_m: float
    """Distance from the wheel axis to the body CoM (12) [m]."""
    I_theta_kgm2: float
    """Body inertia about the wheel axis (13) [kg m^2]."""
    I_gamma_kgm2: float
    """Body inertia about the vertical through the axle midpoint (14) [kg m^2]."""
    com_m: np.ndarray
    """Body CoM in Sigma_w [m], (3,)."""


class Dynamics:
    """Body CoM, CoM Jacobian and pendulum inertias of the robot at a given state.

    The state is what the robot measures: the torso attitude (IMU) and the actuated
    joint angles; the base position does not matter for anything expressed in Sigma_w.
    Call `update` once per control cycle, then read what is needed.

    `update` runs the tree's kinematics as a compiled kernel (`robot/tree_kinematics.py`)
    rather than through Pinocchio; Pinocchio's `data` is brought to the same state
    when something reads it.
    """

    def __init__(self, params: RobotParams = DEFAULT) -> None:
        self.params = params
        self.model = build_pinocchio(params)
        self._data = self.model.createData()
        m = self.model
        self.total_mass_kg = float(pin.computeTotalMass(m))
        self.wheel_joint_ids = [m.getJointId(f"{s}_wheel") for s in params.sides]
        self.wheel_mass_kg = float(sum(m.inertias[j].mass for j in self.wheel_joint_ids))
        self.body_mass_kg = self.total_mass_kg - self.wheel_mass_kg
        # Columns of the actuated joints in the Pinocchio velocity vector.
        self.v_index = np.array([m.idx_vs[m.getJointId(n)] for n in ACTUATED])
        self.q_index = np.array([m.idx_qs[m.getJointId(n)] for n in ACTUATED])
        # Velocity columns the CoM Jacobian keeps: torso rotation, actuated joints.
        self._columns = np.concatenate(([3, 4, 5], self.v_index))
        self._joint_id = {name: m.getJointId(name) for name in m.names}
        self._frame_id = {f.name: m.getFrameId(f.name) for f in m.frames}
        frames = [m.frames[i] for i in range(len(m.frames))]
        self._frame_joint = {f.name: (int(f.parentJoint), np.array(f.placement.translation))
                             for f in frames}
        """Each frame's joint and its origin in that joint's frame [m]."""
        self.q = pin.neutral(m)
        self.v = np.zeros(m.nv)
        self._origin = (0.0, 0.0, 0.0)
        """Axle midpoint in the (torso-at-origin) world frame [m]."""
        self._heading = (1.0, 0.0)
        """cos, sin of Sigma_w's heading in that frame."""
        self._com = np.zeros(3)
        self._com_velocity = np.zeros(3)
        self.axle_velocity = (0.0, 0.0, 0.0)
        """Velocity of the axle midpoint relative to the torso origin, world axes [m/s]."""
        self.wheel_spin = (0.0, 0.0)
        """The drive wheels' (left, right) angular velocity about their own axle, their
        frames' y [rad/s]: the torso's rotation and the legs' included."""
        self._jacobians = False
        self._synced = False
        """Pinocchio's `data` holds the kinematics of the state set last."""
        self._tree = TreeArrays(m)
        self._frames = self._tree.frames()
        self._R = self._frames[:m.njoints, :9].reshape(m.njoints, 3, 3)
        """The joints' world rotations in the kernel's output (a view)."""
        self._select = np.concatenate((self.wheel_joint_ids, self.q_index, self.v_index))
        self._masses = np.array((self.total_mass_kg, 0.5 * self.wheel_mass_kg,
                                 self.body_mass_kg))
        self._inertia = np.zeros(13)
        self._gravity = np.asarray(m.gravity.linear).copy()
        self._feet: dict[tuple[str, ...], np.ndarray] = {}
        self._out = np.zeros(19)
        self._out[16:] = self._masses
        self._no_rate = np.zeros(3)
        self._no_dq = np.zeros(len(ACTUATED))

    @property
    def data(self) -> pin.Data:
        """Pinocchio's data, its kinematics (placements, velocities, CoM) those of the
        state `update` set (computed on the first read after it)."""
        if not self._synced:
            pin.centerOfMass(self.model, self._data, self.q, self.v)
            self._synced = True
        return self._data

    def rotation(self, joint_id: int) -> np.ndarray:
        """World rotation of a joint's frame at the state set (3, 3): Pinocchio's
        `data.oMi[joint_id].rotation`, from the kernel."""
        return self._R[joint_id]

    def configuration(self, imu_quat_wxyz: np.ndarray, q_act: np.ndarray) -> np.ndarray:
        """Pinocchio configuration with the torso at the origin [m] and the given attitude."""
        q = self.q.copy()
        w, x, y, z = imu_quat_wxyz
        q[3:7] = (x, y, z, w)
        q[self.q_index] = q_act
        return q

    def update(self, imu_quat_wxyz: np.ndarray, q_act: np.ndarray,
               gyro_radps: np.ndarray | None = None, dq_act: np.ndarray | None = None) -> None:
        """Set the state: torso attitude (w, x, y, z), joint angles [rad] and, for
        velocities, the torso angular velocity in the torso frame [rad/s] and joint
        velocities [rad/s] (`wheelleg.robot.joints` order).

        Runs in every control cycle: one kinematics pass (with velocities) gives the
        body CoM and its velocity in Sigma_w; Jacobians are computed only when asked.
        """
        out, tree, array = self._out, self._tree, np.asarray  # any sequences, as floats
        wheel_frame_state(
            array(imu_quat_wxyz, dtype=float), array(q_act, dtype=float),
            self._no_rate if gyro_radps is None else array(gyro_radps, dtype=float),
            self._no_dq if dq_act is None else array(dq_act, dtype=float), self.q, self.v,
            tree.index, tree.body, self._frames, self._select, out)
        cx, cy, cz, ux, uy, uz, ox, oy, oz, c, s, ax, ay, az, wL, wR = out[:16].tolist()
        self._com = np.array((cx, cy, cz))
        self._com_velocity = np.array((ux, uy, uz))
        self._origin, self._heading = (ox, oy, oz), (c, s)
        self.axle_velocity = (ax, ay, az)
        self.wheel_spin = (wL, wR)
        self._jacobians = self._synced = False

    @property
    def kinematics(self) -> np.ndarray:
        """The kinematics kernel's output for the state set, (19,), not to be written
        into: the body CoM in Sigma_w [m] and its velocity [m/s], the axle midpoint
        [m], cos and sin of the heading, the axle's velocity [m/s] and the wheels' spins
        [rad/s] (`body_com`, `body_com_velocity`, `heading`, `axle_velocity`,
        `wheel_spin` as one array, for compiled callers), then the masses [kg]
        (`tree_kinematics.wheel_frame_state`)."""
        return self._out

    def _joint_jacobians(self) -> None:
        if not self._jacobians:
            pin.computeJointJacobians(self.model, self._data, self.q)
            self._jacobians = True

    @property
    def heading(self) -> tuple[float, float]:
        """cos, sin of the heading of Sigma_w's x axis in the (torso-at-origin) world
        frame."""
        return self._heading

    @property
    def R_w(self) -> np.ndarray:
        """Orientation of Sigma_w in the (torso-at-origin) world frame, (3, 3)."""
        c, s = self._heading
        # Columns x, y, z of Sigma_w: x = y cross z is (y_y, -y_x, 0).
        return np.array(((c, -s, 0.0), (s, c, 0.0), (0.0, 0.0, 1.0)))

    def to_wheel_frame(self, p_world: np.ndarray | list[float]) -> np.ndarray:
        """A point of the (torso-at-origin) world frame, in Sigma_w [m]."""
        x, y, z = p_world
        ox, oy, oz = self._origin
        c, s = self._heading
        dx, dy = x - ox, y - oy
        return np.array((c * dx + s * dy, c * dy - s * dx, z - oz))

    def body_com(self) -> np.ndarray:
        """Body CoM (all but the drive wheels) in Sigma_w [m], (3,): P_CoM of (5)/(23)."""
        return self._com

    def com_jacobian(self) -> np.ndarray:
        """Jacobian (29) of the body CoM relative to the axle midpoint, in Sigma_w axes,
        (3, 3 + 14): columns are the torso angular velocity (torso frame) then the
        actuated joint velocities. Base translation does not move the relative CoM; the
        turning of Sigma_w itself (a yaw of the axle) is not included."""
        m, d = self.model, self.data  # the subtrees' CoMs of `centerOfMass`
        self._joint_jacobians()
        pin.jacobianCenterOfMass(m, d, False)
        frame = _LOCAL_WORLD_ALIGNED
        jL, jR = self.wheel_joint_ids
        JLR = pin.getJointJacobian(m, d, jL, frame)[:3] + pin.getJointJacobian(m, d, jR, frame)[:3]
        mw, M, Mb = 0.5 * self.wheel_mass_kg, self.total_mass_kg, self.body_mass_kg
        J = (M * d.Jcom - mw * JLR) / Mb - 0.5 * JLR
        return self.R_w.T @ J[:, self._columns]

    def body_com_velocity(self) -> np.ndarray:
        """Velocity of the body CoM relative to the axle midpoint, Sigma_w axes [m/s]."""
        return self._com_velocity

    def pendulum(self) -> Pendulum:
        """h, I_theta, I_gamma of the current posture, by (12)-(14): the body's inertia
        from the kernel's placements (`tree_kinematics.composite_inertia`)."""
        inertia = self._inertia
        composite_inertia(self._tree.body, self._frames, self._select[:2], inertia)
        # Rotational inertia at the body CoM about Sigma_w's y (the axle) and z axes.
        Ixx, Ixy, Iyy, Izz = inertia[[4, 5, 8, 12]].tolist()
        c, s = self._heading
        I_axle = s * s * Ixx - 2 * s * c * Ixy + c * c * Iyy
        p = self.body_com()
        px, pz = float(p[0]), float(p[2])
        M = self.body_mass_kg
        return Pendulum(h_m=hypot(px, pz), I_theta_kgm2=I_axle + M * (px * px + pz * pz),
                        I_gamma_kgm2=Izz + M * px * px, com_m=p)

    def support_torques(self, feet: list[str]) -> tuple[np.ndarray, np.ndarray]:
        """Joint torques [N m] that hold the current posture statically on `feet`, and
        the vertical ground forces [N] they assume.

        Feet are named by their joint: wheels ('left_wheel', 'right_wrist_wheel', ...)
        touching the ground below their axle, or knee pads ('left_knee'). The gravity
        wrench on the floating base is balanced by vertical contact forces (the
        least-norm distribution of the weight over the feet), and the actuated joints
        take the rest of the gravity torques: tau = S (g(q) - sum_i J_i^T f_i z).
        Needs `update` with the attitude.
        """
        # Gravity and the feet's vertical Jacobian rows from the kinematics kernel's
        # placements (`tree_kinematics.gravity_and_contacts`).
        # A foot touches the ground straight below its joint axis (a wheel's axle, the
        # knee pad's centre), where the vertical velocity is the joint origin's: the
        # Jacobian's z row serves for the contact point.
        ids = self._feet.get(tuple(feet))
        if ids is None:
            ids = self._feet[tuple(feet)] = np.array([self._joint_id[f] for f in feet])
        g, Jz = np.empty(self.model.nv), np.empty((len(feet), self.model.nv))
        tree = self._tree
        gravity_and_contacts(tree.index, tree.body, self._frames, self._gravity, ids, g, Jz)
        # Base rows: 6 equations, of which z force, roll and pitch moment carry gravity;
        # four feet or more are statically indeterminate: the least-norm distribution.
        f = least_norm(Jz[:, :6].T, g[:6])
        tau = g - Jz.T @ f
        return tau[self.v_index], f

    def subtree_inertia(self, joints: list[str]) -> pin.Inertia:
        """Mass properties of the bodies the named joints carry (each joint's subtree,
        drive wheels included) in the current posture, about the (torso-at-origin) world
        frame's origin, world axes: sum over the bodies of their placed inertias. Needs
        `update` with the attitude and joints."""
        m, oMi = self.model, self.data.oMi
        total = pin.Inertia.Zero()
        for name in joints:
            for k in m.subtrees[self._joint_id[name]]:
                total += oMi[k].act(m.inertias[k])
        return total

    def frame_position(self, name: str) -> np.ndarray:
        """Origin of a body frame (e.g. 'left_wheel', 'left_calf' = knee) in Sigma_w [m]:
        its place in its joint's frame, placed by the kinematics kernel."""
        j, t = self._frame_joint[name]
        return self.to_wheel_frame((self._R[j] @ t + self._frames[j, 9:12]).tolist())
