"""An independent forward kinematics of the robot tree, for the model tests only.

Homogeneous transforms and SciPy rotations built straight from tree.py's body positions,
joint axes, inertials and shapes. It deliberately shares no code with
`wheelleg.models`, which the tests check against it; shapes are located by sampling
their surfaces rather than by closed forms.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

import numpy as np
from scipy.spatial.transform import Rotation

from wheelleg.robot.tree import RobotTree, Shape

Y = np.array([0.0, 1.0, 0.0])


def pose(rotation: np.ndarray | None = None,
         position: Iterable[float] = (0.0, 0.0, 0.0)) -> np.ndarray:
    """4x4 homogeneous transform."""
    T = np.eye(4)
    if rotation is not None:
        T[:3, :3] = rotation
    T[:3, 3] = tuple(position)
    return T


def pitch(angle_rad: float) -> np.ndarray:
    """Rotation about y by `angle_rad`."""
    return Rotation.from_rotvec(Y * angle_rad).as_matrix()


def world_transforms(tree: RobotTree, q: Mapping[str, float],
                     base: np.ndarray) -> dict[str, np.ndarray]:
    """World transform of every body for joint angles `q` [rad] by name."""
    out: dict[str, np.ndarray] = {}
    for b in tree.bodies:
        local = pose(position=b.pos)
        if b.joint is not None:
            angle = q.get(b.joint.name, 0.0)
            local[:3, :3] = Rotation.from_rotvec(np.asarray(b.axis) * angle).as_matrix()
        out[b.name] = base.copy() if b.parent is None else out[b.parent] @ local
    return out


def origin(T: dict[str, np.ndarray], body: str) -> np.ndarray:
    return T[body][:3, 3]


def axis(T: dict[str, np.ndarray], body: str, k: int) -> np.ndarray:
    """World direction of a body's k-th frame axis."""
    return T[body][:3, k]


def com_and_mass(tree: RobotTree, T: dict[str, np.ndarray],
                 skip: Iterable[str] = ()) -> tuple[np.ndarray, float]:
    skipped = set(skip)
    bodies = [b for b in tree.bodies if b.name not in skipped and b.inertial.mass_kg > 0]
    mass = sum(b.inertial.mass_kg for b in bodies)
    com = sum(b.inertial.mass_kg * (T[b.name] @ np.r_[b.inertial.com_m, 1.0])[:3]
              for b in bodies) / mass
    return com, mass


def inertia_about_line(tree: RobotTree, T: dict[str, np.ndarray], point: np.ndarray,
                       direction: np.ndarray, skip: Iterable[str] = ()) -> float:
    """Moment of inertia [kg m^2] about the line through `point` along unit `direction`."""
    skipped = set(skip)
    total = 0.0
    for b in tree.bodies:
        if b.name in skipped or b.inertial.mass_kg == 0:
            continue
        R = T[b.name][:3, :3]
        c = (T[b.name] @ np.r_[b.inertial.com_m, 1.0])[:3] - point
        d = c - (c @ direction) * direction
        own = R @ np.diag(b.inertial.inertia_kgm2) @ R.T
        total += b.inertial.mass_kg * d @ d + direction @ own @ direction
    return total


def _sphere_points(radius: float, n: int = 6000) -> np.ndarray:
    """Fibonacci points on a sphere."""
    i = np.arange(n) + 0.5
    z = 1 - 2 * i / n
    phi = np.pi * (1 + 5**0.5) * i
    r = np.sqrt(1 - z * z)
    return radius * np.column_stack((r * np.cos(phi), r * np.sin(phi), z))


def surface_samples(shape: Shape, T_body: np.ndarray) -> np.ndarray:
    """World points sampled on the shape's surface (boxes: corners; cylinders: rims)."""
    w, x, y, z = shape.quat
    local = pose(Rotation.from_quat((x, y, z, w)).as_matrix(), shape.pos)
    if shape.kind == "sphere":
        pts = _sphere_points(shape.size[0])
    elif shape.kind == "capsule":
        r, half = shape.size
        end = np.array([0.0, 0.0, half])
        ball = _sphere_points(r)
        pts = np.vstack((ball + end, ball - end))
    elif shape.kind == "cylinder":
        r, half = shape.size
        t = np.linspace(0, 2 * np.pi, 7200, endpoint=False)
        end = np.array([0.0, 0.0, half])
        rim = np.column_stack((r * np.cos(t), r * np.sin(t), np.zeros_like(t)))
        pts = np.vstack((rim + end, rim - end))
    else:
        pts = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        pts = pts * np.asarray(shape.size)
    Tw = T_body @ local
    return pts @ Tw[:3, :3].T + Tw[:3, 3]


def lowest(tree: RobotTree, T: dict[str, np.ndarray]) -> dict[str, tuple[float, str]]:
    """Lowest sampled height [m] and role of every shape, by shape name."""
    return {s.name: (float(surface_samples(s, T[b.name])[:, 2].min()), s.role)
            for b in tree.bodies for s in b.shapes}


def lowest_point(tree: RobotTree, T: dict[str, np.ndarray], shape_name: str) -> np.ndarray:
    """The lowest sampled point of one shape."""
    body, shape = next((b, s) for b in tree.bodies for s in b.shapes if s.name == shape_name)
    pts = surface_samples(shape, T[body.name])
    return pts[np.argmin(pts[:, 2])]
