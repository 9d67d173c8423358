"""The physics engines a scenario can run on, and the simulated robot of each.

`mujoco` (the default, `sim.simulation.Simulation`) and `pybullet`
(`sim.pybullet_backend.PybulletSimulation`, needs the `[pybullet]` extra) implement the
robot interface alike, each with its ground truth behind `truth()`.
"""

from __future__ import annotations

import importlib.util
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # kept light: the command line reads ENGINES to build its options
    from wheelleg.control.events import EventSink
    from wheelleg.interface import Robot
    from wheelleg.scenarios.schema import Scenario

ENGINES = ("mujoco", "pybullet")
"""The engines, the default first."""


def engine_problem(engine: str, scenario: Scenario) -> str | None:
    """Why `scenario` cannot run on `engine` (one line, naming the option or the
    scenario's key), or None when it can."""
    if engine not in ENGINES:
        return f"--engine: {engine!r} is not one of {', '.join(ENGINES)}"
    if engine == "pybullet":
        if importlib.util.find_spec("pybullet") is None:
            return ("--engine pybullet: needs the pybullet package "
                    "(pip install 'wheelleg[pybullet]')")
        from wheelleg.sim.pybullet_backend import check_scenario

        reason = check_scenario(scenario)
        if reason is not None:
            return f"{scenario.source or scenario.name}: {reason}"
    return None


def make_robot(engine: str, scenario: Scenario, seed: int | None = None,
               events: EventSink | None = None) -> Robot:
    """The simulated robot of `scenario` on `engine`, not yet placed (both have
    `place(q, pitch, x, y, yaw)` and `truth()`)."""
    problem = engine_problem(engine, scenario)
    if problem is not None:
        raise ValueError(problem)
    if engine == "pybullet":
        from wheelleg.sim.pybullet_backend import PybulletSimulation

        return PybulletSimulation(scenario, seed, events=events)
    from wheelleg.sim.simulation import Simulation

    return Simulation(scenario, seed, events=events)
