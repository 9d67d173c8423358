"""The supervisor: the mode state machine that chains every controller.

It runs one mode controller at a time, takes the operator's transition requests,
refuses those that cannot be done from the current mode (with a logged reason, the
robot left as it is), and falls back to the safe mode when a mode fails. What each
mode is (its controller, requests, transitions, hand-over, IMU, fall watch) is the
table of modes, `control/modes.py`; this file only reads it.

A request that leads through other modes (`stand` from crawling: kneel first) is kept
pending until the mode it led to has handed over and is done, and then asked again; a
new request, or a fault, drops it.
"""

from __future__ import annotations

from math import degrees
from typing import Protocol

import numpy as np

from wheelleg.control.estimator import Estimator, EstimatorConfig
from wheelleg.control.events import Event, EventList, EventSink
from wheelleg.control.modes import MODES, ControllerConfigs, ModeContext, Transition
from wheelleg.control.path_follower import CrawlPath
from wheelleg.control.pose import Pose2D
from wheelleg.control.posture import tilt_rad
from wheelleg.control.types import Command, Controller, Mode, Observation, OperatorCommand, Request
from wheelleg.robot.dynamics import Dynamics
from wheelleg.robot.params import DEFAULT, RobotParams

TIP_OVER_RAD = 0.8
"""Tilt of the torso from its nominal attitude past which a crawling or holding robot
is falling over [rad] (46 deg: well past the steepest slope a scenario can have, 30
deg). Balance and kneeling judge their falls by their own models."""
IMU_TIMEOUT_S = 0.16
"""An IMU reading older than this [s] ends a mode that stands on it (balancing, and
kneeling down until the knees are down) in the safe mode: balance rides out 150 ms of
a held reading while accelerating and falls at 200 ms, and left running blind it would
drive its wheels on the ground until the IMU came back. Statically stable modes go on,
with a warning."""


class Policy(Protocol):
    """What the supervisor asks, each cycle, for the command to act on, when the robot
    changes mode by itself: given the operator's, the observation and the supervisor
    (its mode, whether that mode is ready, the estimate), the command to carry out."""

    def step(self, observation: Observation, command: OperatorCommand,
             supervisor: Supervisor) -> OperatorCommand: ...


class Supervisor:
    """Chains the mode controllers; `step(observation, command) -> Command`.

    Mode controllers are plain objects with `step`, built the first time the supervisor
    enters their mode (before the estimator's update of that cycle when an operator's
    request led there); those with `start(observation)` are started on the first cycle
    in their mode. The supervisor and its controllers write their events into `events`.
    """

    def __init__(self, initial_mode: Mode, pose: str, q_initial: np.ndarray,
                 torso_pitch_rad: float, params: RobotParams = DEFAULT,
                 crawl_path: CrawlPath | None = None, events: EventSink | None = None,
                 configs: ControllerConfigs | None = None, start: Pose2D | None = None,
                 estimator: EstimatorConfig | None = None,
                 autonomy: Policy | None = None) -> None:
        """`start`: where the operator puts the robot on the map; `estimator`: the
        estimator's tuning and the bus timing; `autonomy`: the policy that changes mode
        by itself (`Supervisor.autonomy`)."""
        if initial_mode not in MODES:
            raise ValueError(f"no controller for initial mode {initial_mode.value!r}")
        self.params = params
        self.events = EventList() if events is None else events
        self.dynamics = Dynamics(params)
        self.estimator = Estimator(self.dynamics, estimator, start, torso_pitch_rad)
        self.modes = ModeContext(params, self.dynamics, self.estimator, self.events,
                                 configs or ControllerConfigs(), np.asarray(q_initial), pose,
                                 torso_pitch_rad, crawl_path)
        self.mode = initial_mode
        self._spec = MODES[initial_mode]
        self._current = self.modes.controller(initial_mode)  # ready before the first cycle
        self._fresh = True
        self.estimate = self.estimator.x
        self._imu_warned = False
        self._pending: tuple[Request, OperatorCommand] | None = None
        """A request asked again once the modes it leads through are done, and its
        command."""
        self.autonomy = autonomy
        """The policy that turns the operator's way into setpoints and requests by
        itself (`control/autonomy.py`), None: the operator's commands go as given."""
        self.command = OperatorCommand()
        """The command carried out this cycle: the operator's, or the autonomy's from it."""
        self.refused: tuple[float, Request, str, str] | None = None
        """The last request refused: when [s], which, why, and who asked; None: none yet."""

    def controller(self, mode: Mode) -> Controller:
        """The controller of `mode` (built now if it was not yet)."""
        return self.modes.controller(mode)

    def _switch(self, t: float, mode: Mode, why: str, kind: str = "mode",
                by: str | None = None) -> None:
        data = {"from": self.mode.value, "to": mode.value}
        if by is not None:
            data["by"] = by
        self.events.emit(Event(t, kind, f"{self.mode.value} -> {mode.value}: {why}", data))
        if kind == "fault" or mode is Mode.SAFE:
            self._pending = None
        self.mode = mode
        self._spec = MODES[mode]
        self._current = self.modes.controller(mode)
        self._fresh = True

    def _refuse(self, t: float, request: Request, message: str, by: str) -> None:
        self.refused = (t, request, message.removeprefix(": ").lstrip(), by)
        self.events.emit(Event(t, "refused", f"{request.value!r} refused{message}",
                               {"request": request.value, "mode": self.mode.value,
                                "by": by}))

    @property
    def ready(self) -> bool:
        """The current mode's controller has done what it does by itself (kneeling down,
        a motion) or does not say: the mode takes its next requests now."""
        return getattr(self._current, "done", True)

    @property
    def pending(self) -> Request | None:
        """A request the supervisor will ask again once the modes it leads through are
        done (`stand` from crawling), None: none."""
        return None if self._pending is None else self._pending[0]

    def refusal(self, request: Request) -> str | None:
        """Why the current mode refuses `request` (the table of modes), None: it has a
        transition for it."""
        if request is Request.SAFE or request in self._spec.transitions:
            return None
        return self._spec.refusals.get(request, "no such transition from here")

    def way_to(self, target: Mode) -> list[Request | None] | None:
        """The shortest chain of steps through the table of modes from the current mode
        to `target`: each a request, or None where a mode hands over by itself; [] when
        there already, None when no chain leads there (`safe` is left out: nothing
        leaves it)."""
        paths: dict[Mode, list[Request | None]] = {self.mode: []}
        frontier = [self.mode]
        while frontier and target not in paths:
            nxt = []
            for mode in frontier:
                spec = MODES[mode]
                steps = [(r, tr.to) for r, tr in spec.transitions.items()]
                if spec.handover is not None:
                    steps.append((None, spec.handover))
                for step, to in steps:
                    if to not in paths and to is not Mode.SAFE:
                        paths[to] = paths[mode] + [step]
                        nxt.append(to)
            frontier = nxt
        return paths.get(target)

    def _goal(self, transition: Transition) -> Mode:
        """The mode a request finally leads to (through a `then`, if it has one)."""
        if transition.then is None:
            return transition.to
        spec = MODES[transition.to]
        via = spec.handover or transition.to
        return MODES[via].transitions[transition.then].to

    def _request(self, t: float, request: Request, command: OperatorCommand) -> None:
        self._pending = None
        by = command.requested_by
        if request is Request.SAFE:
            self._switch(t, Mode.SAFE, f"{by} requested safe", by=by)
            return
        spec = self._spec
        transition = spec.transitions.get(request)
        if transition is None:
            why = spec.refusals.get(request, "no such transition from here")
            self._refuse(t, request, f" in mode {self.mode.value!r}: {why}", by)
            return
        if transition.until_done is not None and not self._current.done:
            self._refuse(t, request, f": {transition.until_done}", by)
            return
        # The mode the request leads to may refuse it (its command out of reach, the
        # robot not ready), once it is there for a request that goes through others.
        accept = getattr(self.modes.controller(self._goal(transition)), "accept", None)
        why = None if accept is None else accept(command, ready=transition.then is None)
        if why is not None:
            self._refuse(t, request, f" in mode {self.mode.value!r}: {why}", by)
            return
        first = f" ({transition.to.value} first)" if transition.then is not None else ""
        self._switch(t, transition.to, f"{by} requested {request.value}{first}", by=by)
        if transition.then is not None:
            self._pending = (transition.then, command)

    def _imu_silent(self, t: float, age_s: float) -> None:
        if self.mode in (Mode.PASSIVE, Mode.SAFE):
            return
        if self._spec.needs_imu and getattr(self._current, "needs_imu", True):
            self._switch(t, Mode.SAFE, f"IMU silent for {1e3 * age_s:.0f} ms", "fault")
        elif not self._imu_warned:
            self._imu_warned = True
            self.events.emit(Event(t, "warning", f"IMU silent for {1e3 * age_s:.0f} ms: "
                                   f"{self.mode.value} goes on, statically stable",
                                   {"mode": self.mode.value}))

    def _hand_over(self, t: float) -> None:
        """The switches a mode makes by itself: done (to its hand-over), failed (to its
        fail-over), or done with a request pending (asked again)."""
        spec, controller = self._spec, self._current
        failure = getattr(controller, "failure", None)
        if spec.handover is not None and controller.done:
            self._switch(t, spec.handover, f"{self.mode.value} done")
        elif spec.failover is not None and failure is not None:
            self._switch(t, spec.failover, f"{self.mode.value} failed: {failure}", "warning")
        elif self._pending is not None and controller.done:
            request, command = self._pending
            self._request(t, request, command)

    def step(self, observation: Observation, command: OperatorCommand) -> Command:
        t = observation.time_s
        if self.autonomy is not None:
            self.estimator.update(observation)
            command = self.autonomy.step(observation, command, self)
        self.command = command
        if command.request is not None:
            self._request(t, command.request, command)
        if observation.imu_age_s > IMU_TIMEOUT_S:
            self._imu_silent(t, observation.imu_age_s)
        elif observation.imu_age_s == 0.0:
            self._imu_warned = False
        self.estimator.update(observation)
        if not self._fresh:  # a mode just entered: its `done` or `failure` is the last time's
            self._hand_over(t)
        # A mode controller that can tell it has failed (balance, kneeling) says so;
        # the others are watched for tipping over from their attitude.
        spec, controller = self._spec, self._current
        falling = getattr(controller, "falling", None)
        if not self._fresh and falling is not None and falling():
            theta = self.estimator.x[0]
            what = spec.fall or f"{self.mode.value} failed"
            self._switch(t, Mode.SAFE, f"{what}: CoM tilt {theta:.2f} rad", "fault")
        elif not self._fresh and spec.attitude is not None:
            tilt = tilt_rad(self.estimator.quat, spec.attitude(self.modes))
            if tilt > TIP_OVER_RAD:
                self._switch(t, Mode.SAFE, f"{self.mode.value} failed: torso tipped "
                             f"{degrees(tilt):.0f} deg from its attitude", "fault")
        controller = self._current
        if self._fresh:
            self._fresh = False
            if hasattr(controller, "start"):
                controller.start(observation)
        cmd = controller.step(observation, command)
        self.estimator.sent(cmd, observation)
        self.estimator.balancing = getattr(controller, "balancing", False)
        return cmd
