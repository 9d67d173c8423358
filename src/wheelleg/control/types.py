"""Plain data between the robot (simulated or real) and the controllers.

Controllers see the robot only through an `Observation` and answer with a `Command`;
nothing here knows about a simulator, so the same controller runs against a real
robot's driver.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum
from typing import Protocol

import numpy as np

from wheelleg.robot.joints import N_ACTUATED


@dataclass(frozen=True)
class RangeScan:
    """One scan of a rangefinder (`wheelleg.robot.rangefinders`)."""

    time_s: float
    """When it was taken, on the controller clock [s]; -inf before the first scan."""
    ranges_m: np.ndarray
    """Each beam's reading, in scan order [m], (n,): NaN where the beam found no surface
    within the part's range."""


@dataclass
class Observation:
    """What the robot's sensors report at one control cycle."""

    time_s: float
    """Controller clock [s]."""
    imu_gyro_radps: np.ndarray
    """The IMU's angular rate reading, torso frame [rad/s], (3,): with the part's noise
    and bias. There is no attitude reading: the IMU is a gyro and an accelerometer, and
    the attitude is the estimator's (`control/attitude.py`)."""
    imu_accel_mps2: np.ndarray
    """The IMU's specific force reading, torso frame [m/s^2], (3,)."""
    q: np.ndarray
    """Actuated joint positions, `wheelleg.robot.joints` order [rad], (14,). Wheel
    encoders count continuously."""
    dq: np.ndarray
    """Actuated joint velocities [rad/s], (14,)."""
    ankle_force_n: np.ndarray
    """Force of the calf on the wheel assembly in each ankle frame [N], (2, 3)."""
    ankle_torque_nm: np.ndarray
    """Torque of the calf on the wheel assembly in each ankle frame [N m], (2, 3)."""
    latency_s: float = 0.0
    """How old every reading is when the controller gets it [s]: sampled at
    time_s - latency_s, as the bus's timestamps tell (EtherCAT distributed clocks)."""
    imu_age_s: float = 0.0
    """Age of the IMU reading [s]: 0 when fresh; through a dropout the driver keeps the
    last reading and says how old it is."""
    range_scans: tuple[RangeScan, ...] = ()
    """The latest scan of each rangefinder, in the order of the robot's mounts; () on a
    robot without rangefinders."""


@dataclass
class Command:
    """Per-joint drive command, the usual motor-driver form.

    Each drive applies tau = tau_ff + kp (q_ref - q) + kd (dq_ref - dq), then clips to
    its torque limit. Torque control: kp = kd = 0. Speed control: kp = 0, kd > 0 with
    dq_ref. Position control: kp, kd > 0.
    """

    tau_ff: np.ndarray = field(default_factory=lambda: np.zeros(N_ACTUATED))
    """Feed-forward torque [N m]."""
    q_ref: np.ndarray = field(default_factory=lambda: np.zeros(N_ACTUATED))
    """Position target [rad]."""
    dq_ref: np.ndarray = field(default_factory=lambda: np.zeros(N_ACTUATED))
    """Velocity target [rad/s]."""
    kp: np.ndarray = field(default_factory=lambda: np.zeros(N_ACTUATED))
    """Position gain [N m/rad]."""
    kd: np.ndarray = field(default_factory=lambda: np.zeros(N_ACTUATED))
    """Velocity gain [N m s/rad]."""


class Mode(StrEnum):
    """Locomotion modes and transitions the supervisor moves between."""

    PASSIVE = "passive"
    """Zero torque."""
    HOLD = "hold"
    """Joint position hold, wheels braked."""
    BALANCE = "balance"
    """Upright balanced moving on two wheels."""
    CRAWL = "crawl"
    """Crawling on four limbs."""
    KNEEL = "kneel"
    """Kneeling down from balance, then kneeling."""
    CRAWL_TO_KNEEL = "crawl_to_kneel"
    KNEEL_TO_CRAWL = "kneel_to_crawl"
    STANDUP = "standup"
    """Standing recovery from kneeling."""
    SAFE = "safe"
    """Fallen or faulted: joints damped, wheels braked."""


class Request(StrEnum):
    """Mode transitions an operator (or the autonomy) can ask the supervisor for."""

    KNEEL = "kneel"
    """Balance -> kneeling (paper, Section 4.1)."""
    CRAWL = "crawl"
    """Kneeling -> crawling (motion library)."""
    STAND = "stand"
    """Kneeling or crawling -> standing recovery -> balance (Section 4.2)."""
    CRAWL_TO_KNEEL = "crawl_to_kneel"
    KNEEL_TO_CRAWL = "kneel_to_crawl"
    SAFE = "safe"
    """Stop: joints damped, wheels braked."""


@dataclass
class OperatorCommand:
    """What the operator (teleop, a scripted timeline or the autonomy) asks for."""

    v_mps: float = 0.0
    """Forward velocity reference v_ref [m/s]."""
    yaw_rate_radps: float = 0.0
    """Yaw rate reference [rad/s] (the paper's v_turn as a rate)."""
    com_height_m: float | None = None
    """Balanced CoM height reference h_ref [m]; None keeps the current one."""
    torso_height_m: float | None = None
    """Crawling torso height reference H_torso [m]; None keeps the current one."""
    hip_roll_rad: float | None = None
    """Crawling turn by hip roll beta_1 [rad]; None lets the path follower choose."""
    request: Request | None = None
    """A mode transition request, None for none."""
    requested_by: str = "operator"
    """Who asks for `request` (the run log says): 'operator' or 'autonomy'."""
    speed_limit_mps: float | None = None
    """Fastest forward speed allowed, whoever sets the speed (the operator's v or a
    path being followed) [m/s]; None: no limit."""


class Controller(Protocol):
    """A controller: a plain object that answers each observation with a command."""

    def step(self, observation: Observation, command: OperatorCommand) -> Command: ...
