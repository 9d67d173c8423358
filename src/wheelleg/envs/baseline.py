"""The project's own controllers as a policy, and a wrapper to learn on top of them.

`BaselinePolicy` maps a flat observation to a flat action through the supervisor and
the controllers of the table of modes, exactly as the run loop drives them: through the
environment it reproduces `wheelleg run` of the episode's scenario. `ResidualAction`
makes the action a small torque added to the baseline's, the usual way to learn on a
robot that already stands.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from wheelleg.envs.layout import (
    action_bounds,
    action_from_command,
    action_layout,
    unflatten_observation,
)
from wheelleg.robot.joints import N_ACTUATED


class BaselinePolicy:
    """obs -> action: the supervisor of the environment's episode (built by the run
    loop's `prepare` at each `reset`, taken at the episode's first observation) on the
    observation read back into an `Observation` and the operator's command. For a single
    environment (it takes the supervisor from `env.unwrapped`), at `action_repeat` 1."""

    def __init__(self, env: gym.Env) -> None:
        self.env = env.unwrapped
        if getattr(self.env, "action_repeat", None) != 1:
            raise ValueError("BaselinePolicy: the baseline's controllers run every 1 ms "
                             "control cycle; make the environment with action_repeat=1")
        self._episode = 0
        self.controller: Any = None
        """The supervisor of the current episode."""

    def __call__(self, observation: np.ndarray) -> np.ndarray:
        if self._episode != self.env.episode:
            self.controller = self.env.baseline_controller()
            self._episode = self.env.episode
        obs, command = unflatten_observation(self.env.layout, observation)
        return action_from_command(self.controller.step(obs, command))


class ResidualAction(gym.Wrapper):
    """The action is a torque per joint in [-1, 1] (`wheelleg.robot.joints` order),
    times `scale` of the drive's torque limit, added to the baseline's feed-forward
    torque: action 0 is the baseline, and a policy explores around a robot that
    balances instead of one that falls at once."""

    def __init__(self, env: gym.Env, scale: float = 0.1) -> None:
        super().__init__(env)
        if not 0.0 < scale <= 1.0:
            raise ValueError(f"scale: must be in (0, 1], got {scale}")
        self.baseline = BaselinePolicy(env)
        self._tau = action_layout()["tau_ff"].slice
        self._tau_max = scale * action_bounds()[1][self._tau]
        self.action_space = spaces.Box(-1.0, 1.0, (N_ACTUATED,), np.float32)
        self._obs: np.ndarray | None = None

    def reset(self, **kwargs: Any) -> tuple[np.ndarray, dict[str, Any]]:
        self._obs, info = self.env.reset(**kwargs)
        return self._obs, info

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        command = self.baseline(self._obs)
        command[self._tau] += np.clip(np.asarray(action, dtype=float), -1.0, 1.0) * self._tau_max
        self._obs, reward, terminated, truncated, info = self.env.step(command)
        return self._obs, reward, terminated, truncated, info
