"""The Gymnasium environment: the simulated robot stepped through its robot interface.

Each episode is a scenario (the task's, its commands and, with `randomize`, its model
errors, sensor imperfections and pushes drawn from the episode's generator) built into
the run loop's pieces by `eval.runner.prepare`: the simulation placed in its starting
pose, the operator's timeline, and the supervisor, which this environment does not run
but hands to `BaselinePolicy`. A step applies the action (a `Command`) for
`action_repeat` control cycles, in the run loop's order (apply, step, observe, the
operator's command), so that the baseline through the environment is exactly the run
loop of `wheelleg run`. Reward and termination are judged on ground truth
(`Truth.now`), never on the observation. docs/gym.md documents all of it.
"""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from wheelleg.control.events import Event, EventList
from wheelleg.control.types import Controller, OperatorCommand
from wheelleg.envs.layout import (
    SETPOINTS,
    action_bounds,
    command_from_action,
    flatten_observation,
    observation_layout,
)
from wheelleg.envs.tasks import TASKS, Task
from wheelleg.eval.campaign import RandomizationSpec, default_spec, draw_scenario, load_spec
from wheelleg.eval.metrics import FALL_BASE_HEIGHT_M
from wheelleg.eval.runner import prepare
from wheelleg.interface import RobotStopped
from wheelleg.scenarios.schema import Scenario
from wheelleg.sim.simulation import Simulation


def fall(state: dict[str, float]) -> str | None:
    """Why the true `state` is a fall (the evaluation's rule, `eval.metrics.fall_time`,
    for tasks without kneeling), None when it is not."""
    if state["contacts_floor_hit"] > 0:
        return "the torso, head or a limb touches the floor"
    if state["base_z_m"] < FALL_BASE_HEIGHT_M:
        return f"the hips sank below {FALL_BASE_HEIGHT_M} m"
    if state["contacts_knee"] > 0:
        return "a knee touches the ground"
    return None


def _check_operator(scenario: Scenario) -> None:
    """The observation carries the operator's `SETPOINTS` only: a scenario whose
    timeline asks for anything else would leave a policy blind to it."""
    for i, entry in enumerate(scenario.operator.timeline):
        for key in ("com_height_m", "torso_height_m", "hip_roll_deg", "request"):
            if getattr(entry, key) is not None:
                raise ValueError(f"{scenario.source or scenario.name}: operator.timeline[{i}]."
                                 f"{key}: the environment's observation carries only the "
                                 f"operator's {' and '.join(SETPOINTS)}")


def _spec(randomize: str | Path | RandomizationSpec | None) -> RandomizationSpec | None:
    if randomize is None or isinstance(randomize, RandomizationSpec):
        return randomize
    return default_spec() if randomize == "default" else load_spec(randomize)


class WheellegEnv(gym.Env):
    """The BHR-W robot in a task (`task`: a `TASKS` name or a `Task`).

    `randomize`: None (the task's scenario as it is), "default" (the campaigns' default
    spec, docs/campaigns.md), a spec file's path or a `RandomizationSpec`: drawn anew
    each episode. `action_repeat`: control cycles (1 ms each) per step; the baseline
    needs 1, the rate its controllers are made for.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": []}

    def __init__(self, task: str | Task = "balance",
                 randomize: str | Path | RandomizationSpec | None = None,
                 action_repeat: int = 1) -> None:
        if isinstance(task, str) and task not in TASKS:
            raise ValueError(f"task {task!r}: not one of {', '.join(TASKS)}")
        if action_repeat < 1:
            raise ValueError(f"action_repeat: must be at least 1, got {action_repeat}")
        self.task = TASKS[task]() if isinstance(task, str) else task
        self.randomization = _spec(randomize)
        self.action_repeat = action_repeat
        self.base = self.task.scenario()
        _check_operator(self.base)
        # The observation's shapes are a robot's: those of a first observation.
        self.layout = observation_layout(prepare(self.base).robot.observe())
        self.observation_space = spaces.Box(-np.inf, np.inf, (self.layout.size,), np.float64)
        low, high = action_bounds()
        self.action_space = spaces.Box(low, high, dtype=np.float64)
        self.episode = 0
        """Episodes begun (by `reset`)."""
        self.scenario: Scenario | None = None
        """This episode's scenario, every draw resolved (a file of it, written with
        `scenarios.loader.scenario_yaml`, re-runs the episode under the baseline)."""
        self.events = EventList()
        """This episode's events (the run log's), in order."""
        self.sim: Simulation | None = None
        self._supervisor: Controller | None = None
        self._ended = True

    # -- the episode ---------------------------------------------------------------

    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        rng = self.np_random
        scenario = self.task.episode(self.base, rng)
        run_seed = int(rng.integers(2**32))
        if self.randomization is not None:
            scenario, _ = draw_scenario(scenario, self.randomization, rng, run_seed)
        else:
            scenario = scenario.model_copy(update={"seed": run_seed})
        _check_operator(scenario)
        self.scenario = scenario
        self.events = EventList()
        loop = prepare(scenario, run_seed, self.events)
        self.sim, self._operator, self._supervisor = loop.robot, loop.operator, loop.controller
        self._truth = self.sim.truth()
        self._steps = 0
        self._max_steps = round(scenario.duration_s / (self.sim.dt_s * self.action_repeat))
        self._ended = False
        self._logged = 0
        state = self._truth.now()
        self.task.begin(scenario, state)
        self.episode += 1
        obs = self._observe()
        return obs, self._info(state, {}, None)

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self._ended:
            raise RuntimeError("the episode has ended (or not begun): call reset()")
        command = command_from_action(action)
        sim, dt = self.sim, self.sim.dt_s
        terms: dict[str, float] = {}
        why = None
        for _ in range(self.action_repeat):
            sim.apply(command)
            try:
                sim.step()
            except RobotStopped as stop:
                self.events.emit(Event(sim.time_s, "fault", str(stop)))
                why = str(stop)
            state = self._truth.now()
            for name, value in self.task.reward(state, self._command, dt).items():
                terms[name] = terms.get(name, 0.0) + value
            why = why or fall(state)
            obs = self._observe()
            if why:
                break
        self._steps += 1
        terminated = why is not None
        truncated = not terminated and self._steps >= self._max_steps
        self._ended = terminated or truncated
        return obs, float(sum(terms.values())), terminated, truncated, \
            self._info(state, terms, why)

    def _observe(self) -> np.ndarray:
        observation = self.sim.observe()
        self._command: OperatorCommand = self._operator.at(observation.time_s)
        return flatten_observation(self.layout, observation, self._command)

    def _info(self, state: dict[str, float], terms: dict[str, float],
              why: str | None) -> dict[str, Any]:
        new = self.events[self._logged:]
        self._logged = len(self.events)
        return {"time_s": state["time_s"], "truth": dict(state), "reward_terms": dict(terms),
                "ended_by": why, "events": [asdict(e) for e in new]}

    def baseline_controller(self) -> Controller:
        """The supervisor built for this episode by the run loop's `prepare` (with the
        simulation, from the same scenario), for `BaselinePolicy`: handed out once per
        episode, before its first step (a controller keeps state from cycle to cycle)."""
        if self._supervisor is None or self._steps:
            raise RuntimeError("the baseline's controller is handed out after reset() and "
                               "before the episode's first step, once")
        controller, self._supervisor = self._supervisor, None
        return controller
