"""Rotations: quaternions (w, x, y, z), rotation matrices and roll-pitch-yaw angles.

The one place for them: the simulators, the controllers' postures, the model exports
and the telemetry all turn attitudes with these, and none needs a simulator to do it.
Angles [rad]; roll-pitch-yaw are ZYX (yaw about z, then pitch about y, then roll about
x); a quaternion turns a body's vectors into the world's.
"""

from __future__ import annotations

from collections.abc import Iterable
from math import atan2, cos, sin

import numpy as np


def axis_quat(axis: Iterable[float], angle_rad: float) -> np.ndarray:
    """Quaternion (w, x, y, z) of `angle_rad` [rad] about the unit vector `axis`."""
    x, y, z = axis
    s = sin(angle_rad / 2)
    return np.array([cos(angle_rad / 2), s * x, s * y, s * z])


def yaw_quat(yaw_rad: float) -> np.ndarray:
    """Quaternion of a turn `yaw_rad` [rad] about the vertical z."""
    return axis_quat((0.0, 0.0, 1.0), yaw_rad)


def pitch_quat(pitch_rad: float) -> np.ndarray:
    """Quaternion of a pitch `pitch_rad` [rad] about y (+: a torso leaning forward)."""
    return axis_quat((0.0, 1.0, 0.0), pitch_rad)


def quat_multiply(a: Iterable[float], b: Iterable[float]) -> np.ndarray:
    """The product a b of two quaternions (w, x, y, z): first b, then a."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw])


def quat_rotate(q: Iterable[float], v: Iterable[float]) -> np.ndarray:
    """`v` (3,) turned by the quaternion `q` (w, x, y, z)."""
    w, x, y, z = q
    u = np.array((x, y, z), dtype=float)
    v = np.asarray(v, dtype=float)
    return v + 2 * np.cross(u, np.cross(u, v) + w * v)


def quat_matrix(q: np.ndarray | Iterable[float]) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of unit quaternions `q` (..., 4), (w, x, y, z)."""
    w, x, y, z = np.moveaxis(np.asarray(q, dtype=float), -1, 0)
    return np.stack((1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
                     2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
                     2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)),
                    axis=-1).reshape(*np.shape(w), 3, 3)


def axis_rotation(axis: Iterable[float], angle_rad: float) -> np.ndarray:
    """Rotation matrix (3, 3) of `angle_rad` [rad] about the unit vector `axis` (Rodrigues)."""
    k = np.asarray(tuple(axis), dtype=float)
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + np.sin(angle_rad) * K + (1.0 - np.cos(angle_rad)) * (K @ K)


def pitch_rotation_xz(pitch_rad: float) -> np.ndarray:
    """The (x, z) block (2, 2) of a pitch `pitch_rad` [rad] about y, acting on (x, z)
    vectors: [[cos, sin], [-sin, cos]] (a pitch tips +z toward +x)."""
    c, s = cos(pitch_rad), sin(pitch_rad)
    return np.array(((c, s), (-s, c)))


def pitch_in_frame(R_frame: np.ndarray, rotation: np.ndarray) -> float:
    """Pitch [rad], in a frame of orientation `R_frame` (3, 3), of a body whose +z axis is
    `rotation[:, 2]` (world-from-body rotation, (3, 3)): the angle of that axis from the
    frame's z, positive toward its +x."""
    z = R_frame.T @ rotation[:, 2]
    return atan2(float(z[0]), float(z[2]))


def quat_to_rpy(q: np.ndarray) -> np.ndarray:
    """Roll, pitch, yaw [rad] of quaternions (w, x, y, z): (..., 4) -> (..., 3)."""
    w, x, y, z = np.moveaxis(np.asarray(q, dtype=float), -1, 0)
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.stack((roll, pitch, yaw), axis=-1)


def rpy_to_quat(roll: np.ndarray, pitch: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """Quaternions (w, x, y, z), (..., 4), of roll-pitch-yaw angles [rad]."""
    cr, sr = np.cos(np.divide(roll, 2)), np.sin(np.divide(roll, 2))
    cp, sp = np.cos(np.divide(pitch, 2)), np.sin(np.divide(pitch, 2))
    cy, sy = np.cos(np.divide(yaw, 2)), np.sin(np.divide(yaw, 2))
    return np.stack((cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
                     cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy), axis=-1)


def xyzw(q_wxyz: np.ndarray) -> np.ndarray:
    """Quaternions (..., 4) from (w, x, y, z) to the (x, y, z, w) of PyBullet, Rerun
    and Pinocchio."""
    return np.asarray(q_wxyz, dtype=float)[..., [1, 2, 3, 0]]


def wxyz(q_xyzw: Iterable[float]) -> np.ndarray:
    """A quaternion from (x, y, z, w) back to (w, x, y, z)."""
    x, y, z, w = q_xyzw
    return np.array([w, x, y, z])
