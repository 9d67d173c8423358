"""The environments' tasks: the scenario an episode runs, how its operator commands are
drawn, and its reward. Termination is the environment's own (a fall, judged on ground
truth), the same for every task. docs/gym.md states each reward."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from math import exp

import numpy as np

from wheelleg.control.types import OperatorCommand
from wheelleg.scenarios.geometry import exit_pose, polyline_distance, tunnel_polyline
from wheelleg.scenarios.loader import load_scenario
from wheelleg.scenarios.schema import Scenario


class Task(ABC):
    """What an environment asks of the robot."""

    name: str
    """The task's name (the `task` argument of `WheellegEnv`)."""

    @abstractmethod
    def scenario(self) -> Scenario:
        """The scenario every episode starts from."""

    def episode(self, base: Scenario, rng: np.random.Generator) -> Scenario:
        """The episode's scenario drawn from `base` with `rng` (default: `base`)."""
        return base

    def begin(self, scenario: Scenario, state: dict[str, float]) -> None:  # noqa: B027
        """Set up for an episode of `scenario` that starts in the true `state` (an
        optional hook)."""

    @abstractmethod
    def reward(self, state: dict[str, float], command: OperatorCommand,
               dt_s: float) -> dict[str, float]:
        """The reward's terms for one control cycle of `dt_s` [s] that ended in the true
        `state` (`Truth.now`) under the operator's `command`; the reward is their sum."""


def _kernel(error: float, sigma: float) -> float:
    """exp(-(error / sigma)^2): 1 on target, 0.37 at one sigma off."""
    return exp(-((error / sigma) ** 2))


@dataclass(frozen=True)
class BalanceCommands:
    """How a balance episode's operator commands are drawn: standing still at first,
    then a new speed and yaw rate, each uniform within its bound, every segment."""

    hold_s: float = 2.0
    """Standing still before the first drawn command [s]."""
    segment_s: float = 4.5
    """Each drawn command holds this long [s]."""
    ramp_s: float = 1.0
    """Each change is ramped over this time [s] (the operator's ramp)."""
    v_max_mps: float = 1.0
    """Speeds are drawn in [-v_max, v_max] [m/s]: half the robot's top speed (Fig. 12)."""
    yaw_rate_max_radps: float = 0.5
    """Yaw rates are drawn in [-max, max] [rad/s]."""


@dataclass(frozen=True)
class BalanceReward:
    """The balance reward per control cycle: dt (w_v k(e_v / sigma_v) + w_yaw k(e_yaw /
    sigma_yaw) + w_tilt k(theta / sigma_tilt)), k(x) = exp(-x^2), the weights summing to
    1, so an episode's return is at most its duration in seconds."""

    v_sigma_mps: float = 0.25
    """Speed error at which its term falls to 1/e [m/s]."""
    yaw_rate_sigma_radps: float = 0.5
    """Yaw-rate error at which its term falls to 1/e [rad/s]."""
    tilt_sigma_rad: float = 0.1
    """CoM tilt from the wheel axle's vertical at which its term falls to 1/e [rad]."""
    v_weight: float = 0.4
    """Weight of speed tracking [-]."""
    yaw_rate_weight: float = 0.3
    """Weight of yaw-rate tracking [-]."""
    tilt_weight: float = 0.3
    """Weight of staying upright [-]."""


BALANCE_SCENARIO = {
    "description": "wheelleg/Balance-v0: balance on two wheels at 0.72 m, following drawn "
                   "speed and yaw-rate commands",
    "duration_s": 20.0,
    "robot": {"initial": {"mode": "balance", "pose": "stand", "com_height_m": 0.72}},
}
"""The balance task's scenario, before its commands are drawn."""


class BalanceTask(Task):
    """Balance on two wheels and follow the operator's speed and yaw rate
    (`wheelleg/Balance-v0`); 20 s episodes."""

    name = "balance"

    def __init__(self, commands: BalanceCommands | None = None,
                 weights: BalanceReward | None = None) -> None:
        self.commands = commands or BalanceCommands()
        self.weights = weights or BalanceReward()

    def scenario(self) -> Scenario:
        return Scenario.model_validate({"name": "balance_env", **BALANCE_SCENARIO})

    def episode(self, base: Scenario, rng: np.random.Generator) -> Scenario:
        c = self.commands
        entries = []
        for t in np.arange(c.hold_s, base.duration_s - c.ramp_s, c.segment_s):
            entries.append({"t_s": float(t), "ramp_s": c.ramp_s,
                            "v_mps": float(rng.uniform(-c.v_max_mps, c.v_max_mps)),
                            "yaw_rate_radps": float(rng.uniform(-c.yaw_rate_max_radps,
                                                                c.yaw_rate_max_radps))})
        data = base.model_dump()
        data["operator"]["timeline"] = entries
        return Scenario.model_validate(data)

    def reward(self, state: dict[str, float], command: OperatorCommand,
               dt_s: float) -> dict[str, float]:
        w = self.weights
        return {
            "speed": dt_s * w.v_weight * _kernel(state["v_mps"] - command.v_mps,
                                                 w.v_sigma_mps),
            "yaw_rate": dt_s * w.yaw_rate_weight * _kernel(
                state["yaw_rate_radps"] - command.yaw_rate_radps, w.yaw_rate_sigma_radps),
            "upright": dt_s * w.tilt_weight * _kernel(state["theta_rad"], w.tilt_sigma_rad),
        }


@dataclass(frozen=True)
class CrawlReward:
    """The tunnel reward per control cycle: the body CoM's progress along the course
    [m], less `contact_per_s` dt for each cycle in which the robot touches the tunnel or
    anything with its torso, head or limbs."""

    run_out_m: float = 1.0
    """The course goes on this far past the tunnel's exit [m]: progress counts until the
    crawling robot's body is out."""
    contact_per_s: float = 1.0
    """Penalty per second of contact [1/s]: a second of rubbing the wall costs as much
    as a metre of progress gains."""


class CrawlTunnelTask(Task):
    """Crawl through the tunnel of Experiment 5.2 (`wheelleg/CrawlTunnel-v0`): the
    built-in `crawl_tunnel`, 0.60 x 0.80 m with a 90 deg curve of 2.5 m radius; 32 s
    episodes. The course is the robot's start, then the tunnel's centreline."""

    name = "crawl_tunnel"

    def __init__(self, weights: CrawlReward | None = None) -> None:
        self.weights = weights or CrawlReward()
        self._course = np.zeros((0, 2))
        self._progress_m = 0.0

    def scenario(self) -> Scenario:
        return load_scenario("crawl_tunnel")

    def begin(self, scenario: Scenario, state: dict[str, float]) -> None:
        init, tunnel = scenario.robot.initial, scenario.world.tunnels[0]
        end = exit_pose(tunnel).advance(self.weights.run_out_m)
        self._course = np.vstack(((init.x_m, init.y_m), tunnel_polyline(tunnel),
                                  (end.x, end.y)))
        self._progress_m = self.progress_m(state)

    def progress_m(self, state: dict[str, float]) -> float:
        """Arc length [m] along the course of the point nearest to the body CoM."""
        xy = np.array([[state["com_world_x_m"], state["com_world_y_m"]]])
        return float(polyline_distance(self._course, xy)[1][0])

    def reward(self, state: dict[str, float], command: OperatorCommand,
               dt_s: float) -> dict[str, float]:
        s = self.progress_m(state)
        gained, self._progress_m = s - self._progress_m, s
        touching = state["contacts_tunnel"] > 0 or state["contacts_body"] > 0
        return {"progress": gained,
                "contact": -self.weights.contact_per_s * dt_s if touching else 0.0}


TASKS: dict[str, type[Task]] = {"balance": BalanceTask, "crawl_tunnel": CrawlTunnelTask}
"""The built-in tasks by name."""
