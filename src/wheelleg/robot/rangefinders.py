"""The robot's range sensors: the parts, with their datasheet figures, and where they sit.

A range sensor here is a scanning laser rangefinder whose scan plane is its mount body's
sagittal (x-z) plane: a fan of beams, each measuring the distance to the first surface
along it. The part (`RangefinderPart`) says how many beams, how far and how well; the
mount (`RangefinderMount`) says on which body, where, and where the fan's centre points.
The simulation casts the beams (`sim/rangefinders.py`); the controllers get the
readings in `wheelleg.control.types.Observation.range_scans` and know the mounts, as a
real robot knows its sensors' extrinsic calibration (`control/ceiling.py`).

The one part: a Hokuyo URG-04LX-UG01 (datasheet and SCIP 2.0 protocol figures: 240 deg
scan in 682 steps of 360/1024 deg, 100 ms a scan, 20-5600 mm readable, accuracy +-30 mm
from 60 to 1000 mm and +-3 % of the reading from 1 to 4.095 m on white paper, 50 x 50 x
70 mm, 160 g; a scan's data is sent once its last step is measured). Mounted on the
head, its scan plane is the robot's sagittal plane: balancing, it looks ahead and down
at the floor and up; crawling (torso horizontal, head first) it looks ahead and up at a
ceiling from below.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from math import cos, radians, sin

import numpy as np

from wheelleg.robot.params import DEFAULT, RobotParams
from wheelleg.robot.shapes import distance_m
from wheelleg.robot.tree import RobotTree, Shape


@dataclass(frozen=True)
class RangefinderPart:
    """A scanning rangefinder's datasheet figures."""

    name: str
    """Catalogue name (a scenario's `part`)."""
    beams: int
    """Readings a scan [-]."""
    step_deg: float
    """Angle between neighbouring beams [deg]."""
    min_range_m: float
    """Shortest distance it reads; nearer surfaces give no reading [m]."""
    max_range_m: float
    """Longest distance it reads to the datasheet's accuracy; farther surfaces, or none,
    give no reading [m]."""
    near_sigma_m: float
    """Standard deviation of a reading up to `near_limit_m` [m]."""
    near_limit_m: float
    """Where the noise changes from an absolute to a relative one [m]."""
    far_sigma: float
    """Standard deviation of a reading beyond `near_limit_m`, a fraction of it [-]."""
    resolution_m: float
    """Readings come in whole multiples of this [m]."""
    scan_period_s: float
    """Time between scans [s]."""
    delivery_s: float
    """Time from a scan's instant to its reading reaching the controller [s]: a scan is
    sent once its last beam is measured, then crosses the bus."""
    size_m: tuple[float, float, float]
    """Housing, full extents across the scan plane (two) and along the rotor axis, the
    normal of the scan plane [m]; the optical centre is taken at its centre. The
    simulation gives the robot this box as a collision shape (it must clear a ceiling
    too); its 160 g are left out of the link masses."""

    @property
    def fov_deg(self) -> float:
        """Angle from the first beam to the last [deg]."""
        return (self.beams - 1) * self.step_deg

    def sigma_m(self, range_m: np.ndarray) -> np.ndarray:
        """Standard deviation of readings at `range_m` [m]."""
        return np.where(range_m <= self.near_limit_m, self.near_sigma_m,
                        self.far_sigma * range_m)


URG_04LX = RangefinderPart(
    name="urg_04lx", beams=682, step_deg=360.0 / 1024, min_range_m=0.06, max_range_m=4.095,
    # The datasheet's tolerances (+-30 mm, +-3 %) taken as two standard deviations.
    near_sigma_m=0.015, near_limit_m=1.0, far_sigma=0.015, resolution_m=0.001,
    # The scan's instant is its front step's (384 of the 1024 a 100 ms turn); the data
    # leaves after the last step of the range (725), 33.3 ms later, and its 1.4 kB
    # (682 readings, two characters each) cross USB full speed in about 2 ms (assumed).
    scan_period_s=0.1, delivery_s=0.035, size_m=(0.05, 0.05, 0.07))
"""Hokuyo URG-04LX-UG01 (module docstring). Its readable range is 20-5600 mm; the
datasheet's accuracy holds from 60 mm to 4.095 m, which is what is kept here."""

PARTS: dict[str, RangefinderPart] = {URG_04LX.name: URG_04LX}
"""The parts a scenario may name."""


HEAD_BORESIGHT_DEG = 40.0
"""Default direction of the fan's centre from the torso's z axis toward its x axis [deg]
(assumed): balancing (torso upright) the fan then reaches from 70 deg below the
horizon ahead over the top to 10 deg above it behind; crawling (torso horizontal, z
ahead) from 80 deg above the horizon ahead down to 40 deg below it behind, so both
postures see the floor ahead and what hangs over it."""


def head_mount_m(boresight_deg: float, params: RobotParams = DEFAULT) -> tuple[float, float,
                                                                                 float]:
    """Where on the torso a head rangefinder looking along `boresight_deg` [deg] sits
    [m], torso frame: its optical centre half a housing (and 10 mm of bracket) beyond the
    head sphere's surface along the boresight."""
    g = params.geometry
    r = g.head_radius + URG_04LX.size_m[0] / 2 + 0.01
    b = radians(boresight_deg)
    return (round(r * sin(b), 4), 0.0, round(g.upper_body - g.head_radius + r * cos(b), 4))


@dataclass(frozen=True)
class RangefinderMount:
    """One rangefinder on the robot."""

    part: RangefinderPart
    body: str
    """Robot body it is fixed to."""
    pos_m: tuple[float, float, float]
    """Optical centre in the body frame [m]."""
    boresight_deg: float
    """Direction of the fan's centre in the body's x-z plane, from its z axis toward its
    x axis [deg]."""

    def beam_angles_rad(self) -> np.ndarray:
        """Each beam's direction, from the body's z axis toward its x axis [rad], (n,),
        in scan order."""
        p = self.part
        return np.radians(self.boresight_deg + p.step_deg * (np.arange(p.beams)
                                                            - (p.beams - 1) / 2))

    def beam_directions(self) -> np.ndarray:
        """Unit beam directions in the body frame, (n, 3), in scan order."""
        a = self.beam_angles_rad()
        return np.column_stack((np.sin(a), np.zeros_like(a), np.cos(a)))


def head_rangefinder(params: RobotParams = DEFAULT) -> RangefinderMount:
    """The default head-mounted URG-04LX."""
    return RangefinderMount(URG_04LX, "torso", head_mount_m(HEAD_BORESIGHT_DEG, params),
                            HEAD_BORESIGHT_DEG)



MOUNT_REACH_M = 0.1
"""Farthest a rangefinder's optical centre may sit from its body's surface [m]
(assumed: a bracket, not a boom)."""


def mount_problem(tree: RobotTree, body: str, pos_m: tuple[float, float, float]) -> str | None:
    """Why a rangefinder cannot sit at `pos_m` [m] on `body`, or None: its optical centre
    must be outside every shape of the body, and within `MOUNT_REACH_M` of one."""
    shapes = tree.body(body).shapes
    distances = [(distance_m(s, np.asarray(pos_m)), s.name) for s in shapes]
    d, name = min(distances)
    if d < 0.0:
        return f"inside the robot: {-d * 1e3:.0f} mm deep in the {body}'s shape {name!r}"
    if d > MOUNT_REACH_M:
        return (f"{d:.3f} m from the {body}'s nearest shape ({name!r}): a rangefinder is "
                f"mounted on the body, within {MOUNT_REACH_M:g} m of it")
    return None


def housing(index: int, mount: RangefinderMount) -> Shape:
    """The rangefinder's housing as a collision shape of its body: its rotor axis along
    the body's y (the normal of the scan plane), turned with the boresight."""
    b = radians(mount.boresight_deg)
    a, c, axis = mount.part.size_m
    return Shape(f"rangefinder{index}", "box", (a / 2, axis / 2, c / 2), mount.pos_m,
                 (cos(b / 2), 0.0, sin(b / 2), 0.0))


def with_housings(tree: RobotTree, mounts: tuple[RangefinderMount, ...]) -> RobotTree:
    """`tree` with each rangefinder's housing added to its body's shapes (massless)."""
    if not mounts:
        return tree
    extra: dict[str, list[Shape]] = {}
    for k, mount in enumerate(mounts):
        extra.setdefault(mount.body, []).append(housing(k, mount))
    bodies = [replace(b, shapes=b.shapes + tuple(extra.get(b.name, ()))) for b in tree.bodies]
    return replace(tree, bodies=bodies)
