"""The scenario schema: pydantic models of a scenario YAML file.

Units are SI except angles given by a human in the YAML, which are degrees and say so
in their name (`_deg`); consumers convert them to radians. Every model forbids
unknown keys, infinities and NaNs, so a typo fails loudly instead of being ignored.
The documentation of every key is docs/scenarios.md.
"""

from __future__ import annotations

import difflib
import numbers
from types import NoneType, UnionType
from typing import Annotated, Any, Literal, Union, get_args, get_origin

import numpy as np
from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    NonNegativeFloat,
    PositiveFloat,
    create_model,
    field_validator,
    model_validator,
)

from wheelleg.control.modes import ANY_POSE, MODES
from wheelleg.control.types import Request as ControlRequest
from wheelleg.robot.joints import ACTUATED
from wheelleg.robot.rangefinders import (
    HEAD_BORESIGHT_DEG,
    PARTS,
    RangefinderMount,
    head_mount_m,
    mount_problem,
)
from wheelleg.robot.tree import build_tree
from wheelleg.scenarios.controllers import CONFIGS, configs, keys_model
from wheelleg.scenarios.geometry import centreline

_TREE = build_tree()
ROBOT_BODIES: tuple[str, ...] = tuple(b.name for b in _TREE.bodies if b.inertial.mass_kg > 0)
"""Bodies a push may act on: the robot's links with mass (massless frames excluded)."""
SHAPED_BODIES: tuple[str, ...] = tuple(b.name for b in _TREE.bodies if b.shapes)
"""Bodies a sensor may be fixed to: the robot's links with a surface."""

Mode = Literal[tuple(m.value for m, spec in MODES.items() if spec.start_poses)]
"""Controller the robot starts in (the table of modes' rows with start poses): zero
torques, joint position hold, two-wheel balance, four-limb crawl, kneeling."""

Pose = Literal[ANY_POSE]
"""Posture the robot is placed in at t = 0."""

Request = Literal[tuple(r.value for r in ControlRequest)]
"""Mode transition an operator can request from the supervisor."""

_POSES_OF_MODE: dict[str, tuple[str, ...]] = {m.value: spec.start_poses
                                              for m, spec in MODES.items() if spec.start_poses}
"""Poses each mode can start from (the table of modes)."""


class KeyPathError(ValueError):
    """A validation problem at `loc`, a key path relative to the model being validated.

    Pydantic locates a validator's error at the model; this carries the exact key so
    the loader's one-line message can name it.
    """

    def __init__(self, loc: tuple[str | int, ...], problem: str) -> None:
        super().__init__(problem)
        self.loc = loc
        self.problem = problem


def robot_body(body: str, bodies: tuple[str, ...]) -> str:
    """`body` if it is one of the robot's `bodies`, else the key's one-line problem."""
    if body not in bodies:
        raise KeyPathError((), f"must be a robot body ({', '.join(bodies)}), got {body!r}")
    return body


def show_value(value: Any, limit: int = 60) -> str:
    """A short, one-line rendering of a YAML value for error messages (YAML spelling)."""
    if value is None:
        text = "null"
    elif isinstance(value, bool):
        text = "true" if value else "false"
    else:
        text = repr(value)
    return text if len(text) <= limit else text[: limit - 1] + "…"


def _fixed_length(n: int) -> BeforeValidator:
    # Without this, a 2-element list for a 3-vector is reported as "[2]: missing".
    def check(value: Any) -> Any:
        if isinstance(value, list | tuple) and len(value) != n:
            raise KeyPathError((), f"must be a list of {n} numbers, got {show_value(value)}")
        return value

    return BeforeValidator(check)


Vec2 = Annotated[tuple[float, float], _fixed_length(2)]
Vec3 = Annotated[tuple[float, float, float], _fixed_length(3)]
WORLD_SIZE_M = 1000.0
"""Bound on every length and position in a world [m]: a kilometre is far beyond any
experiment here, and much larger shapes break MuJoCo's inertia checks."""
Length = Annotated[float, Field(gt=0, le=WORLD_SIZE_M)]
Coordinate = Annotated[float, Field(ge=-WORLD_SIZE_M, le=WORLD_SIZE_M)]
LengthVec3 = Annotated[tuple[Length, Length, Length], _fixed_length(3)]
CoordinateVec2 = Annotated[tuple[Coordinate, Coordinate], _fixed_length(2)]
CoordinateVec3 = Annotated[tuple[Coordinate, Coordinate, Coordinate], _fixed_length(3)]


def _numbers_only(annotation: Any) -> bool:
    """The field takes numbers and nothing else: float or int, optional, or a tuple or
    list of them (pydantic would take a YAML true as 1)."""
    origin, args = get_origin(annotation), get_args(annotation)
    if origin is Annotated:
        return _numbers_only(args[0])
    if origin in (Union, UnionType, tuple, list):
        members = [a for a in args if a is not NoneType]
        return bool(members) and all(_numbers_only(a) for a in members)
    return annotation in (float, int)


def _has_bool(value: Any) -> bool:
    return isinstance(value, bool) or (isinstance(value, list) and any(map(_has_bool, value)))


class StrictModel(BaseModel):
    """Base of every scenario model: unknown keys, non-finite numbers, booleans for
    numbers and numbers for booleans are errors."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    @model_validator(mode="before")
    @classmethod
    def _reject_unknown_keys_and_mixed_types(cls, data: Any) -> Any:
        # Unknown keys are found here rather than by extra="forbid" alone, to suggest the
        # key meant.
        if isinstance(data, dict):
            for key, value in data.items():
                field = cls.model_fields.get(key)
                if field is None:
                    close = difflib.get_close_matches(str(key), list(cls.model_fields), n=1)
                    hint = f" (did you mean {close[0]!r}?)" if close else ""
                    raise KeyPathError((str(key),), f"unknown key{hint}")
                if _numbers_only(field.annotation) and _has_bool(value):
                    raise KeyPathError((key,), f"must be a number, got {show_value(value)}")
                if field.annotation in (bool, bool | None) and value is not None \
                        and not isinstance(value, bool):
                    raise KeyPathError((key,), f"input should be true or false, got "
                                               f"{show_value(value)}")
        return data


# --- world -------------------------------------------------------------------------


class Ground(StrictModel):
    """The ground plane."""

    friction: NonNegativeFloat = Field(
        1.0, description="Sliding friction coefficient [dimensionless]."
    )


class PlanarPose(StrictModel):
    """A position and heading on the ground plane."""

    x_m: Coordinate = Field(0.0, description="World x [m].")
    y_m: Coordinate = Field(0.0, description="World y [m].")
    yaw_deg: float = Field(0.0, description="Heading from +x, positive counter-clockwise [deg].")


class TunnelSegment(StrictModel):
    """One piece of a tunnel's centreline: EITHER `straight_m` OR `arc_radius_m` and
    `angle_deg`."""

    straight_m: Length | None = Field(None, description="Straight length [m].")
    arc_radius_m: Length | None = Field(None, description="Centreline radius [m].")
    angle_deg: float | None = Field(
        None, description="Angle turned, positive turns left, 0 < |angle| <= 360 [deg]."
    )

    @model_validator(mode="after")
    def _one_kind(self) -> TunnelSegment:
        arc = self.arc_radius_m is not None or self.angle_deg is not None
        if self.straight_m is not None and arc:
            key = "arc_radius_m" if self.arc_radius_m is not None else "angle_deg"
            raise KeyPathError((key,), "a segment is either straight_m or an arc, not both")
        if self.straight_m is None and not arc:
            raise KeyPathError((), "give straight_m, or arc_radius_m and angle_deg")
        if arc:
            if self.arc_radius_m is None:
                raise KeyPathError(("arc_radius_m",), "missing required key (an arc needs both)")
            if self.angle_deg is None:
                raise KeyPathError(("angle_deg",), "missing required key (an arc needs both)")
            if self.angle_deg == 0 or abs(self.angle_deg) > 360:
                raise KeyPathError(
                    ("angle_deg",),
                    f"must be non-zero and at most 360 in size, got {show_value(self.angle_deg)}",
                )
        return self

    @property
    def kind(self) -> Literal["straight", "arc"]:
        """Which of the two forms this segment is."""
        return "straight" if self.straight_m is not None else "arc"


class Tunnel(StrictModel):
    """A low passage: floor-standing walls and a ceiling along a centreline made of
    straight and arc segments, starting at `start` and heading along its yaw."""

    start: PlanarPose = Field(
        default_factory=PlanarPose, description="Entrance centre and heading."
    )
    clearance_m: Length = Field(description="Floor to ceiling [m].")
    width_m: Length = Field(description="Wall to wall, inside [m].")
    wall_thickness_m: Length = Field(0.05, description="Thickness of walls and ceiling [m].")
    segments: list[TunnelSegment] = Field(
        min_length=1, description="Centreline pieces, in order from the entrance."
    )

    @model_validator(mode="after")
    def _arcs_wider_than_tunnel(self) -> Tunnel:
        # A centreline radius under half the width folds the inner wall onto itself.
        for i, seg in enumerate(self.segments):
            if seg.arc_radius_m is not None and seg.arc_radius_m <= self.width_m / 2:
                raise KeyPathError(
                    ("segments", i, "arc_radius_m"),
                    f"must be greater than width_m / 2 ({self.width_m / 2:g}), "
                    f"got {seg.arc_radius_m:g}",
                )
        return self


class Box(StrictModel):
    """A fixed box obstacle."""

    pos_m: CoordinateVec3 = Field(description="Centre in the world [m].")
    size_m: LengthVec3 = Field(description="Full extents along its x, y, z [m].")
    yaw_deg: float = Field(0.0, description="Rotation about world z [deg].")


class Slope(StrictModel):
    """A ramp rising along +x from `start_x_m`, centred on y = 0."""

    start_x_m: Coordinate = Field(description="World x where the ramp starts [m].")
    length_m: Length = Field(description="Horizontal length [m].")
    width_m: Length = Field(description="Extent along y [m].")
    angle_deg: float = Field(
        gt=-30, lt=30, description="Incline, positive rises along +x, |angle| < 30 [deg]."
    )


class World(StrictModel):
    """What the robot drives in."""

    ground: Ground = Field(default_factory=Ground, description="The ground plane.")
    tunnels: list[Tunnel] = Field(default_factory=list, description="Low passages.")
    boxes: list[Box] = Field(default_factory=list, description="Box obstacles.")
    slopes: list[Slope] = Field(default_factory=list, description="Ramps.")


# --- robot -------------------------------------------------------------------------


class InitialState(StrictModel):
    """The robot at t = 0."""

    mode: Mode = Field("balance", description="Controller active at t = 0.")
    pose: Pose = Field(
        "stand",
        description="Posture the robot is placed in; default: stand, or the "
        "mode's own pose for modes crawl and kneel.",
    )
    com_height_m: PositiveFloat | None = Field(
        None,
        description="CoM height above the wheel axis (Σw), stand/squat only; "
        "None: the pose's nominal [m].",
    )
    torso_height_m: PositiveFloat | None = Field(
        None,
        description="Torso height above the ground, crawl only; None: the pose's nominal [m].",
    )
    x_m: float = Field(0.0, description="World x of the robot (torso origin) [m].")
    y_m: float = Field(0.0, description="World y of the robot (torso origin) [m].")
    yaw_deg: float = Field(0.0, description="Heading from +x, positive counter-clockwise [deg].")
    pitch_deg: float = Field(
        0.0, description="Initial torso tilt about +y, positive leans forward [deg]."
    )

    @model_validator(mode="before")
    @classmethod
    def _pose_defaults_to_mode(cls, data: Any) -> Any:
        if isinstance(data, dict) and "pose" not in data and data.get("mode") in ("crawl", "kneel"):
            return {**data, "pose": data["mode"]}
        return data

    @model_validator(mode="after")
    def _consistent(self) -> InitialState:
        poses = _POSES_OF_MODE[self.mode]
        if self.pose not in poses:
            raise KeyPathError(
                ("pose",),
                f"mode {self.mode} starts from pose {' or '.join(poses)}, got {self.pose!r}",
            )
        if self.com_height_m is not None and self.pose not in ("stand", "squat"):
            raise KeyPathError(("com_height_m",), "only for pose stand or squat")
        if self.torso_height_m is not None and self.pose != "crawl":
            raise KeyPathError(("torso_height_m",), "only for pose crawl")
        return self


class Perturbation(StrictModel):
    """How the simulated robot differs from the controllers' nominal model."""

    # Bounds: a robot, not a different machine (and MuJoCo refuses vanishing masses).
    mass_scale: float = Field(1.0, ge=0.5, le=2.0, description="Factor on every link mass [-].")
    com_offset_m: Vec3 = Field((0.0, 0.0, 0.0), description="Torso CoM offset, torso frame [m].")
    link_length_scale: float = Field(
        1.0, ge=0.8, le=1.25, description="Factor on link lengths [-]."
    )
    friction_scale: float = Field(
        1.0, ge=0.0, le=5.0, description="Factor on the robot's contact friction [-]."
    )
    torque_limit_scale: float = Field(
        1.0, ge=0.1, le=5.0, description="Factor on every motor torque limit [-]."
    )

    @field_validator("com_offset_m")
    @classmethod
    def _inside_the_torso(cls, offset: tuple[float, float, float]) -> tuple[float, float, float]:
        if max(abs(c) for c in offset) > 0.2:
            raise KeyPathError((), f"must be within 0.2 m of the nominal CoM, got {offset}")
        return offset


class Robot(StrictModel):
    """The robot's start state and model errors."""

    initial: InitialState = Field(default_factory=InitialState, description="State at t = 0.")
    perturbation: Perturbation = Field(
        default_factory=Perturbation, description="Differences from the nominal model."
    )


# --- sensors -----------------------------------------------------------------------


class Rangefinder(StrictModel):
    """A scanning rangefinder (`wheelleg.robot.rangefinders`), its scan plane its body's
    x-z plane, its readings with the part's noise, range and scan rate."""

    part: Literal[tuple(PARTS)] = Field("urg_04lx", description="The part, one of PARTS.")
    body: str = Field("torso", description="Robot body it is fixed to, one of SHAPED_BODIES.")
    boresight_deg: float = Field(
        HEAD_BORESIGHT_DEG, ge=-180.0, le=180.0,
        description="Direction of the fan's centre, from the body's z axis toward its x "
        "axis [deg].")
    pos_m: Vec3 | None = Field(
        None, description="Optical centre in the body frame; None: on the head, along the "
        "boresight (body torso only) [m].")

    @field_validator("body")
    @classmethod
    def _robot_body(cls, body: str) -> str:
        return robot_body(body, SHAPED_BODIES)

    @model_validator(mode="after")
    def _mounted(self) -> Rangefinder:
        if self.pos_m is None:
            if self.body != "torso":
                raise KeyPathError(("pos_m",), "missing required key (the default is on the "
                                               "head, for body torso)")
            return self
        problem = mount_problem(_TREE, self.body, self.pos_m)
        if problem is not None:
            raise KeyPathError(("pos_m",), problem)
        return self

    def mount(self) -> RangefinderMount:
        """The mount the simulation and the controllers use."""
        pos = self.pos_m if self.pos_m is not None else head_mount_m(self.boresight_deg)
        return RangefinderMount(PARTS[self.part], self.body, tuple(pos), self.boresight_deg)


MAX_LATENCY_MS = 50
"""Longest observation latency a scenario may ask for [ms]: the estimator predicts over
the delay from its model, and beyond some 40 ms the balance loop's margin is gone
(benchmarks/sweep_latency.py)."""
MAX_COMMAND_LATENCY_MS = 10
"""Longest command latency a scenario may ask for [ms] (an EtherCAT bus gives 1-2)."""
SENSOR_DEFAULTS = {"realistic": {"latency_ms": 1, "command_latency_ms": 1},
                   "ideal": {"latency_ms": 0, "command_latency_ms": 0}}
"""Latencies of each sensor model when the scenario gives none [ms]: one EtherCAT cycle
each way for the real bus."""


class Sensors(StrictModel):
    """The robot's sensors: the real parts of `sim/sensors.py` (a Bosch BMI088 IMU,
    17-bit absolute encoders on the joints and hub motors, an EtherCAT bus), or ideal
    ones (exact readings, no delay unless one is asked for)."""

    model: Literal["realistic", "ideal"] = Field(
        "realistic", description="realistic: the parts' noise, bias, resolution and "
        "latency; ideal: exact readings.")
    latency_ms: int | None = Field(
        None, ge=0, le=MAX_LATENCY_MS,
        description="Observation latency, sampling to the controller, in 1 ms cycles; "
        "None: the model's (realistic 1, ideal 0) [ms].")
    command_latency_ms: int | None = Field(
        None, ge=0, le=MAX_COMMAND_LATENCY_MS,
        description="Command latency, controller to the drives, in 1 ms cycles; None: "
        "the model's (realistic 1, ideal 0) [ms].")
    gyro_bias_radps: Vec3 | None = Field(
        None, description="The IMU's gyro bias per axis, torso frame; None: drawn from the "
        "part's residual bias (realistic), zero (ideal) [rad/s].")
    noise_scale: float = Field(
        1.0, ge=0.0, le=10.0,
        description="Factor on every noise density of the parts (realistic only) [-].")
    rangefinders: list[Rangefinder] = Field(
        default_factory=list, description="Scanning rangefinders on the robot; none by default."
    )

    @field_validator("gyro_bias_radps")
    @classmethod
    def _small_bias(cls, bias: tuple[float, float, float] | None
                    ) -> tuple[float, float, float] | None:
        # Ten times the part's zero-rate offset before calibration: a broken IMU, not a bias.
        if bias is not None and max(abs(b) for b in bias) > 0.2:
            raise KeyPathError((), f"components must be within 0.2 rad/s, got {bias}")
        return bias

    @model_validator(mode="after")
    def _model_defaults(self) -> Sensors:
        for key, value in SENSOR_DEFAULTS[self.model].items():
            if getattr(self, key) is None:
                setattr(self, key, value)
        if self.model == "ideal" and self.noise_scale != 1.0:
            raise KeyPathError(("noise_scale",), "only for model realistic (ideal sensors "
                                                 "have no noise)")
        return self

    def mounts(self) -> tuple[RangefinderMount, ...]:
        """The rangefinders' mounts, as the simulation and the controllers use them."""
        return tuple(r.mount() for r in self.rangefinders)


# --- operator ----------------------------------------------------------------------


class TimelineEntry(StrictModel):
    """At `t_s`, the operator changes the setpoints given (the others stay as they were)
    and/or requests a mode transition."""

    t_s: NonNegativeFloat = Field(description="When, from the start [s].")
    v_mps: float | None = Field(None, description="Forward velocity [m/s].")
    yaw_rate_radps: float | None = Field(None, description="Yaw rate, + turns left [rad/s].")
    com_height_m: PositiveFloat | None = Field(
        None, description="Balance: CoM height above the wheel axis [m]."
    )
    torso_height_m: PositiveFloat | None = Field(
        None, description="Crawl: torso height above the ground [m]."
    )
    hip_roll_deg: float | None = Field(None, description="Crawl: hip roll to turn [deg].")
    ramp_s: NonNegativeFloat = Field(
        0.0, description="The setpoint changes are ramped linearly over this time [s]."
    )
    request: Request | None = Field(None, description="Mode transition requested.")

    @model_validator(mode="after")
    def _does_something(self) -> TimelineEntry:
        setpoints = ("v_mps", "yaw_rate_radps", "com_height_m", "torso_height_m", "hip_roll_deg")
        if self.request is None and all(getattr(self, k) is None for k in setpoints):
            raise KeyPathError((), f"sets nothing: give request or one of {', '.join(setpoints)}")
        return self


MAX_PATH_SPEED_MPS = 2.0
"""Fastest speed along a path [m/s]: the balancing robot's top speed (Figure 12)."""


class PathFollowing(StrictModel):
    """A path on the map, followed from the pose estimate by the mode that drives
    (balancing or crawling; a tunnel's centreline by crawling only): EITHER waypoints,
    OR a course of segments from `start`, OR a tunnel's centreline."""

    waypoints_m: list[CoordinateVec2] | None = Field(
        None, min_length=2, description="World (x, y) points, in order [m]."
    )
    start: PlanarPose | None = Field(
        None, description="Where the course of `segments` starts, and its heading."
    )
    segments: list[TunnelSegment] | None = Field(
        None, min_length=1, description="The course's pieces in order from `start`, as a "
        "tunnel's: straight_m, or arc_radius_m and angle_deg."
    )
    follow_tunnel: int | None = Field(
        None, ge=0, description="Index into world.tunnels whose centreline is followed."
    )
    speed_mps: PositiveFloat = Field(
        le=MAX_PATH_SPEED_MPS, description="Speed along the path [m/s].")

    @model_validator(mode="after")
    def _one_source(self) -> PathFollowing:
        given = [k for k in ("waypoints_m", "segments", "follow_tunnel")
                 if getattr(self, k) is not None]
        if len(given) != 1:
            raise KeyPathError((), "give exactly one of waypoints_m, segments or follow_tunnel")
        if (self.start is None) != (self.segments is None):
            key = "start" if self.start is not None else "segments"
            raise KeyPathError((key,), "start and segments go together (a course from start)")
        for k, (a, b) in enumerate(zip(self.waypoints_m or [], (self.waypoints_m or [])[1:],
                                       strict=False)):
            if a == b:
                raise KeyPathError(("waypoints_m", k + 1), f"repeats waypoints_m[{k}]: "
                                   f"{show_value(list(a))}")
        return self


class Operator(StrictModel):
    """What the (scripted) operator commands."""

    timeline: list[TimelineEntry] = Field(
        default_factory=list, description="Commands, in non-decreasing time order."
    )
    path: PathFollowing | None = Field(None, description="Path following; None: no path.")

    @field_validator("timeline")
    @classmethod
    def _in_time_order(cls, timeline: list[TimelineEntry]) -> list[TimelineEntry]:
        for i in range(1, len(timeline)):
            if timeline[i].t_s < timeline[i - 1].t_s:
                raise KeyPathError(
                    (i, "t_s"),
                    f"entries must be in time order, got {timeline[i].t_s:g} "
                    f"after {timeline[i - 1].t_s:g}",
                )
        return timeline


# --- disturbances ------------------------------------------------------------------


class Push(StrictModel):
    """A constant external force on one body for a while."""

    t_s: NonNegativeFloat = Field(description="Start time [s].")
    body: str = Field("torso", description="Robot body pushed, one of ROBOT_BODIES.")
    force_n: Vec3 = Field(description="Force, world frame [N]; each component within 1e5 N.")
    duration_s: PositiveFloat = Field(description="How long the force lasts [s].")
    point_m: Vec3 = Field((0.0, 0.0, 0.0), description="Point of application, body frame [m].")

    @field_validator("force_n")
    @classmethod
    def _bounded(cls, force: tuple[float, float, float]) -> tuple[float, float, float]:
        # A push is a disturbance, not a crash test: 1e5 N for 0.1 s is already 10 kN s.
        if max(abs(c) for c in force) > 1e5:
            raise KeyPathError((), f"components must be within 1e5 N, got {force}")
        return force

    @field_validator("body")
    @classmethod
    def _robot_body(cls, body: str) -> str:
        return robot_body(body, ROBOT_BODIES)


FaultKind = Literal["imu_freeze", "imu_dropout", "encoder_spike", "joint_stuck", "joint_weak",
                    "actuator_saturation"]
"""What goes wrong: the IMU repeats its last reading (freeze: the driver cannot tell;
dropout: it knows nothing new came), a joint encoder reads off, a joint seizes, a
drive gives a fraction of its torque, every drive does."""

FAULT_PARAMETERS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "imu_freeze": ((), ()),
    "imu_dropout": ((), ()),
    "encoder_spike": (("joint", "offset_deg"), ("spike_rate_hz",)),
    "joint_stuck": (("joint",), ()),
    "joint_weak": (("joint", "torque_scale"), ()),
    "actuator_saturation": (("torque_scale",), ()),
}
"""Each fault kind's (required, optional) parameters besides `t_s` and `duration_s`."""


class Fault(StrictModel):
    """A sensor or actuator fault for a time window, t_s <= t < t_s + duration_s.

    One model for every kind (rather than a union) so that a parameter given to the
    wrong kind is named in the error, instead of one error per member of the union.
    """

    kind: FaultKind = Field(description="What goes wrong.")
    t_s: NonNegativeFloat = Field(description="Start time [s].")
    duration_s: PositiveFloat = Field(description="How long it lasts [s].")
    joint: str | None = Field(
        None, description="Actuated joint (encoder_spike, joint_stuck, joint_weak)."
    )
    offset_deg: float | None = Field(
        None, ge=-360.0, le=360.0,
        description="encoder_spike: error of the joint's position reading [deg].",
    )
    spike_rate_hz: float | None = Field(
        None, gt=0.0, le=1000.0,
        description="encoder_spike: single-cycle spikes at this mean rate instead of the "
        "offset for the whole window; None: the whole window [Hz].",
    )
    torque_scale: float | None = Field(
        None, ge=0.0, le=1.0,
        description="joint_weak, actuator_saturation: factor on the torque limit [-].",
    )

    @field_validator("joint")
    @classmethod
    def _actuated(cls, joint: str | None) -> str | None:
        if joint is not None and joint not in ACTUATED:
            raise KeyPathError(
                (), f"must be an actuated joint ({', '.join(ACTUATED)}), got {joint!r}"
            )
        return joint

    @model_validator(mode="after")
    def _parameters_of_kind(self) -> Fault:
        required, optional = FAULT_PARAMETERS[self.kind]
        for key in required:
            if getattr(self, key) is None:
                raise KeyPathError((key,), f"missing required key (kind {self.kind} needs it)")
        takes = ", ".join(required + optional) or "only t_s and duration_s"
        for key in ("joint", "offset_deg", "spike_rate_hz", "torque_scale"):
            if key not in required + optional and getattr(self, key) is not None:
                raise KeyPathError(
                    (key,), f"not a parameter of kind {self.kind} (it takes {takes})"
                )
        return self


class Disturbances(StrictModel):
    """External disturbances."""

    pushes: list[Push] = Field(default_factory=list, description="Pushes, in any order.")
    faults: list[Fault] = Field(
        default_factory=list, description="Sensor and actuator faults, in any order."
    )


class Autonomy(StrictModel):
    """Whether the supervisor switches modes from perception on its own
    (`control/autonomy.py`: kneel, crawl and stand up again for the ceiling its
    rangefinders see)."""

    enabled: bool = Field(False, description="The supervisor switches modes by itself.")


# --- expectations ------------------------------------------------------------------


def _scalar(value: Any) -> Any:
    # Keeps a wrong type from being reported once per member of the union below.
    if value is not None and not isinstance(value, bool | int | float | str):
        raise KeyPathError(
            (), f"must be true, false, a number or a string, got {show_value(value)}"
        )
    return value


class Expectation(StrictModel):
    """A bound on one metric of the run; `success` is every expectation holding."""

    metric: str = Field(min_length=1, description="Key in metrics.json.")
    name: str = Field(description="Label in reports; defaults to `metric`.")
    min: float | None = Field(None, description="Lower bound, inclusive [metric's unit].")
    max: float | None = Field(None, description="Upper bound, inclusive [metric's unit].")
    equals: Annotated[bool | float | str | None, BeforeValidator(_scalar)] = Field(
        None, description="Exact value [metric's unit]."
    )

    @model_validator(mode="before")
    @classmethod
    def _name_defaults_to_metric(cls, data: Any) -> Any:
        if isinstance(data, dict) and "name" not in data and "metric" in data:
            return {**data, "name": data["metric"]}
        return data

    @model_validator(mode="after")
    def _has_bound(self) -> Expectation:
        if self.min is None and self.max is None and self.equals is None:
            raise KeyPathError((), "give at least one of min, max or equals")
        if self.equals is not None and (self.min is not None or self.max is not None):
            raise KeyPathError(("equals",), "cannot be combined with min or max")
        if self.min is not None and self.max is not None and self.min > self.max:
            raise KeyPathError(("max",), f"must be at least min ({self.min:g}), got {self.max:g}")
        return self

    @property
    def bound(self) -> str:
        """The bound as text for reports, e.g. '<= 0.05', '== false', '0 .. 1'."""
        if self.equals is not None:
            return f"== {show_value(self.equals)}"
        if self.min is not None and self.max is not None:
            return f"{self.min:g} .. {self.max:g}"
        return f">= {self.min:g}" if self.min is not None else f"<= {self.max:g}"

    def check(self, value: Any) -> bool:
        """Whether a metric's value meets the bound. A missing (None) or NaN value, or
        one of the wrong kind (a number for a boolean bound), never does."""
        if value is None:
            return False
        if isinstance(self.equals, bool):
            return isinstance(value, bool | np.bool_) and bool(value) == self.equals
        if isinstance(self.equals, str):
            return value == self.equals
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            return False
        value = float(value)
        if self.equals is not None:
            return value == self.equals
        # Written as "value >= bound" so that NaN fails.
        return (self.min is None or value >= self.min) and (self.max is None or value <= self.max)


# --- controllers -------------------------------------------------------------------

def _consistent(self: BaseModel) -> BaseModel:
    """Cross-field checks of the tuning: the balanced stance range (the stance table
    reaching at least its top), and the kneel's lowering height and the stand-up's
    target height within it, and the kneel's stiff-again horizon beyond its soften one."""
    c = configs(self)
    b = c.balance
    if b.h_max_m <= b.h_min_m:
        raise KeyPathError(("balance", "h_max_m"), f"must be above balance.h_min_m "
                                                   f"({b.h_min_m:g}), got {b.h_max_m:g}")
    if b.stance_max_m < b.h_max_m:
        raise KeyPathError(("balance", "stance_max_m"), f"must be at least balance.h_max_m "
                                                        f"({b.h_max_m:g}), got {b.stance_max_m:g}")
    if b.h_step_m >= b.h_max_m - b.h_min_m:
        raise KeyPathError(("balance", "h_step_m"), f"must be below h_max_m - h_min_m "
                                                    f"({b.h_max_m - b.h_min_m:g} m)")
    if not b.h_min_m <= c.kneel.lower_com_height_m <= b.h_max_m:
        raise KeyPathError(("kneel", "lower_com_height_m"),
                           f"must be within the balanced stances, balance.h_min_m to h_max_m "
                           f"({b.h_min_m:g}-{b.h_max_m:g} m)")
    if c.kneel.rearm_s <= c.kneel.soften_s:
        # Between the two horizons the legs would turn soft and stiff on alternate cycles.
        k = c.kneel
        raise KeyPathError(("kneel", "rearm_s"), f"must be above kneel.soften_s "
                                                 f"({k.soften_s:g} s), got {k.rearm_s:g}")
    if not b.h_min_m <= c.standup.target_height_m <= b.h_max_m:
        raise KeyPathError(("standup", "target_height_m"),
                           f"must be within the balanced stances, balance.h_min_m to h_max_m "
                           f"({b.h_min_m:g}-{b.h_max_m:g} m)")
    return self


def _section(name: str) -> tuple[type[BaseModel], Any]:
    model = keys_model(CONFIGS[name], StrictModel, __name__)
    return model, Field(default_factory=model, description=CONFIGS[name].__doc__)


Controllers = create_model(
    "Controllers", __base__=StrictModel,
    __module__=__name__,
    __doc__="Each controller's tuning (`scenarios/controllers.py`): a mapping per config "
            "object, unset keys keep the controller's defaults.",
    __validators__={"_consistent": model_validator(mode="after")(_consistent)},
    **{name: _section(name) for name in CONFIGS})


# --- scenario ----------------------------------------------------------------------


class Scenario(StrictModel):
    """A whole scenario. `name` and `source` are set by the loader from the file, they
    are not YAML keys."""

    name: str = Field("unnamed", description="The file's stem (not a YAML key).")
    source: str = Field("", description="Path the scenario was read from (not a YAML key).")
    description: str = Field(description="One line saying what it tests.")
    duration_s: PositiveFloat = Field(description="Simulated time [s].")
    seed: int = Field(0, ge=0, description="Seed of every random draw (sensor noise).")
    world: World = Field(default_factory=World, description="Ground and obstacles.")
    robot: Robot = Field(default_factory=Robot, description="Start state and model errors.")
    sensors: Sensors = Field(default_factory=Sensors, description="Noise, bias and latency.")
    operator: Operator = Field(default_factory=Operator, description="Scripted commands.")
    disturbances: Disturbances = Field(default_factory=Disturbances, description="External pushes.")
    autonomy: Autonomy = Field(default_factory=Autonomy, description="Self-switching modes.")
    controllers: Controllers = Field(default_factory=Controllers,
                                     description="Each controller's tuning.")
    expectations: list[Expectation] = Field(
        default_factory=list, description="Bounds on metrics that make `success`."
    )

    @field_validator("description")
    @classmethod
    def _one_line(cls, description: str) -> str:
        description = description.strip()
        if not description:
            raise KeyPathError((), "must not be empty")
        if "\n" in description:
            raise KeyPathError((), "must be one line")
        return description

    @model_validator(mode="after")
    def _within_scenario(self) -> Scenario:
        for i, entry in enumerate(self.operator.timeline):
            if entry.t_s > self.duration_s:
                raise KeyPathError(
                    ("operator", "timeline", i, "t_s"),
                    f"must be at most duration_s ({self.duration_s:g}), got {entry.t_s:g}",
                )
        for key in ("pushes", "faults"):
            for i, item in enumerate(getattr(self.disturbances, key)):
                if item.t_s > self.duration_s:
                    raise KeyPathError(
                        ("disturbances", key, i, "t_s"),
                        f"must be at most duration_s ({self.duration_s:g}), got {item.t_s:g}",
                    )
        if self.autonomy.enabled and not self.sensors.rangefinders:
            raise KeyPathError(("sensors", "rangefinders"),
                               "autonomy.enabled needs a rangefinder to see the way, e.g. "
                               "[{part: urg_04lx}] (on the head)")
        path = self.operator.path
        n_tunnels = len(self.world.tunnels)
        if path is not None and path.follow_tunnel is not None and path.follow_tunnel >= n_tunnels:
            raise KeyPathError(
                ("operator", "path", "follow_tunnel"),
                f"no tunnel {path.follow_tunnel} (world.tunnels has {n_tunnels})",
            )
        if path is not None:
            self._path_on_the_map(path)
        return self

    def _path_on_the_map(self, path: PathFollowing) -> None:
        """A course inside the world's bounds, no waypoint inside a box."""
        if path.segments is not None:
            points = centreline(path, spacing_m=1.0)
            far = np.abs(points).max(axis=1)
            if far.max() > WORLD_SIZE_M:
                x, y = points[int(far.argmax())]
                raise KeyPathError(("operator", "path", "segments"),
                                   f"the course leaves the world: it reaches ({x:.0f}, "
                                   f"{y:.0f}) m, beyond +-{WORLD_SIZE_M:g} m")
        for k, (x, y) in enumerate(path.waypoints_m or []):
            for b, box in enumerate(self.world.boxes):
                c, s = np.cos(np.radians(box.yaw_deg)), np.sin(np.radians(box.yaw_deg))
                dx, dy = x - box.pos_m[0], y - box.pos_m[1]
                if abs(c * dx + s * dy) <= box.size_m[0] / 2 and \
                        abs(-s * dx + c * dy) <= box.size_m[1] / 2:
                    raise KeyPathError(("operator", "path", "waypoints_m", k),
                                       f"unreachable: ({x:g}, {y:g}) m is inside "
                                       f"world.boxes[{b}]")
