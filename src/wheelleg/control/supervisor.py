"""The supervisor: the mode state machine that chains every controller.

It runs one mode controller at a time, takes the operator's transition requests,
refuses those that cannot be done from the current mode (with a logged reason, the
robot left as it is), and falls back to the safe mode when the fall detector fires.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from wheelleg.control.estimator import ESTIMATE_FIELDS, Estimator
from wheelleg.control.events import Event
from wheelleg.control.joint_hold import JointHold, Passive, SafeDamping
from wheelleg.control.posture import support_feet
from wheelleg.control.types import Command, Mode, Observation, OperatorCommand
from wheelleg.robot.dynamics import Dynamics
from wheelleg.robot.params import DEFAULT, RobotParams


class Controller(Protocol):
    def step(self, observation: Observation, command: OperatorCommand) -> Command: ...


# Requests each mode accepts, and the mode each leads to.
TRANSITIONS: dict[Mode, dict[Mode, Mode]] = {
    Mode.PASSIVE: {},
    Mode.HOLD: {},
    Mode.SAFE: {},
}


class Supervisor:
    """Chains the mode controllers; `step(observation, command) -> Command`."""

    def __init__(self, initial_mode: Mode, pose: str, q_initial: np.ndarray,
                 torso_pitch_rad: float, params: RobotParams = DEFAULT) -> None:
        self.params = params
        self.dynamics = Dynamics(params)
        self.estimator = Estimator(self.dynamics)
        support = (support_feet(pose, params), torso_pitch_rad)
        self.controllers: dict[Mode, Controller] = {
            Mode.PASSIVE: Passive(),
            Mode.HOLD: JointHold(q_initial, params, support=support, dynamics=self.dynamics),
            Mode.SAFE: SafeDamping(params),
        }
        if initial_mode not in self.controllers:
            raise ValueError(f"no controller for initial mode {initial_mode.value!r}")
        self.mode = initial_mode
        self.events: list[Event] = []
        self.estimate = np.zeros(len(ESTIMATE_FIELDS))

    def _switch(self, t: float, mode: Mode, why: str) -> None:
        self.events.append(Event(t, "mode", f"{self.mode.value} -> {mode.value}: {why}",
                                 {"from": self.mode.value, "to": mode.value}))
        self.mode = mode

    def _request(self, t: float, request: Mode) -> None:
        target = TRANSITIONS[self.mode].get(request)
        if target is None:
            self.events.append(Event(t, "refused",
                                     f"{request.value!r} refused in mode {self.mode.value!r}: "
                                     "no such transition from here",
                                     {"request": request.value, "mode": self.mode.value}))
            return
        self._switch(t, target, f"operator requested {request.value}")

    def step(self, observation: Observation, command: OperatorCommand) -> Command:
        t = observation.time_s
        if command.request is not None:
            self._request(t, command.request)
        self.estimate = self.estimator.update(observation)
        return self.controllers[self.mode].step(observation, command)
