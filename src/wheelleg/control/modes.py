"""The table of modes: what each mode is, in one place; the supervisor reads only this.

A row (`ModeSpec`) names the mode and says
- `build`: the factory of its controller, called the first time the mode is used (a
  run that only balances never plans the motion library or tabulates crawling);
- `transitions`: the operator requests it accepts and the mode each leads to, with
  the reason to refuse while its controller is not `done` yet (`Transition.until_done`);
- `refusals`: why it refuses the requests a person would ask about (any other gets
  "no such transition from here"; `safe` is accepted in every mode);
- `handover`: the mode it hands over to by itself once its controller is `done`;
- `needs_imu`: it stands on the IMU, so a silent IMU ends it in the safe mode (its
  controller may say, by a `needs_imu` of its own, that it no longer does); a mode
  that does not goes on, with a warning;
- `attitude`: the torso pitch watched for tipping over, for modes without a fall
  judgement of their own (a controller with `falling()` judges its own), and
  `fall`: how a fall reads in the log;
- `start_poses`: the poses a run may start in this mode from (the scenario schema's
  `robot.initial.mode` and `pose` are read from here); none: no run starts in it;
- `failover`: the mode it returns to when its controller reports a `failure` (a
  stand-up that did not make it kneels again), the reason logged as a warning.

A transition may lead through other modes (`Transition.then`: `stand` from crawling
kneels by the motion library first, then asks for `stand` again once kneeling is done);
the controller of the mode a request finally leads to may refuse it (`accept`).

How to add a mode: docs/modes.md.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np

from wheelleg.control.autonomy import AutonomyConfig
from wheelleg.control.balance import BalanceConfig, BalanceController
from wheelleg.control.ceiling import CeilingConfig
from wheelleg.control.com_height import ComHeightConfig
from wheelleg.control.crawl import CrawlConfig, CrawlController
from wheelleg.control.estimator import Estimator
from wheelleg.control.events import EventSink
from wheelleg.control.joint_hold import JointHold, Passive, SafeDamping
from wheelleg.control.kneel import KneelConfig, KneelController
from wheelleg.control.lqr import LqrWeights
from wheelleg.control.motion_library import motion
from wheelleg.control.motion_plan import MotionConfig
from wheelleg.control.motion_player import MotionPlayer
from wheelleg.control.path_follower import CrawlPath
from wheelleg.control.posture import support_feet
from wheelleg.control.standup import StandupConfig, StandupController
from wheelleg.control.types import Controller, Mode, Request
from wheelleg.models.crawl_kinematics import CRAWL_TORSO_PITCH_RAD
from wheelleg.robot.dynamics import Dynamics
from wheelleg.robot.params import RobotParams


@dataclass(frozen=True)
class ControllerConfigs:
    """The tuning of every controller, one config object each (a scenario's
    `controllers:` mapping, key by key)."""

    balance: BalanceConfig = field(default_factory=BalanceConfig)
    """Balanced moving on two wheels."""
    lqr: LqrWeights = field(default_factory=LqrWeights)
    """Q and R of the balance LQR (8)."""
    com_height: ComHeightConfig = field(default_factory=ComHeightConfig)
    """The balance mode's online identifier of the CoM height."""
    kneel: KneelConfig = field(default_factory=KneelConfig)
    """Kneeling down."""
    crawl: CrawlConfig = field(default_factory=CrawlConfig)
    """Crawling."""
    motion: MotionConfig = field(default_factory=MotionConfig)
    """The motion library (crawl to kneel and back)."""
    standup: StandupConfig = field(default_factory=StandupConfig)
    """Standing recovery from kneeling."""
    autonomy: AutonomyConfig = field(default_factory=AutonomyConfig)
    """Changing mode by itself (a scenario's `autonomy.enabled`)."""
    ceiling: CeilingConfig = field(default_factory=CeilingConfig)
    """The map of the ceiling the autonomy reads."""


@dataclass
class ModeContext:
    """What the factories build a controller from, and the controllers built so far
    (a controller may stand on another's: kneeling down lowers by balancing)."""

    params: RobotParams
    """The nominal robot the controllers model."""
    dynamics: Dynamics
    """The dynamics library, updated by the estimator every cycle."""
    estimator: Estimator
    """The state estimator every controller reads."""
    events: EventSink
    """Where the controllers' events go."""
    configs: ControllerConfigs
    """Each controller's tuning."""
    q_initial: np.ndarray
    """The posture the robot was placed in [rad], (14,)."""
    pose: str
    """Its name (`stand`, `crawl`, ...)."""
    torso_pitch_rad: float
    """Its torso pitch [rad]."""
    crawl_path: CrawlPath | None
    """The operator's path on the map, for the modes that drive; None without one."""
    built: dict[Mode, Controller] = field(default_factory=dict)
    """The controllers built so far, by mode."""

    def controller(self, mode: Mode) -> Controller:
        """The controller of `mode`, built on first use."""
        if mode not in self.built:
            self.built[mode] = MODES[mode].build(self)
        return self.built[mode]


@dataclass(frozen=True)
class Transition:
    """Where a request leads."""

    to: Mode
    until_done: str | None = None
    """Refusal reason while the current mode's controller is not `done` yet; None: the
    request is accepted at any time."""
    then: Request | None = None
    """The request asked again once `to` has handed over and that mode's controller is
    `done`; None: the request ends at `to`."""


@dataclass(frozen=True)
class ModeSpec:
    """One row of the table of modes."""

    build: Callable[[ModeContext], Controller]
    """The controller's factory, called the first time the mode is used."""
    transitions: Mapping[Request, Transition] = field(default_factory=dict)
    """The requests the mode accepts, and where each leads."""
    refusals: Mapping[Request, str] = field(default_factory=dict)
    """Why it refuses the requests a person would ask about."""
    handover: Mode | None = None
    """The mode it hands over to once its controller is `done`; None: it does not."""
    needs_imu: bool = False
    """It stands on the IMU: a silent IMU ends it in the safe mode."""
    attitude: Callable[[ModeContext], float] | None = None
    """Nominal torso pitch [rad] watched for tipping over; None: not watched."""
    fall: str | None = None
    """How the log names a fall; None: '<mode> failed'."""
    start_poses: tuple[str, ...] = ()
    """Poses a run may start in this mode from; (): no run starts in it."""
    failover: Mode | None = None
    """The mode it returns to when its controller reports a `failure`; None: it has none."""


ANY_POSE = ("stand", "squat", "crawl", "kneel")
"""Every pose a robot can be placed in (the scenario schema's `Pose`)."""
NOTHING_TO_STAND_FROM = {Request.STAND: "nothing to stand from (stand needs kneeling or crawling)"}
"""Why the modes that are no posture of their own refuse `stand`."""


def _mid_motion(mode: Mode) -> dict[Request, str]:
    """A motion under way refuses every request but `safe` (accepted in every mode)."""
    return {r: f"mid-motion: {mode.value} is under way" for r in Request if r is not Request.SAFE}


MODES: dict[Mode, ModeSpec] = {
    Mode.PASSIVE: ModeSpec(build=lambda c: Passive(), refusals=NOTHING_TO_STAND_FROM,
                           start_poses=ANY_POSE),
    Mode.HOLD: ModeSpec(
        build=lambda c: JointHold(c.q_initial, c.params,
                                  support=(support_feet(c.pose, c.params), c.torso_pitch_rad),
                                  dynamics=c.dynamics),
        refusals=NOTHING_TO_STAND_FROM, attitude=lambda c: c.torso_pitch_rad,
        start_poses=ANY_POSE),
    Mode.BALANCE: ModeSpec(
        build=lambda c: BalanceController(c.estimator, c.configs.balance, events=c.events,
                                          weights=c.configs.lqr,
                                          com_height=c.configs.com_height,
                                          path=c.crawl_path),
        transitions={Request.KNEEL: Transition(Mode.KNEEL)},
        refusals={Request.STAND: "already balancing", Request.CRAWL: "kneel first"},
        needs_imu=True, fall="fall detected", start_poses=("stand", "squat")),
    Mode.CRAWL: ModeSpec(
        build=lambda c: CrawlController(c.estimator, c.crawl_path, c.events, c.configs.crawl),
        transitions={**{r: Transition(Mode.CRAWL_TO_KNEEL)
                        for r in (Request.CRAWL_TO_KNEEL, Request.KNEEL)},
                     Request.STAND: Transition(Mode.CRAWL_TO_KNEEL, then=Request.STAND)},
        attitude=lambda c: CRAWL_TORSO_PITCH_RAD, start_poses=("crawl",)),
    Mode.KNEEL: ModeSpec(
        build=lambda c: KneelController(c.estimator, c.controller(Mode.BALANCE),
                                        c.configs.kneel, events=c.events),
        transitions={**{r: Transition(Mode.KNEEL_TO_CRAWL, until_done="still kneeling down")
                        for r in (Request.KNEEL_TO_CRAWL, Request.CRAWL)},
                     Request.STAND: Transition(Mode.STANDUP, until_done="still kneeling down")},
        needs_imu=True, start_poses=("kneel",)),
    Mode.CRAWL_TO_KNEEL: ModeSpec(
        build=lambda c: MotionPlayer(motion("crawl_to_kneel", c.params, c.configs.motion),
                                     c.estimator, c.events, c.configs.motion),
        refusals=_mid_motion(Mode.CRAWL_TO_KNEEL), handover=Mode.KNEEL),
    Mode.KNEEL_TO_CRAWL: ModeSpec(
        build=lambda c: MotionPlayer(motion("kneel_to_crawl", c.params, c.configs.motion),
                                     c.estimator, c.events, c.configs.motion),
        refusals=_mid_motion(Mode.KNEEL_TO_CRAWL), handover=Mode.CRAWL),
    Mode.STANDUP: ModeSpec(
        build=lambda c: StandupController(c.estimator, c.controller(Mode.BALANCE),
                                          c.configs.standup, events=c.events),
        refusals=_mid_motion(Mode.STANDUP), handover=Mode.BALANCE, needs_imu=True,
        fall="fall detected", failover=Mode.KNEEL),
    Mode.SAFE: ModeSpec(build=lambda c: SafeDamping(c.params), refusals=NOTHING_TO_STAND_FROM),
}
"""The modes the supervisor runs, by name."""
