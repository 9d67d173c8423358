"""BHR-W robot parameters: the single source of truth.

Every model of the robot (the MuJoCo MJCF, the URDF export, the Pinocchio model the
controllers use, the paper's simplified models) is built from the values in this file.

Values marked *paper* come from the paper (Section 2, Tables 1-3). Values marked
*assumed* are not given by the paper; each says why it was chosen. SI units and
radians throughout; angles in Table 1 are written in degrees and converted here.

Frames. Every link frame sits at its parent joint. With all joints at zero the robot
stands straight: x forward, y to the robot's left, z up; limbs hang along -z.
Roll joints of the right side turn about -x so that a positive roll is an abduction on
both sides and Table 1's ranges hold for both.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from math import radians

GRAVITY_MPS2 = 9.81
"""Gravitational acceleration [m/s^2]."""


@dataclass(frozen=True)
class Inertial:
    """Mass properties of one link, in the link frame."""

    mass_kg: float
    """Link mass [kg]."""
    com_m: tuple[float, float, float]
    """Centre of mass in the link frame [m]."""
    inertia_kgm2: tuple[float, float, float]
    """Principal moments about the CoM, axes aligned with the link frame [kg m^2]."""


def box_inertia(mass_kg: float,
                size_m: tuple[float, float, float]) -> tuple[float, float, float]:
    """Principal moments [kg m^2] of a solid box of full extents `size_m` [m]."""
    x, y, z = size_m
    return (mass_kg * (y * y + z * z) / 12, mass_kg * (x * x + z * z) / 12,
            mass_kg * (x * x + y * y) / 12)


def rod_inertia(mass_kg: float, length_m: float, radius_m: float) -> tuple[float, float, float]:
    """Principal moments [kg m^2] of a solid cylinder along z (a limb segment)."""
    transverse = mass_kg * (3 * radius_m**2 + length_m**2) / 12
    return (transverse, transverse, mass_kg * radius_m**2 / 2)


def disc_inertia(mass_kg: float, radius_m: float, width_m: float) -> tuple[float, float, float]:
    """Principal moments [kg m^2] of a solid disc whose axle is y (a wheel)."""
    transverse = mass_kg * (3 * radius_m**2 + width_m**2) / 12
    return (transverse, mass_kg * radius_m**2 / 2, transverse)


@dataclass(frozen=True)
class Geometry:
    """Lengths and shapes [m]."""

    height: float = 1.61
    """Standing height, wheel bottom to head top (paper, Section 2.1)."""
    wheel_radius: float = 0.127
    """Drive wheel radius R_w (paper, Table 2)."""
    wheel_width: float = 0.05
    """Drive wheel tyre width (assumed: a hub-motor wheel of a 55 kg robot)."""
    wheel_distance: float = 0.328
    """Distance between the drive wheels L_3 (paper, Table 2): hips sit at +-L_3/2."""
    thigh: float = 0.35
    """Thigh length L_1^leg (paper, Tables 2-3)."""
    calf: float = 0.35
    """Calf length L_2^leg (paper, Tables 2-3)."""
    upper_body: float = 0.78
    """Upper body length l, hip joints to head top (paper, Table 2)."""
    torso: float = 0.50
    """Torso length L_torso, hip joints to shoulder joints (paper, Table 3)."""
    torso_thickness: float = 0.16
    """Torso depth along x (assumed: thin enough that the crawling robot, torso at its
    lowest height, passes a 0.40 m clearance)."""
    torso_width: float = 0.34
    """Torso width along y (assumed: between the hips' and shoulders' spacing)."""
    shoulder_y: float = 0.22
    """Lateral offset of each shoulder joint (assumed: upper arm clears the torso side)."""
    upper_arm: float = 0.40
    """Upper arm length L_1^arm (paper, Table 3)."""
    forearm: float = 0.32
    """Forearm length L_2^arm, elbow to wrist (paper, Table 3)."""
    wrist_height: float = 0.11
    """Height of the wrist above the ground when crawling, H_aw (paper, Table 3)."""
    wrist_wheel_radius: float = 0.06
    """Passive wrist wheel radius (assumed). Its axle hangs below the wrist on the palm
    side so that the wrist sits at `wrist_height` when the wheel touches the ground."""
    head_radius: float = 0.08
    """Head sphere radius (assumed; the head top is at `upper_body` above the hips)."""
    knee_pad_radius: float = 0.03
    """Radius of the knee contact pad centred on the knee axis (assumed)."""
    limb_radius: float = 0.035
    """Collision radius of thighs and upper arms (assumed)."""
    shin_radius: float = 0.025
    """Collision radius of calves and forearms; less than the knee pad so that the pad,
    not the shin, meets the ground when kneeling (assumed)."""

    @property
    def wrist_wheel_drop(self) -> float:
        """Distance from the wrist axis to the wrist wheel axle [m]."""
        return self.wrist_height - self.wrist_wheel_radius


@dataclass(frozen=True)
class JointSpec:
    """One joint: range, drive limits and drive-train properties."""

    name: str
    range_rad: tuple[float, float]
    """Joint range [rad] (paper, Table 1); +-inf for continuous wheels."""
    torque_max_nm: float
    """Peak torque of the drive at the joint [N m]: what it gives for a short time
    (assumed, see the drive assumptions below)."""
    torque_rated_nm: float
    """Rated (continuous) torque [N m]: what it gives for ever without overheating
    (assumed, see the drive assumptions below)."""
    thermal_tau_s: float
    """Time constant of the drive's thermal model [s]: its I^2 t state follows
    (tau / tau_rated)^2 through a first-order lag of this time constant, and the drive
    folds back towards the rated torque as the state reaches 1 (sim/drives.py)."""
    speed_max_radps: float
    """No-load joint speed [rad/s]; the available torque falls to zero there (assumed)."""
    armature_kgm2: float
    """Reflected rotor inertia, rotor inertia x gear ratio^2 [kg m^2] (assumed)."""
    damping_nms: float
    """Viscous friction of the drive train [N m s/rad] (assumed)."""
    actuated: bool = True


def _deg(lo: float, hi: float) -> tuple[float, float]:
    return (radians(lo), radians(hi))


INF = float("inf")


@dataclass(frozen=True)
class ElbowTorqueCurve:
    """Joint-angle-dependent torque of the elbow's ball-screw drive (paper, Figure 4).

    The screw's lever arm on the forearm changes with the elbow angle: at the motor's
    rated output the elbow gives more than 45 N m only between 50 and 110 degrees
    (Figure 4). Modelled as a parabola in the angle through those two points (assumed
    shape). This is the rated (continuous) curve; the drive's short-term peak is
    `peak_over_rated` times it (assumed), allowed for as long as its thermal model lets
    (sim/drives.py). The crawling posture keeps the forearms level with the elbows at
    110-150 degrees, where holding the front of the robot takes more than the rated
    torque: see the crawl heights in the README for how long each can be held.
    """

    rated_best_nm: float = 50.0
    """Rated torque at the best angle [N m]."""
    best_angle_rad: float = radians(80.0)
    """Angle of the best lever arm [rad]."""
    rated_at_edges_nm: float = 45.0
    """Rated torque at `best_angle_rad +- half_width_rad` [N m] (Figure 4)."""
    half_width_rad: float = radians(30.0)
    """[rad]"""
    rated_floor_nm: float = 10.0
    """Least rated torque anywhere in the range [N m]."""
    peak_over_rated: float = 3.0
    """Short-term peak over rated torque [-]."""

    def rated(self, q_rad: float) -> float:
        """Rated elbow torque [N m] at elbow angle `q_rad` [rad] (Figure 4)."""
        u = (q_rad - self.best_angle_rad) / self.half_width_rad
        drop = self.rated_best_nm - self.rated_at_edges_nm
        return max(self.rated_best_nm - drop * u * u, self.rated_floor_nm)

    def limit(self, q_rad: float) -> float:
        """Peak elbow torque [N m] at elbow angle `q_rad` [rad]: the drive's limit."""
        return self.peak_over_rated * self.rated(q_rad)

    @property
    def peak_nm(self) -> float:
        """Highest torque anywhere [N m]."""
        return self.peak_over_rated * self.rated_best_nm


# Drive assumptions. Hip and knee drives are frameless torque motors with planetary
# reducers in the hip (paper, Section 2.1); 200 N m peak at the hip pitch and 250 N m at
# the knee (through the linkage) hold a 55 kg robot in a deep squat with margin. Hub
# motors are direct drive: 40 N m gives 0.6 g of acceleration authority for balancing.
# Speeds: 12 rad/s for the leg reducers, 40 rad/s (5 m/s) for the hub motors.
# Rated torques: a frameless motor's peak is some 3 times what it carries continuously
# (its winding's copper loss grows with the square of the current), so each drive's
# rated torque is about a third of its peak. Thermal time constants: a minute for the
# leg motors, potted in the pelvis's aluminium, and the hub motors, whose rims are their
# heat sinks (3 times rated is then allowed for 7 s from cold: -tau ln(1 - 1/9));
# two minutes for the arm drives, small motors geared down behind ball screws and
# reducers, whose gearboxes' mass warms with them (3 times rated for 14 s).
_LEG = dict(speed_max_radps=12.0, armature_kgm2=0.05, damping_nms=0.5, thermal_tau_s=60.0)
_ARM = dict(speed_max_radps=8.0, armature_kgm2=0.02, damping_nms=0.3, thermal_tau_s=120.0)
_WHEEL = dict(speed_max_radps=40.0, armature_kgm2=0.0, damping_nms=0.02, thermal_tau_s=60.0)


def _leg_joints(side: str) -> list[JointSpec]:
    return [
        # Rated: a third of the peak; crawling turns take some 10 N m (45 N m at most).
        JointSpec(f"{side}_hip_roll", _deg(-20, 60), 150.0, 50.0, **_LEG),
        # Rated: 70 N m carries the torso crawling at any height (some 50 N m).
        JointSpec(f"{side}_hip_pitch", _deg(-90, 30), 200.0, 70.0, **_LEG),
        # Rated: 90 N m holds the 0.48 m balanced squat (64 N m) for ever.
        JointSpec(f"{side}_knee", _deg(0, 135), 250.0, 90.0, **_LEG),
        # Rated: 15 N m, both wheels together push the robot at 0.4 g for ever.
        JointSpec(f"{side}_wheel", (-INF, INF), 40.0, 15.0, **_WHEEL),
    ]


def _arm_joints(side: str) -> list[JointSpec]:
    curve = ElbowTorqueCurve()
    return [
        # Rated: a third of the peak, the arm's share of the crawling robot (some 17 N m).
        JointSpec(f"{side}_shoulder_pitch", _deg(-90, 90), 80.0, 27.0, **_ARM),
        JointSpec(f"{side}_shoulder_roll", _deg(0, 80), 60.0, 20.0, **_ARM),
        # The elbow's limits follow Figure 4's curve (`ElbowTorqueCurve`); these are its
        # best values.
        JointSpec(f"{side}_elbow", _deg(30, 150), curve.peak_nm, curve.rated_best_nm, **_ARM),
    ]


def _wrist_wheel(side: str) -> JointSpec:
    return JointSpec(
        f"{side}_wrist_wheel", (-INF, INF), 0.0, 0.0, thermal_tau_s=INF, speed_max_radps=INF,
        armature_kgm2=0.0, damping_nms=0.002, actuated=False,
    )


@dataclass(frozen=True)
class MassModel:
    """Link masses [kg]. Body (all but the drive wheels) 51.5 kg, each wheel 1.75 kg
    (paper, Table 2), 55 kg in all (paper, Section 2.1); the split of the body mass is
    assumed, and the torso takes what the other links leave of the 51.5 kg.

    The hip, knee-linkage and wheel-side motors sit in the pelvis (paper, Section 2.1:
    "leg motors intensively placed in the hip"), so the torso CoM is low, 0.095 m above
    the hip joints: with it the body CoM stands 0.735 m above the wheel axis with
    straight legs (0.72 m with the knees slightly bent, Figure 20's end) and 0.48 m in
    a squat with the knees near 100 degrees (Figure 20's start).
    """

    body_kg: float = 51.5
    """Body mass M_b (paper, Table 2)."""
    wheel_kg: float = 1.75
    """Drive wheel mass M_w (paper, Table 2)."""
    wheel_axle_inertia_kgm2: float = 0.0142
    """Drive wheel inertia about its axle I_w (paper, Table 2)."""
    torso_com_z_m: float = 0.095
    """Torso CoM height above the hip joints [m]."""
    hip_kg: float = 0.5
    """Hip roll-to-pitch bracket."""
    thigh_kg: float = 3.0
    """Thigh with the knee linkage rods."""
    calf_kg: float = 2.0
    """Calf, with the ankle's force-torque sensor (`ft_sensor_kg`)."""
    shoulder_kg: float = 0.4
    """Shoulder pitch-to-roll bracket."""
    upper_arm_kg: float = 2.0
    """Upper arm, carrying the elbow's ball-screw motor."""
    forearm_kg: float = 1.2
    """Forearm with the wrist."""
    wrist_wheel_kg: float = 0.3
    """Passive wrist wheel."""
    ft_sensor_kg: float = 0.3
    """The six-axis force-torque sensor between calf and wheel (Section 2.2 of the
    paper), counted in `calf_kg`: a model whose ankle link needs a mass of its own (the
    URDF) takes it out of the calf. A 60 mm, 30 mm thick sensor (assumed)."""

    @property
    def torso_kg(self) -> float:
        limbs = self.hip_kg + self.thigh_kg + self.calf_kg
        limbs += self.shoulder_kg + self.upper_arm_kg + self.forearm_kg + self.wrist_wheel_kg
        return self.body_kg - 2 * limbs


@dataclass(frozen=True)
class Contact:
    """Contact properties (assumed)."""

    wheel_friction: tuple[float, float, float] = (1.0, 0.01, 0.0002)
    """Rubber tyre on concrete: sliding, torsional [m], rolling [m]."""
    pad_friction: tuple[float, float, float] = (0.8, 0.005, 0.0001)
    """Knee pads."""
    body_friction: tuple[float, float, float] = (0.5, 0.005, 0.0001)
    """Every other robot geom."""


@dataclass(frozen=True)
class Posture:
    """Named joint angles [rad] held by the controllers (assumed unless stated)."""

    arm_stand: tuple[float, float, float] = (0.0, radians(6.0), radians(30.0))
    """Shoulder pitch, shoulder roll, elbow while balancing: arms hang, the elbow at
    its Table 1 minimum, the roll just enough to clear the torso."""


@dataclass(frozen=True)
class RobotParams:
    """The whole BHR-W description."""

    geometry: Geometry = field(default_factory=Geometry)
    masses: MassModel = field(default_factory=MassModel)
    contact: Contact = field(default_factory=Contact)
    elbow_curve: ElbowTorqueCurve = field(default_factory=ElbowTorqueCurve)
    posture: Posture = field(default_factory=Posture)
    sides: tuple[str, str] = ("left", "right")

    @property
    def joints(self) -> list[JointSpec]:
        """Every joint in model order: both legs, then both arms, each arm's passive
        wrist wheel right after its elbow."""
        out: list[JointSpec] = []
        for side in self.sides:
            out += _leg_joints(side)
        for side in self.sides:
            out += [*_arm_joints(side), _wrist_wheel(side)]
        return out

    @property
    def actuated_joints(self) -> list[JointSpec]:
        return [j for j in self.joints if j.actuated]

    def links(self) -> dict[str, Inertial]:
        """Mass properties of each link kind (one per side for the limbs)."""
        g, m = self.geometry, self.masses
        wheel = disc_inertia(m.wheel_kg, g.wheel_radius, g.wheel_width)
        return {
            "torso": Inertial(m.torso_kg, (0.0, 0.0, m.torso_com_z_m),
                              box_inertia(m.torso_kg, (g.torso_thickness, g.torso_width, 0.56))),
            "hip": Inertial(m.hip_kg, (0.0, 0.0, 0.0), (5e-4, 5e-4, 5e-4)),
            "thigh": Inertial(m.thigh_kg, (0.0, 0.0, -0.15),
                              rod_inertia(m.thigh_kg, g.thigh, 0.04)),
            "calf": Inertial(m.calf_kg, (0.0, 0.0, -0.15), rod_inertia(m.calf_kg, g.calf, 0.03)),
            "wheel": Inertial(m.wheel_kg, (0.0, 0.0, 0.0),
                              (wheel[0], m.wheel_axle_inertia_kgm2, wheel[2])),
            "shoulder": Inertial(m.shoulder_kg, (0.0, 0.0, 0.0), (4e-4, 4e-4, 4e-4)),
            "upper_arm": Inertial(m.upper_arm_kg, (0.0, 0.0, -0.16),
                                  rod_inertia(m.upper_arm_kg, g.upper_arm, 0.04)),
            "forearm": Inertial(m.forearm_kg, (0.0, 0.0, -0.13),
                                rod_inertia(m.forearm_kg, g.forearm, 0.03)),
            "wrist_wheel": Inertial(m.wrist_wheel_kg, (0.0, 0.0, 0.0),
                                    disc_inertia(m.wrist_wheel_kg, g.wrist_wheel_radius, 0.03)),
            # Part of the calf's inertial, in the ankle frame: see `ft_sensor_kg`.
            "ft_sensor": Inertial(m.ft_sensor_kg, (0.0, 0.0, 0.0),
                                  rod_inertia(m.ft_sensor_kg, 0.03, 0.03)),
        }

    @property
    def total_mass_kg(self) -> float:
        """Whole robot mass [kg]."""
        return self.masses.body_kg + 2 * self.masses.wheel_kg


DEFAULT = RobotParams()
"""The nominal robot."""

DRIVE_FOLDBACK_START = 0.9
"""A drive's thermal state (1: the winding at its rated temperature rise) at which it
starts folding its torque limit back from peak towards rated (assumed: the usual I^2 t
protection, linear to the rated torque at 1, so that it never overheats)."""

SIDE_SIGN = {"left": 1.0, "right": -1.0}
"""+1 on the left (y > 0), -1 on the right."""
