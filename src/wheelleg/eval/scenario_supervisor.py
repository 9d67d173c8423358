"""The controllers a scenario runs with: its supervisor, in its start mode and pose.

Built the same way for a run (`eval/runner.py`) and for its replay (`eval/replay.py`),
so that a replay drives exactly the supervisor the run had; no simulator is loaded.
"""

from __future__ import annotations

import numpy as np

from wheelleg.control.events import EventSink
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
    in its start mode and pose, with its tuning and its crawl path: all that the
    controllers know of the scenario."""
    q0, pitch0 = start_posture(scenario) if start is None else start
    init = scenario.robot.initial
    return Supervisor(Mode(init.mode), init.pose, q0, pitch0, crawl_path=crawl_path(scenario),
                      events=events, configs=configs(scenario.controllers))
