"""The controllers a scenario runs with: its supervisor, in its start mode and pose.

Built the same way for a run (`eval/runner.py`) and for its replay (`eval/replay.py`),
so that a replay drives exactly the supervisor the run had; no simulator is loaded.
"""

from __future__ import annotations

from math import radians

import numpy as np

from wheelleg.control.autonomy import Autonomy
from wheelleg.control.estimator import EstimatorConfig
from wheelleg.control.events import EventSink
from wheelleg.control.pose import Pose2D
from wheelleg.control.posture import initial_posture
from wheelleg.control.supervisor import Supervisor
from wheelleg.control.types import Mode
from wheelleg.planning.crawl_path import crawl_path
from wheelleg.robot.dynamics import Dynamics
from wheelleg.scenarios.controllers import configs
from wheelleg.scenarios.schema import Scenario


def start_posture(scenario: Scenario) -> tuple[np.ndarray, float]:
    """The joint angles [rad] and torso pitch [rad] the scenario's robot starts in."""
    init = scenario.robot.initial
    return initial_posture(init.pose, Dynamics(), init.com_height_m, init.torso_height_m)


def supervisor(scenario: Scenario, events: EventSink,
               start: tuple[np.ndarray, float] | None = None) -> Supervisor:
    """The supervisor of `scenario` (`start`: its `start_posture`, computed when None),
    in its start mode and pose, with its tuning, its crawl path, where it starts on the
    map, the bus's command latency and, when the scenario says so, the autonomy reading
    its rangefinders: all that the controllers know of the scenario."""
    q0, pitch0 = start_posture(scenario) if start is None else start
    init = scenario.robot.initial
    tuning = configs(scenario.controllers)
    out = Supervisor(Mode(init.mode), init.pose, q0, pitch0, crawl_path=crawl_path(scenario),
                     events=events, configs=tuning,
                     start=Pose2D(init.x_m, init.y_m, radians(init.yaw_deg)),
                     estimator=EstimatorConfig(
                         command_latency_s=scenario.sensors.command_latency_ms * 1e-3))
    if scenario.autonomy.enabled:
        out.autonomy = Autonomy(scenario.sensors.mounts(), out.dynamics, events,
                                tuning.autonomy, tuning.ceiling)
    return out
