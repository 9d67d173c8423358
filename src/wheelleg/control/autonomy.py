"""Autonomy: the robot changes mode by itself for the ceiling it sees ahead.

The operator gives only the way: a speed and a turn (or a path for crawling). This
policy, asked by the supervisor every cycle
(`wheelleg.control.supervisor.Supervisor.autonomy`), turns that into what the
supervisor carries out: it caps the speed, sets the crawling torso height, and issues
the same mode requests an operator would. It is one mode-independent object, not a
mode: it decides which posture the way ahead needs (balanced, crawling, or none: a
stop) from the ceiling map (`control/ceiling.py`), and issues the next request of the
shortest way the table of modes offers toward it from the current mode
(`wheelleg.control.supervisor.Supervisor.way_to`: balance -> kneel -> crawl before a low
ceiling; crawl -> kneel -> standup -> balance once the ceiling is high again behind and
ahead). Where the table offers no way back to balancing, the crawling robot crawls on
under a high ceiling, and says why. A request of its own that the supervisor refuses,
or a stand-up that fails (the stand-up's fail-over kneels again), ends the autonomy's
mode changes: the robot stays where it is, stopped, in a statically stable posture
(kneeling or crawling), and the event says why; the operator's own requests still
apply. Speaking the operator's language keeps every check of the supervisor in force
(the transitions of the table, refusals with their reasons, the reach of heights), and
lets the same policy sit behind a keyboard or a script.

What it decides, and why, goes to the events (kind 'autonomy', with what it measured).

Distances are along the way the axle has travelled (`s`, from the wheels' rolling as
the estimator has it), the ceiling map's frame; the robot's own extent ahead of its
axle comes from its kinematics (`control/extent.py`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from math import inf, sqrt
from typing import TYPE_CHECKING

from wheelleg.control.ceiling import CeilingConfig, CeilingMap, Overhang
from wheelleg.control.estimator import IDX
from wheelleg.control.events import Event, EventSink
from wheelleg.control.extent import RobotExtent
from wheelleg.control.posture import (
    DEFAULT_COM_HEIGHT_M,
    DEFAULT_TORSO_HEIGHT_M,
    balanced_stance,
    pitch_quat,
)
from wheelleg.control.types import Mode, Observation, OperatorCommand, Request
from wheelleg.models.crawl_kinematics import CRAWL_TORSO_PITCH_RAD, crawl_posture, reach
from wheelleg.robot.dynamics import Dynamics
from wheelleg.robot.rangefinders import RangefinderMount, with_housings
from wheelleg.robot.tree import build_tree

if TYPE_CHECKING:
    from wheelleg.control.supervisor import Supervisor

BALANCED, CRAWLING, STOPPED = "balanced", "crawling", "stopped"
"""The postures the way can need."""

TARGET: dict[str, Mode] = {BALANCED: Mode.BALANCE, CRAWLING: Mode.CRAWL}
"""The mode each posture is driven in; the requests that lead there are the table of
modes' (`wheelleg.control.supervisor.Supervisor.way_to`)."""


@dataclass(frozen=True)
class AutonomyConfig:
    """Tuning of the autonomy (assumed values, each with its reason)."""

    balance_margin_m: float = 0.15
    """Room over the standing robot's top that a ceiling must leave for it to drive under
    balanced [m] (the balancing robot sways a few centimetres, the head more)."""
    crawl_margin_m: float = 0.03
    """Room kept between the crawling robot's top and the measured underside [m]: the
    underside is measured to about 1 cm (a column's mean of readings of 15 mm noise),
    the torso height is held to a few millimetres."""
    impassable_margin_m: float = 0.03
    """A surface found this far below the lowest clearance crawling needs makes the
    passage too low, even before its underside is measured from below [m]: it is only
    a bound from above, two rows of the map below the limit."""
    ready_gap_m: float = 0.5
    """How far before a ceiling's front the crawling robot's foremost point is planned
    to be when crawling begins [m]: 0.3 m is asked for, the rest is the scatter of the
    kneel's landing and of the map."""
    kneel_slide_m: float = 0.12
    """How far kneeling down rolls the axle forward [m] (0.09 m measured in `mission`)."""
    stop_gap_m: float = 0.4
    """Room left before a passage too low to pass when the robot stops in front of it [m]."""
    decel_mps2: float = 0.4
    """Deceleration of the approach to a stopping point [m/s^2] (the balance controller
    takes 1.5; this leaves its lag room)."""
    approach_gain_per_s: float = 0.7
    """Near a stopping point the speed is this times the distance left [1/s]: the
    balance controller's speed reference lags some 0.4 s (its three 0.12 s smoothing
    lags), and a faster approach rings around the point."""
    crawl_speed_mps: float = 0.3
    """Fastest crawling speed the autonomy allows [m/s] (the mission's)."""
    reverse_speed_mps: float = 0.2
    """Fastest backing up, balanced, to a stopping point overshot [m/s]."""
    lookahead_m: float = 1.0
    """How far ahead of its foremost point the crawling robot sets its height for [m]:
    lowering 0.1 m at 0.05 m/s takes 2 s, 0.6 m at full speed."""
    entry_gap_m: float = 0.05
    """The crawling robot stops this short of a ceiling it does not fit under yet, or
    whose underside is not measured yet [m]."""
    stand_horizon_m: float = 3.0
    """A low ceiling this close ahead of the crawling robot keeps it crawling [m]:
    standing up and kneeling again takes some 40 s, crawling 3 m 10 s."""
    rear_clearance_m: float = 0.8
    """How far behind the crawling robot's axle the ceiling must be high before it kneels
    to stand up [m]: kneeling, its hindmost point is 0.43 m behind the axle, and in the
    stand-up the head swings back over the axle to 0.49 m behind where the stand-up
    began (0.62 m behind the axle as it rolls forward: measured in `mission_auto`, where
    0.3 m let the head touch the passage's roof); the rest is room for the scatter."""
    sight_m: float = 6.0
    """How far ahead of the axle the map is read [m] (the rangefinder reads to 4.1 m)."""
    settle_s: float = 0.5
    """Time to stand still before a mode change [s]."""
    still_mps: float = 0.03
    """Under this speed the robot stands still [m/s]."""
    at_point_m: float = 0.1
    """Within this of a stopping point the robot is there [m]."""
    height_tol_m: float = 0.005
    """A torso height within this of its target is reached [m]."""


@dataclass(frozen=True)
class Outlook:
    """What the way ahead needs, from one reading of the map."""

    posture: str
    """BALANCED, CRAWLING or STOPPED."""
    kind: str
    """What decided it, in a word or two (the log says when it changes)."""
    reason: str
    """Why, with the figures, for the log."""
    obstacle: Overhang | None = None
    """The lowest thing that decides it, None: nothing."""
    torso_height_m: float | None = None
    """The crawling torso height for the way ahead [m], CRAWLING only."""
    limit_s_m: float = inf
    """How far along the way the foremost point may go now [m]."""


class Autonomy:
    """The policy of `wheelleg.control.supervisor.Supervisor.autonomy`:
    `step(observation, command, supervisor)`."""

    def __init__(self, mounts: tuple[RangefinderMount, ...], dynamics: Dynamics,
                 events: EventSink, config: AutonomyConfig | None = None,
                 ceiling: CeilingConfig | None = None) -> None:
        if not mounts:
            raise ValueError("autonomy needs a rangefinder")
        self.config = config or AutonomyConfig()
        self.events = events
        self.dyn = dynamics
        self.map = CeilingMap(mounts, dynamics, ceiling)
        tree = with_housings(build_tree(dynamics.params), mounts)
        self.extent = RobotExtent(dynamics, tree)
        self._measure_postures(tree)
        self.s_m = 0.0
        """Distance the axle has travelled along the way [m]."""
        self.outlook = Outlook(BALANCED, "unseen", "nothing seen yet")
        self._t: float | None = None
        self._still_since: float | None = None
        self._said: tuple | None = None
        self._looked_in: Mode | None = None
        self._mode: Mode | None = None
        self._refusal_seen: tuple | None = None
        self.halted: str | None = None
        """Why the autonomy stopped changing mode (a request of its refused, a stand-up
        failed); None: it goes on."""

    def _measure_postures(self, tree) -> None:
        """The extents of the postures the policy plans with, from the nominal robot's
        kinematics on a dynamics library of its own."""
        params = self.dyn.params
        dyn = Dynamics(params)
        extent = RobotExtent(dyn, tree)
        dyn.update(pitch_quat(0.0), balanced_stance(DEFAULT_COM_HEIGHT_M["stand"], dyn))
        extent.update()
        self.standing_top_m = extent.top_m
        """The standing robot's highest point [m]."""
        self.h_min_m, self.h_max_m = reach(params)
        dyn.update(pitch_quat(CRAWL_TORSO_PITCH_RAD),
                   crawl_posture(DEFAULT_TORSO_HEIGHT_M, params).q_rad)
        extent.update()
        self.crawl_front_m = extent.front_m
        """How far the crawling robot reaches ahead of its axle [m]."""
        self.crawl_top_m = extent.top_m - DEFAULT_TORSO_HEIGHT_M
        """How far the crawling robot's top is above its torso height [m]."""
        self.crawl_clearance_m = self.h_min_m + self.crawl_top_m + self.config.crawl_margin_m
        """The lowest ceiling the robot crawls under [m]."""

    # -- the cycle --------------------------------------------------------------------

    def step(self, observation: Observation, command: OperatorCommand,
             supervisor: Supervisor) -> OperatorCommand:
        t = observation.time_s
        self._watch_outcomes(t, supervisor)
        v = float(supervisor.estimator.x[IDX["v_mps"]])
        if self._t is not None:
            self.s_m += v * (t - self._t)
        self._t = t
        if abs(v) > self.config.still_mps:
            self._still_since = None
        elif self._still_since is None:
            self._still_since = t
        # A new scan, or a new mode (what the way needs is read per mode), is a new look.
        if self.map.update(observation, supervisor.estimator.quat, self.s_m,
                           self.front_s_m) or \
                supervisor.mode is not self._looked_in:
            self._looked_in = supervisor.mode
            self.extent.update()
            self.outlook = self._look(supervisor)
            self._say(t, self.outlook)
        return self._act(t, command, supervisor)

    def _watch_outcomes(self, t: float, supervisor: Supervisor) -> None:
        """Halt on a request of the autonomy's refused, or a stand-up that failed (the
        stand-up mode's fail-over: back to kneeling)."""
        refused = supervisor.refused
        if refused is not None and refused is not self._refusal_seen:
            self._refusal_seen = refused
            _, request, why, by = refused
            if by == "autonomy":
                self._halt(t, f"{request.value} refused: {why}", supervisor)
        if self._mode is Mode.STANDUP and supervisor.mode is Mode.KNEEL:
            self._halt(t, "the stand-up failed and knelt again", supervisor)
        self._mode = supervisor.mode

    def _halt(self, t: float, why: str, supervisor: Supervisor) -> None:
        if self.halted is None:
            self.halted = why
            self.events.emit(Event(t, "autonomy", f"no more mode changes: {why}; staying "
                                   f"{supervisor.mode.value}, stopped",
                                   {"halted": why, "mode": supervisor.mode.value}))

    @property
    def front_s_m(self) -> float:
        """Where the robot's foremost point is along the way [m]."""
        return self.s_m + self.extent.front_m

    def _look(self, supervisor: Supervisor) -> Outlook:
        c = self.config
        s, front = self.s_m, self.front_s_m
        mode = supervisor.mode
        if mode is Mode.BALANCE:
            # Anything lower than the balancing robot needs, as far as it can see.
            over = self.map.overhang(s, s + c.sight_m, self.extent.top_m + c.balance_margin_m)
            if over is None:
                return Outlook(BALANCED, "clear", "nothing low ahead")
            return self._low_ahead(over)
        stand = self.standing_top_m + c.balance_margin_m
        over = self.map.overhang(s - c.rear_clearance_m, front + c.stand_horizon_m, stand)
        if over is None:
            clear = (f"nothing lower than {stand:.2f} m from {c.rear_clearance_m:g} m "
                     f"behind the axle to {c.stand_horizon_m:g} m ahead")
            if supervisor.way_to(Mode.BALANCE) is not None:
                return Outlook(BALANCED, "clear", clear)
            # No way back up from here (no stand-up in the table): crawl on.
            way = self._crawl_way(None)
            why = supervisor.refusal(Request.STAND) or "no way to balance from here"
            return replace(way, kind="clear, crawling on",
                           reason=f"{clear}, but standing up is refused ({why}); {way.reason}")
        if mode is not Mode.CRAWL:
            return self._low_ahead(over)
        return self._crawl_way(over)

    def _too_low(self, over: Overhang) -> bool:
        limit = self.crawl_clearance_m
        return over.underside_m < limit or over.upper_m < limit - self.config.impassable_margin_m

    def _low_ahead(self, over: Overhang) -> Outlook:
        """The way for a robot not crawling yet: stop before a passage too low, else crawl
        under it (its underside is measured once crawling)."""
        c = self.config
        passage = self.map.overhang(over.s_m, over.s_m + c.lookahead_m, inf)
        if passage is not None and self._too_low(passage):
            return Outlook(STOPPED, "too low", self._too_low_reason(passage), passage,
                           limit_s_m=passage.s_m - c.stop_gap_m)
        return Outlook(CRAWLING, "low ahead", f"a ceiling at most {over.upper_m:.2f} m high, "
                                              "too low to pass balanced", over)

    def _too_low_reason(self, over: Overhang) -> str:
        if over.underside_m < self.crawl_clearance_m:
            return (f"passage too low: its underside is {over.underside_m:.3f} m, crawling "
                    f"needs {self.crawl_clearance_m:.3f} m")
        return (f"passage too low: something at most {over.upper_m:.2f} m high, crawling "
                f"needs {self.crawl_clearance_m:.3f} m")

    def _crawl_way(self, over: Overhang | None) -> Outlook:
        """The crawling robot's way: the torso height for the ceiling over it and ahead,
        and how far it may go."""
        c = self.config
        s, front = self.s_m, self.front_s_m
        ahead = front + c.lookahead_m
        blocked = self.map.overhang(s, ahead, self.crawl_clearance_m - c.impassable_margin_m)
        if blocked is not None:
            passage = self.map.overhang(blocked.s_m, ahead, inf)
            return Outlook(STOPPED, "too low", self._too_low_reason(passage), passage,
                           limit_s_m=blocked.s_m - c.stop_gap_m)
        preferred = DEFAULT_TORSO_HEIGHT_M
        fits = self.map.overhang(s, ahead, preferred + self.crawl_top_m + c.crawl_margin_m)
        if fits is None:
            return Outlook(CRAWLING, "crawl height", f"nothing lower than "
                           f"{preferred + self.crawl_top_m:.2f} m over the next "
                           f"{c.lookahead_m:g} m", over, torso_height_m=preferred)
        if self._too_low(fits):
            return Outlook(STOPPED, "too low", self._too_low_reason(fits), fits,
                           limit_s_m=fits.s_m - c.stop_gap_m)
        limit = fits.unseen_s_m - c.entry_gap_m
        height = preferred
        if fits.underside_m < inf:
            height = min(preferred, fits.underside_m - self.crawl_top_m - c.crawl_margin_m)
        return Outlook(CRAWLING, "crawl height", f"the ceiling's underside measured at "
                       f"{fits.underside_m:.3f} m", fits,
                       torso_height_m=max(height, self.h_min_m), limit_s_m=limit)

    def _measured(self) -> dict:
        """What the current outlook stands on, for the log."""
        o = self.outlook
        data = {"posture": o.posture, "axle_s_m": round(self.s_m, 3),
                "front_s_m": round(self.front_s_m, 3)}
        if o.obstacle is not None:
            data.update({"ahead_m": round(o.obstacle.s_m - self.front_s_m, 3),
                         "clearance_upper_m": round(o.obstacle.upper_m, 3),
                         "underside_m": None if o.obstacle.underside_m == inf
                         else round(o.obstacle.underside_m, 3)})
        if o.torso_height_m is not None:
            data["torso_height_m"] = round(o.torso_height_m, 3)
        return data

    def _say(self, t: float, outlook: Outlook) -> None:
        """Log a change of what the way needs (or of the torso height it needs by a
        centimetre), with what was measured."""
        height = None if outlook.torso_height_m is None else round(outlook.torso_height_m, 2)
        key = (outlook.posture, outlook.kind, height)
        if key == self._said:
            return
        self._said = key
        self.events.emit(Event(t, "autonomy", f"the way needs {outlook.posture}: "
                               f"{outlook.reason}", self._measured()))

    # -- acting on it -----------------------------------------------------------------

    def _approach(self, gap_m: float, top_mps: float, back_mps: float = 0.0) -> float:
        """Speed [m/s] toward a point `gap_m` [m] ahead (behind when negative): no faster
        than stopping there at `decel_mps2` allows."""
        c = self.config
        v = min(sqrt(2.0 * c.decel_mps2 * abs(gap_m)), c.approach_gain_per_s * abs(gap_m))
        return min(v, top_mps) if gap_m >= 0.0 else -min(v, back_mps)

    def _act(self, t: float, command: OperatorCommand, supervisor: Supervisor) -> OperatorCommand:
        c, o = self.config, self.outlook
        mode = supervisor.mode
        out = replace(command)  # the operator's, its requests too, as the base
        cruise = max(command.v_mps, 0.0)
        if self.halted is not None:
            out.v_mps, out.yaw_rate_radps, out.speed_limit_mps = 0.0, 0.0, 0.0
            return out
        if mode is Mode.BALANCE:
            if o.posture == BALANCED:
                return out
            if o.posture == CRAWLING:
                target = (o.obstacle.s_m - self.crawl_front_m - c.kneel_slide_m - c.ready_gap_m)
            else:
                target = o.limit_s_m - self.extent.front_m
            out.v_mps = self._approach(target - self.s_m, cruise, c.reverse_speed_mps)
            out.yaw_rate_radps = 0.0 if abs(out.v_mps) < c.still_mps else out.yaw_rate_radps
            if o.posture == CRAWLING and abs(target - self.s_m) < c.at_point_m:
                self._toward(t, CRAWLING, out, supervisor)
            return out
        if mode is Mode.CRAWL:
            if o.torso_height_m is not None:
                out.torso_height_m = o.torso_height_m
            if o.posture == BALANCED:
                out.v_mps, out.speed_limit_mps = 0.0, 0.0
                self._toward(t, BALANCED, out, supervisor)
                return out
            limit = o.limit_s_m
            height = supervisor.controller(Mode.CRAWL).height_m
            if o.posture == CRAWLING and height > o.torso_height_m + c.height_tol_m \
                    and o.obstacle is not None:
                limit = min(limit, o.obstacle.s_m - c.entry_gap_m)
            top = min(cruise, c.crawl_speed_mps) if o.posture == CRAWLING else c.crawl_speed_mps
            out.speed_limit_mps = max(self._approach(limit - self.front_s_m, top), 0.0)
            out.v_mps = min(cruise, out.speed_limit_mps)
            out.yaw_rate_radps = command.yaw_rate_radps if out.v_mps > c.still_mps else 0.0
            return out
        # Kneeling, a transition, or a mode of its own (safe, hold): stand still; from
        # kneeling, go on toward what the way needs.
        out.v_mps, out.yaw_rate_radps, out.speed_limit_mps = 0.0, 0.0, 0.0
        if mode is Mode.KNEEL and o.posture != STOPPED:
            self._toward(t, o.posture, out, supervisor)
        return out

    def _toward(self, t: float, posture: str, out: OperatorCommand,
                supervisor: Supervisor) -> None:
        """Issue the next request of the table's way toward `posture`, once the robot
        has stood still `settle_s` and its mode is ready for it (a hand-over next: wait
        for it)."""
        still = self._still_since is not None and t - self._still_since >= self.config.settle_s
        way = supervisor.way_to(TARGET[posture])
        if not (still and supervisor.ready and way and way[0] is not None):
            return
        request = way[0]
        out.request, out.requested_by = request, "autonomy"
        self._still_since = None
        self.events.emit(Event(t, "autonomy", f"{request.value}: toward {posture}, "
                               f"{self.outlook.reason}",
                               {"request": request.value, **self._measured()}))
