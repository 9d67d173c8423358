"""Joint-space controllers: zero torque, position hold, and the safe damped mode."""

from __future__ import annotations

import numpy as np

from wheelleg.control.types import Command, Observation, OperatorCommand
from wheelleg.robot.dynamics import Dynamics
from wheelleg.robot.joints import N_ACTUATED, WHEELS, arm, leg
from wheelleg.robot.params import DEFAULT, RobotParams
from wheelleg.robot.rotations import pitch_quat

WHEEL_BRAKE_KP_NMPRAD = 200.0
"""Position gain of drive wheels braked in place [N m/rad] (assumed: 1 cm of rolling,
0.08 rad, costs 16 N m, well inside the hub motors' 40 N m)."""
WHEEL_BRAKE_KD_NMSPRAD = 8.0
"""Their speed gain [N m s/rad] (the crawl controller's)."""


def joint_gains(params: RobotParams = DEFAULT,
                stiffness: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Position-control gains kp [N m/rad], kd [N m s/rad] of every joint (assumed: stiff
    enough to hold the robot's weight within a degree, damped near critically with the
    link inertias plus armature, and stable at 1 kHz); wheels get damping only (speed
    control)."""
    kp, kd = np.zeros(N_ACTUATED), np.zeros(N_ACTUATED)
    for side in params.sides:
        kp[list(leg(side))], kd[list(leg(side))] = 2500.0 * stiffness, 50.0 * stiffness
        kp[list(arm(side))], kd[list(arm(side))] = 800.0 * stiffness, 15.0 * stiffness
    kd[list(WHEELS)] = 4.0
    return kp, kd


class Passive:
    """Zero torque on every joint."""

    def step(self, observation: Observation, command: OperatorCommand) -> Command:
        return Command()


class JointHold:
    """Holds a joint posture by position control, the drive wheels braked where they are
    when the hold starts.

    With `support` (the feet the posture stands on and the torso pitch) the drives also
    get the static torques of that posture as feed-forward, from the dynamics library,
    so the PD only corrects what the model misses instead of sagging under the weight.
    """

    def __init__(self, q_hold: np.ndarray, params: RobotParams = DEFAULT,
                 stiffness: float = 1.0, support: tuple[list[str], float] | None = None,
                 dynamics: Dynamics | None = None) -> None:
        self.command = Command()
        kp, kd = joint_gains(params, stiffness)
        kp[list(WHEELS)], kd[list(WHEELS)] = WHEEL_BRAKE_KP_NMPRAD, WHEEL_BRAKE_KD_NMSPRAD
        self.command.kp, self.command.kd = kp, kd
        self.command.q_ref = np.asarray(q_hold, dtype=float).copy()
        self._wheels = list(WHEELS)
        if support is not None:
            feet, torso_pitch = support
            dyn = dynamics or Dynamics(params)
            dyn.update(pitch_quat(torso_pitch), self.command.q_ref)
            self.command.tau_ff = dyn.support_torques(feet)[0]

    def start(self, observation: Observation) -> None:
        """Brake the wheels at their measured angles (encoders count continuously)."""
        self.command.q_ref[self._wheels] = observation.q[self._wheels]

    def step(self, observation: Observation, command: OperatorCommand) -> Command:
        return self.command


class SafeDamping:
    """After a fall or fault: no stiffness, joints damped, wheels braked."""

    def __init__(self, params: RobotParams = DEFAULT) -> None:
        self.command = Command()
        _, kd = joint_gains(params)
        self.command.kd = 0.5 * kd
        self.command.kd[list(WHEELS)] = 4.0

    def step(self, observation: Observation, command: OperatorCommand) -> Command:
        return self.command
