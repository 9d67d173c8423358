"""The simplified body model of the paper's Figure 5b: three links in the sagittal plane.

The body (everything but the two drive wheels) is lumped into a calf, a thigh and an
upper body (torso, head, hip brackets and both arms held in `params.posture.arm_stand`),
each link taking both sides' bodies. Masses, CoMs and inertias come from `params.links()`
placed by the kinematic tree of `wheelleg.robot.tree`, so this model and the full robot
share one description.

Frames. Sigma_w: origin at the midpoint of the drive-wheel axles, x forward, z up
(paper, Figure 5). A link pitch phi is a rotation about y; positive tips the link's +z
forward, as the torso pitch of the rest of the stack.

Coordinates beta = [beta1, beta2, beta3, beta4] [rad] as in the paper: beta1 hip roll
(zero: the model is planar), beta2 hip pitch and beta3 knee with this robot's joint
signs (tree.py: hip pitch < 0 swings the thigh forward, knee > 0 the calf backward),
beta4 the calf's absolute angle from Sigma_w's x axis to the axle-to-knee direction:
pi/2 standing upright, smaller as the knee moves ahead of the axle, negative once the
knee is below the axle (kneeling). Hence the link pitches
    calf phi_c = pi/2 - beta4,  thigh phi_t = phi_c - beta3,  upper body phi_u = phi_t - beta2.

The module also holds a small forward kinematics of the tree (`body_poses`,
`shape_lowest_z`), which the crawl and kneel models use for ground clearance.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import numpy as np

from wheelleg.robot.params import DEFAULT, RobotParams
from wheelleg.robot.rotations import axis_rotation, quat_matrix
from wheelleg.robot.tree import RobotTree, Shape, build_tree

Pose = tuple[np.ndarray, np.ndarray]
"""World-from-body rotation (3, 3) and body origin [m] (3,)."""

ARM_JOINTS = ("shoulder_pitch", "shoulder_roll", "elbow")
"""Arm joints in the order of `wheelleg.robot.params.Posture.arm_stand`."""


def body_poses(tree: RobotTree, q_rad: Mapping[str, float],
               base_rotation: np.ndarray | None = None,
               base_position_m: np.ndarray | None = None) -> dict[str, Pose]:
    """World pose of every body frame for joint angles `q_rad` [rad] by joint name (a
    joint left out stays at zero), the root placed at `base_rotation`, `base_position_m`
    (identity and origin by default)."""
    root: Pose = (np.eye(3) if base_rotation is None else np.asarray(base_rotation),
                  np.zeros(3) if base_position_m is None else np.asarray(base_position_m))
    poses: dict[str, Pose] = {}
    for b in tree.bodies:
        if b.parent is None:
            poses[b.name] = root
            continue
        R, p = poses[b.parent]
        p = p + R @ np.asarray(b.pos)
        if b.joint is not None:
            R = R @ axis_rotation(b.axis, q_rad.get(b.joint.name, 0.0))
        poses[b.name] = (R, p)
    return poses


def shape_lowest_z(shape: Shape, pose: Pose) -> float:
    """Height [m] of the lowest point of `shape` on a body at world `pose`."""
    R_body, p_body = pose
    R = R_body @ quat_matrix(shape.quat)
    z = float(p_body[2] + R_body[2] @ np.asarray(shape.pos))
    up = R[2]  # world z of the shape's axes
    if shape.kind == "sphere":
        return z - shape.size[0]
    if shape.kind == "capsule":
        r, half = shape.size
        return z - half * abs(up[2]) - r
    if shape.kind == "cylinder":
        r, half = shape.size
        return z - half * abs(up[2]) - r * np.sqrt(max(0.0, 1.0 - up[2] ** 2))
    if shape.kind == "box":
        return z - float(np.abs(up) @ np.asarray(shape.size))
    raise ValueError(f"unknown shape kind {shape.kind!r}")


def lowest_points(tree: RobotTree, poses: Mapping[str, Pose],
                  roles: Iterable[str]) -> dict[str, float]:
    """Lowest height [m] of each collision shape whose role is in `roles`, by shape name."""
    keep = set(roles)
    return {s.name: shape_lowest_z(s, poses[b.name])
            for b in tree.bodies for s in b.shapes if s.role in keep}


def arm_stand_angles(params: RobotParams) -> dict[str, float]:
    """Both arms' joint angles [rad] by name in the balancing posture `arm_stand`."""
    return {f"{side}_{j}": a for side in params.sides
            for j, a in zip(ARM_JOINTS, params.posture.arm_stand, strict=True)}


def _planar(phi_rad: float) -> np.ndarray:
    """R_y(phi) acting on (x, z)."""
    c, s = np.cos(phi_rad), np.sin(phi_rad)
    return np.array([[c, s], [-s, c]])


@dataclass(frozen=True, eq=False)
class Link:
    """One lumped link of the model, both sides together."""

    name: str
    mass_kg: float
    """[kg]"""
    com_m: np.ndarray
    """CoM (x, z) in the zero posture, torso frame [m], (2,)."""
    inertia_kgm2: np.ndarray
    """Inertia about the link CoM, axes of the zero posture [kg m^2], (3, 3); includes
    the lateral spread of the two sides."""


def _lump(name: str, tree: RobotTree, poses: Mapping[str, Pose], bodies: Iterable[str]) -> Link:
    """Composite mass properties of `bodies` at `poses` (parallel-axis theorem)."""
    parts = []
    for b in map(tree.body, bodies):
        R, p = poses[b.name]
        inertial = b.inertial
        parts.append((inertial.mass_kg, p + R @ np.asarray(inertial.com_m),
                      R @ np.diag(inertial.inertia_kgm2) @ R.T))
    mass = sum(m for m, _, _ in parts)
    com = sum(m * c for m, c, _ in parts) / mass
    inertia = sum(own + m * (np.dot(c - com, c - com) * np.eye(3) - np.outer(c - com, c - com))
                  for m, c, own in parts)
    return Link(name, mass, com[[0, 2]], inertia)


@dataclass(frozen=True, eq=False)
class ThreeLinkModel:
    """The 3-link body model (paper, Figure 5b; Table 2)."""

    links: tuple[Link, Link, Link]
    """Calf, thigh, upper body."""
    pivots_m: np.ndarray
    """Axle, knee and hip midpoints (x, z) in the zero posture, torso frame [m], (3, 2):
    link i turns about pivot i."""

    @classmethod
    def from_params(cls, params: RobotParams = DEFAULT) -> ThreeLinkModel:
        """Lump the tree of `params`: legs straight, arms in `arm_stand`."""
        tree = build_tree(params)
        poses = body_poses(tree, arm_stand_angles(params))
        sides = params.sides
        calf = [f"{s}_{b}" for s in sides for b in ("calf", "ankle")]
        thigh = [f"{s}_thigh" for s in sides]
        wheels = {f"{s}_wheel" for s in sides}
        upper = [b.name for b in tree.bodies if b.name not in {*calf, *thigh, *wheels}]

        def midpoint(body: str) -> np.ndarray:
            return np.mean([poses[f"{s}_{body}"][1][[0, 2]] for s in sides], axis=0)

        return cls((_lump("calf", tree, poses, calf), _lump("thigh", tree, poses, thigh),
                    _lump("upper_body", tree, poses, upper)),
                   np.array([midpoint("wheel"), midpoint("calf"), midpoint("thigh")]))

    @property
    def mass_kg(self) -> float:
        """Body mass M [kg] (all but the drive wheels)."""
        return sum(link.mass_kg for link in self.links)

    @staticmethod
    def pitches(beta: np.ndarray) -> np.ndarray:
        """Pitch [rad] of calf, thigh and upper body for `beta` (module docstring)."""
        b1, b2, b3, b4 = np.asarray(beta, dtype=float)
        if abs(b1) > 1e-9:
            raise ValueError(f"the planar 3-link model has no hip roll (beta1 = {b1} rad)")
        calf = np.pi / 2 - b4
        return np.array([calf, calf - b3, calf - b3 - b2])

    def _frames(self, beta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pivot positions (3, 2) and link CoMs (3, 2) in Sigma_w [m]."""
        pivots = np.zeros((3, 2))
        coms = np.zeros((3, 2))
        for i, (link, phi) in enumerate(zip(self.links, self.pitches(beta), strict=True)):
            R = _planar(phi)
            coms[i] = pivots[i] + R @ (link.com_m - self.pivots_m[i])
            if i + 1 < len(self.links):
                pivots[i + 1] = pivots[i] + R @ (self.pivots_m[i + 1] - self.pivots_m[i])
        return pivots, coms

    def joint_positions(self, beta: np.ndarray) -> np.ndarray:
        """Axle (the origin), knee and hip midpoints (x, z) in Sigma_w [m], (3, 2)."""
        return self._frames(beta)[0]

    def torso_placement(self, beta: np.ndarray) -> Pose:
        """Torso frame in Sigma_w: rotation (3, 3) and origin [m] (3,), for placing the
        full tree in the model's posture."""
        phi_u = self.pitches(beta)[2]
        hip = self.joint_positions(beta)[2]
        origin = hip - _planar(phi_u) @ self.pivots_m[2]  # torso origin is (0, 0) at zero
        return axis_rotation((0.0, 1.0, 0.0), phi_u), np.array([origin[0], 0.0, origin[1]])

    def com(self, beta: np.ndarray) -> np.ndarray:
        """Body CoM P_CoM (x, z) in Sigma_w [m], (2,): equations (5) and (23)."""
        coms = self._frames(beta)[1]
        masses = np.array([link.mass_kg for link in self.links])
        return masses @ coms / self.mass_kg

    def com_jacobian(self, beta: np.ndarray) -> np.ndarray:
        """d P_CoM / d [beta2, beta3] (2, 2) [m/rad]: the actuated hip pitch and knee,
        beta4 held. Raising a joint angle pitches every link above it back about the
        joint, so dP = sum_above m_i (-(z_i - z_j), x_i - x_j) / M."""
        pivots, coms = self._frames(beta)
        masses = np.array([link.mass_kg for link in self.links])
        columns = []
        for j in (2, 1):  # hip pivot (beta2), knee pivot (beta3)
            above = slice(j, None)
            m = masses[above].sum()
            d = masses[above] @ coms[above] / m - pivots[j]
            columns.append(m * np.array([-d[1], d[0]]) / self.mass_kg)
        return np.column_stack(columns)

    def inertia(self, beta: np.ndarray) -> tuple[float, float]:
        """(I_theta, I_gamma) [kg m^2] of (6): the body's inertia about Sigma_w's y axis
        (the wheel axis) and z axis, point masses m_i r_i^2 plus each link's own inertia."""
        coms = self._frames(beta)[1]
        i_theta = i_gamma = 0.0
        for link, phi, (x, z) in zip(self.links, self.pitches(beta), coms, strict=True):
            R = axis_rotation((0.0, 1.0, 0.0), phi)
            own = R @ link.inertia_kgm2 @ R.T
            i_theta += link.mass_kg * (x * x + z * z) + own[1, 1]
            i_gamma += link.mass_kg * x * x + own[2, 2]
        return i_theta, i_gamma

    def balanced_calf_angle(self, hip_pitch_rad: float, knee_rad: float) -> float:
        """beta4 [rad] that puts the body CoM straight above the axle (P_CoM_x = 0) for
        the given hip pitch and knee: beta4 turns the whole body rigidly about the axle."""
        x, z = self.com(np.array([0.0, hip_pitch_rad, knee_rad, np.pi / 2]))
        return float(np.pi / 2 + np.arctan2(x, z))
