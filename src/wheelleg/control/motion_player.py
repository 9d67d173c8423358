"""Playing a planned motion (`control/motion_plan.py`) by joint position control."""

from __future__ import annotations

import numpy as np

from wheelleg.control.estimator import Estimator
from wheelleg.control.events import Event, EventList, EventSink
from wheelleg.control.joint_hold import WHEEL_BRAKE_KD_NMSPRAD, WHEEL_BRAKE_KP_NMPRAD, joint_gains
from wheelleg.control.motion_plan import MotionConfig, MotionPlan, com_support_margin
from wheelleg.control.time_law import min_jerk
from wheelleg.control.types import Command, Observation, OperatorCommand
from wheelleg.robot.joints import N_ACTUATED, WHEELS


class MotionPlayer:
    """Plays a `MotionPlan` by joint position control; `step(observation, command)`.

    Joints follow the plan's angles and rates with its static torques of the kept
    contacts as feed-forward; the drive wheels hold their absolute angle (the plan
    turns them against the calves). A start away from the plan's first posture is
    blended out over the first segment. `done` once the last keyframe is reached; the
    last posture is then held. The support margin of the kept contacts is estimated
    from the measured attitude and joints every
    `wheelleg.control.motion_plan.MotionConfig.margin_every` cycles: its least value so
    far is `margin_min_m`, and each segment's goes to `events` when it ends.
    """

    def __init__(self, plan_: MotionPlan, estimator: Estimator,
                 events: EventSink | None = None, config: MotionConfig = MotionConfig()) -> None:
        self.plan = plan_
        self._margin_every = config.margin_every
        self.estimator = estimator
        params = estimator.dyn.params
        kp, kd = joint_gains(params)
        kp[list(WHEELS)], kd[list(WHEELS)] = WHEEL_BRAKE_KP_NMPRAD, WHEEL_BRAKE_KD_NMSPRAD
        self.command = Command(kp=kp, kd=kd)
        self._joints = np.array([i for i in range(N_ACTUATED) if i not in WHEELS])
        self._wheels = list(WHEELS)
        self.events = EventList() if events is None else events
        self.done = False
        self.phase = plan_.segments[0].start
        """Keyframe the motion is heading to (its start before `start`)."""
        self.margin_min_m = np.inf
        """Least estimated support margin so far [m]."""
        self._t0 = 0.0
        self._segment = 0
        self._segment_margin = np.inf
        self._offset = np.zeros(N_ACTUATED)
        self._cycle = 0

    def start(self, observation: Observation) -> None:
        """Begin the motion from the measured posture."""
        self._t0 = observation.time_s
        _, q0, _, _, _ = self.plan.sample(0.0)
        self._offset = np.zeros(N_ACTUATED)
        self._offset[self._joints] = observation.q[self._joints] - q0[self._joints]
        # Encoders count continuously: the plan's wheel angles are relative to the start.
        self._offset[self._wheels] = observation.q[self._wheels] - q0[self._wheels]
        self.done = False
        self._segment = 0
        self.phase = self.plan.segments[0].end
        self.margin_min_m = self._segment_margin = np.inf
        self._cycle = 0
        self.events.emit(Event(observation.time_s, "info", f"motion {self.plan.name} "
                                 f"started ({self.plan.duration_s:.1f} s)",
                                 {"motion": self.plan.name}))

    def _end_segment(self, t: float) -> None:
        seg = self.plan.segments[self._segment]
        self.events.emit(Event(t, "info", f"{self.plan.name}: reached {seg.end!r}, least "
                                 f"support margin {1e3 * self._segment_margin:.0f} mm",
                                 {"keyframe": seg.end, "kept": list(seg.kept),
                                  "support_margin_min_m": self._segment_margin}))
        self._segment_margin = np.inf

    def step(self, observation: Observation, command: OperatorCommand) -> Command:
        t = observation.time_s
        self.estimator.update(observation)
        elapsed = t - self._t0
        k, q, dq, tau, _ = self.plan.sample(elapsed)
        while self._segment < k:
            self._end_segment(t)
            self._segment += 1
            self.phase = self.plan.segments[self._segment].end
        self._cycle += 1
        if self._cycle % self._margin_every == 0:
            # The estimator has just updated the dynamics with the measured posture.
            margin = com_support_margin(self.estimator.dyn,
                                        self.plan.segments[self._segment].kept)
            self._segment_margin = min(self._segment_margin, margin)
            self.margin_min_m = min(self.margin_min_m, margin)
        # The start's offset from the plan fades out over the first segment.
        first = self.plan.segments[0].duration_s
        fade, dfade, _ = min_jerk(elapsed / first)
        cmd = self.command
        cmd.q_ref[:] = q + (1.0 - fade) * self._offset
        cmd.dq_ref[:] = dq - (dfade / first) * self._offset
        cmd.q_ref[self._wheels] = q[self._wheels] + self._offset[self._wheels]
        cmd.dq_ref[self._wheels] = dq[self._wheels]
        cmd.tau_ff[:] = tau
        if not self.done and elapsed >= self.plan.duration_s:
            self._end_segment(t)
            self.done = True
            self.events.emit(Event(t, "info", f"motion {self.plan.name} done, least "
                                     f"support margin {1e3 * self.margin_min_m:.0f} mm",
                                     {"motion": self.plan.name,
                                      "support_margin_min_m": self.margin_min_m}))
        return cmd
