"""URDF export of the robot, from the same kinematic tree as the MJCF.

URDF consumers differ from MuJoCo in two ways that shape the file. A link without mass
is not allowed everywhere (PyBullet gives it 1 kg), so the ankle link, a massless frame
in the tree, carries the force-torque sensor's mass, taken out of the calf so that calf
and ankle together are exactly the tree's calf. And each visual and collision element
has a name of its own.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np

from wheelleg.robot.params import DEFAULT, Inertial, RobotParams
from wheelleg.robot.rotations import quat_to_rpy
from wheelleg.robot.tree import Body, RobotTree, Shape, Vec3, build_tree

SENSOR_LINK_NOTE = ("each ankle link carries the six-axis force-torque sensor "
                    "(`MassModel.ft_sensor_kg`), taken out of its calf link, whose mass, "
                    "CoM and inertia are what remains: the two together are exactly the "
                    "calf of the MJCF.")


def _n(x: float) -> str:
    """A number to 12 significant digits: exact to well under what any consumer
    resolves, and short where the value is (0.7, not 0.7000000000000001)."""
    return f"{float(x):.12g}"


def _v(x) -> str:
    return " ".join(_n(a) for a in x)


def _geometry(parent: ET.Element, shape: Shape, capsules: bool) -> None:
    geo = ET.SubElement(parent, "geometry")
    if shape.kind == "box":
        ET.SubElement(geo, "box", size=_v(2 * np.asarray(shape.size)))
    elif shape.kind == "sphere":
        ET.SubElement(geo, "sphere", radius=_n(shape.size[0]))
    elif shape.kind == "capsule" and capsules:
        # PyBullet's extension: `length` is the cylinder between the two caps.
        ET.SubElement(geo, "capsule", radius=_n(shape.size[0]), length=_n(2 * shape.size[1]))
    else:
        # URDF has no capsule: a cylinder of the capsule's full length stands in.
        length = 2 * shape.size[1] + (2 * shape.size[0] if shape.kind == "capsule" else 0.0)
        ET.SubElement(geo, "cylinder", radius=_n(shape.size[0]), length=_n(length))


def _about(inertial: Inertial, point: np.ndarray) -> np.ndarray:
    """Inertia matrix [kg m^2] of `inertial` about `point` [m] (parallel axes)."""
    r = np.asarray(inertial.com_m) - point
    return np.diag(inertial.inertia_kgm2) + inertial.mass_kg * (r @ r * np.eye(3) - np.outer(r, r))


def split_off(whole: Inertial, part: Inertial, part_origin: Vec3) -> Inertial:
    """What is left of `whole` when `part` (its frame at `part_origin` [m] in the
    frame of `whole`, axes aligned) is taken out: the two together are `whole`."""
    shifted = Inertial(part.mass_kg, tuple(np.add(part.com_m, part_origin)), part.inertia_kgm2)
    mass = whole.mass_kg - part.mass_kg
    com = (whole.mass_kg * np.asarray(whole.com_m)
           - part.mass_kg * np.asarray(shifted.com_m)) / mass
    rest = _about(whole, com) - _about(shifted, com)
    # A part on a principal axis of `whole` leaves the axes principal.
    assert np.allclose(rest, np.diag(np.diag(rest)), atol=1e-12), "part off the principal axes"
    return Inertial(mass, tuple(com.tolist()), tuple(np.diag(rest).tolist()))


def _inertials(tree: RobotTree) -> dict[str, Inertial]:
    """Each link's inertial in the URDF: the tree's, but for the sensor split."""
    out = {b.name: b.inertial for b in tree.bodies}
    sensor = tree.params.links()["ft_sensor"]
    for side in tree.params.sides:
        ankle = tree.body(f"{side}_ankle")
        assert ankle.inertial.mass_kg == 0 and ankle.parent is not None
        out[ankle.parent] = split_off(out[ankle.parent], sensor, ankle.pos)
        out[ankle.name] = sensor
    return out


def _link(robot: ET.Element, b: Body, inertial: Inertial, capsules: bool) -> None:
    link = ET.SubElement(robot, "link", name=b.name)
    el = ET.SubElement(link, "inertial")
    ET.SubElement(el, "origin", xyz=_v(inertial.com_m), rpy="0 0 0")
    ET.SubElement(el, "mass", value=_n(inertial.mass_kg))
    ixx, iyy, izz = inertial.inertia_kgm2
    ET.SubElement(el, "inertia", ixx=_n(ixx), iyy=_n(iyy), izz=_n(izz),
                  ixy="0", ixz="0", iyz="0")
    for shape in b.shapes:
        for tag in ("visual", "collision"):
            el = ET.SubElement(link, tag, name=f"{shape.name}_{tag}")
            ET.SubElement(el, "origin", xyz=_v(shape.pos), rpy=_v(quat_to_rpy(shape.quat)))
            _geometry(el, shape, capsules)


def urdf_string(params: RobotParams = DEFAULT, tree: RobotTree | None = None,
                capsules: bool = False) -> str:
    """The robot as URDF: the torso is the root link (a floating base is added by the
    loader, e.g. Pinocchio's JointModelFreeFlyer); welded bodies are fixed joints.
    `tree`: the kinematic tree of `params` (built when None), e.g. with a shifted CoM;
    `capsules`: write capsules as PyBullet's `<capsule>` element, which standard URDF
    lacks (without it a capsule is the cylinder of its full length)."""
    tree = tree or build_tree(params)
    inertials = _inertials(tree)
    robot = ET.Element("robot", name="bhr_w")
    for b in tree.bodies:
        assert inertials[b.name].mass_kg > 0, f"massless URDF link {b.name}"
        _link(robot, b, inertials[b.name], capsules)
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
            limit = {"effort": _n(j.torque_max_nm), "velocity": _n(j.speed_max_radps)}
            if kind == "revolute":
                limit.update(lower=_n(j.range_rad[0]), upper=_n(j.range_rad[1]))
            if j.actuated:
                ET.SubElement(joint, "limit", **limit)
            ET.SubElement(joint, "dynamics", damping=_n(j.damping_nms))
    ET.indent(robot)
    return '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding="unicode") + "\n"
