"""Gymnasium environments of the BHR-W robot (docs/gym.md).

Importing this package registers `wheelleg/Balance-v0` (balance on two wheels following
drawn speed and yaw-rate commands, 20 s) and `wheelleg/CrawlTunnel-v0` (crawl through
the 0.60 x 0.80 m tunnel of Experiment 5.2, 32 s), both with the campaigns' default
randomization drawn each episode:

    import gymnasium as gym
    import wheelleg.envs
    env = gym.make("wheelleg/Balance-v0")
"""

from gymnasium.envs.registration import register

from wheelleg.envs.baseline import BaselinePolicy, ResidualAction
from wheelleg.envs.env import WheellegEnv, fall
from wheelleg.envs.layout import (
    Layout,
    Slot,
    action_from_command,
    action_layout,
    command_from_action,
    flatten_observation,
    observation_layout,
    unflatten_observation,
)
from wheelleg.envs.tasks import TASKS, BalanceTask, CrawlTunnelTask, Task

ENV_IDS = {"wheelleg/Balance-v0": "balance", "wheelleg/CrawlTunnel-v0": "crawl_tunnel"}
"""The registered ids and their tasks."""

for _id, _task in ENV_IDS.items():
    register(id=_id, entry_point="wheelleg.envs.env:WheellegEnv",
             kwargs={"task": _task, "randomize": "default"})

__all__ = [
    "ENV_IDS", "TASKS", "BalanceTask", "BaselinePolicy", "CrawlTunnelTask",
    "Layout", "ResidualAction", "Slot", "Task", "WheellegEnv", "action_from_command",
    "action_layout", "command_from_action", "fall", "flatten_observation",
    "observation_layout", "unflatten_observation",
]
