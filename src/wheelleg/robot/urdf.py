"""URDF export of the robot, from the same kinematic tree as the MJCF."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np

from wheelleg.robot.params import DEFAULT, RobotParams
from wheelleg.robot.tree import Body, Shape, build_tree


def _v(x) -> str:
    return " ".join(f"{float(a):.9g}" for a in x)


def _rpy(quat_wxyz) -> tuple[float, float, float]:
    w, x, y, z = quat_wxyz
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return (roll, pitch, yaw)


def _geometry(parent: ET.Element, shape: Shape) -> None:
    geo = ET.SubElement(parent, "geometry")
    if shape.kind == "box":
        ET.SubElement(geo, "box", size=_v(2 * np.asarray(shape.size)))
    elif shape.kind == "sphere":
        ET.SubElement(geo, "sphere", radius=f"{shape.size[0]:.9g}")
    else:
        # URDF has no capsule: a cylinder of the capsule's full length stands in.
        length = 2 * shape.size[1] + (2 * shape.size[0] if shape.kind == "capsule" else 0.0)
        ET.SubElement(geo, "cylinder", radius=f"{shape.size[0]:.9g}", length=f"{length:.9g}")


def _link(robot: ET.Element, b: Body) -> None:
    link = ET.SubElement(robot, "link", name=b.name)
    if b.inertial.mass_kg > 0:
        inertial = ET.SubElement(link, "inertial")
        ET.SubElement(inertial, "origin", xyz=_v(b.inertial.com_m), rpy="0 0 0")
        ET.SubElement(inertial, "mass", value=f"{b.inertial.mass_kg:.9g}")
        ixx, iyy, izz = b.inertial.inertia_kgm2
        ET.SubElement(inertial, "inertia", ixx=f"{ixx:.9g}", iyy=f"{iyy:.9g}", izz=f"{izz:.9g}",
                      ixy="0", ixz="0", iyz="0")
    for shape in b.shapes:
        for tag in ("visual", "collision"):
            el = ET.SubElement(link, tag, name=shape.name)
            ET.SubElement(el, "origin", xyz=_v(shape.pos), rpy=_v(_rpy(shape.quat)))
            _geometry(el, shape)


def urdf_string(params: RobotParams = DEFAULT) -> str:
    """The robot as URDF: the torso is the root link (a floating base is added by the
    loader, e.g. Pinocchio's JointModelFreeFlyer); welded bodies are fixed joints."""
    tree = build_tree(params)
    robot = ET.Element("robot", name="bhr_w")
    for b in tree.bodies:
        _link(robot, b)
        if b.parent is None:
            continue
        kind = "fixed" if b.joint is None else (
            "continuous" if not np.isfinite(b.joint.range_rad[0]) else "revolute")
        name = b.joint.name if b.joint is not None else f"{b.name}_fixed"
        joint = ET.SubElement(robot, "joint", name=name, type=kind)
        ET.SubElement(joint, "parent", link=b.parent)
        ET.SubElement(joint, "child", link=b.name)
        ET.SubElement(joint, "origin", xyz=_v(b.pos), rpy="0 0 0")
        if b.joint is not None:
            j = b.joint
            ET.SubElement(joint, "axis", xyz=_v(b.axis))
            limit = {"effort": f"{j.torque_max_nm:.9g}", "velocity": f"{j.speed_max_radps:.9g}"}
            if kind == "revolute":
                limit.update(lower=f"{j.range_rad[0]:.9g}", upper=f"{j.range_rad[1]:.9g}")
            if j.actuated:
                ET.SubElement(joint, "limit", **limit)
            ET.SubElement(joint, "dynamics", damping=f"{j.damping_nms:.9g}")
    ET.indent(robot)
    return '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding="unicode") + "\n"
