"""The Gymnasium environments: Gymnasium's own checker, the documented layouts, seeding,
the baseline through the environment being the run loop itself, the baseline keeping
the robot up for a whole balance episode (judged on ground truth), the fall that ends
an episode, and the residual wrapper."""

from __future__ import annotations

import re
import runpy
import warnings
from pathlib import Path

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium", reason="gymnasium is not installed (the [gym] extra)")

from gymnasium.utils.env_checker import check_env  # noqa: E402

import wheelleg.envs  # noqa: E402
from wheelleg.control.events import EventList  # noqa: E402
from wheelleg.envs import (  # noqa: E402
    ENV_IDS,
    BaselinePolicy,
    ResidualAction,
    WheellegEnv,
    action_from_command,
    action_layout,
    command_from_action,
    fall,
    flatten_observation,
    unflatten_observation,
)
from wheelleg.envs.tasks import BalanceTask  # noqa: E402
from wheelleg.eval.campaign import RandomizationSpec  # noqa: E402
from wheelleg.eval.runner import prepare  # noqa: E402
from wheelleg.scenarios import Scenario  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs" / "gym.md"
UNBOUNDED = ("infinity", "symmetric and normalized")
"""check_env's warnings about the spaces' infinite and physical bounds (docs/gym.md says
why they are so); any other warning fails the check."""


def _rollout(env, policy, steps: int) -> tuple[list[np.ndarray], list[dict]]:
    obs_seen, infos = [], []
    obs, info = env.reset(seed=7)
    for _ in range(steps):
        obs, _, terminated, truncated, info = env.step(policy(obs))
        obs_seen.append(obs)
        infos.append(info)
        assert not (terminated or truncated)
    return obs_seen, infos


@pytest.mark.parametrize("env_id", sorted(ENV_IDS))
def test_gymnasium_check_env_passes(env_id):
    env = gym.make(env_id)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    others = [str(w.message) for w in caught if not any(u in str(w.message) for u in UNBOUNDED)]
    assert others == []
    assert env.spec.id == env_id and env.unwrapped.task.name == ENV_IDS[env_id]


def test_the_docs_print_the_layouts_and_the_observation_reads_back():
    env = WheellegEnv("balance")
    text = DOCS.read_text()
    for heading, layout in (("Observation layout", env.unwrapped.layout),
                            ("Action layout", action_layout())):
        table = re.search(rf"### {heading}\n\n(\|.*?)\n\n", text, re.S).group(1)
        assert table == layout.markdown(), f"docs/gym.md: the {heading} table is stale"
    assert env.observation_space.shape == (env.layout.size,)
    assert env.action_space.shape == (action_layout().size,) == (70,)
    obs, _ = env.reset(seed=1)
    observation, command = unflatten_observation(env.layout, obs)
    assert np.array_equal(flatten_observation(env.layout, observation, command), obs)
    assert observation.time_s == 0.0 and observation.q.shape == (14,)
    assert observation.ankle_force_n.shape == (2, 3) and command.request is None
    # The sensors, as the controllers see them: the wheel encoders of the robot placed.
    assert np.array_equal(obs[env.layout["q"].slice], observation.q)
    action = np.arange(70.0)
    assert np.array_equal(action_from_command(command_from_action(action)), action)


def test_a_seed_draws_the_same_episode():
    env = WheellegEnv("balance", randomize="default")
    policy = BaselinePolicy(env)
    first, _ = _rollout(env, policy, 100)
    scenario = env.scenario
    again, _ = _rollout(env, policy, 100)
    assert env.scenario == scenario
    assert all(np.array_equal(a, b) for a, b in zip(first, again, strict=True))
    env.reset(seed=8)
    assert env.scenario.robot.perturbation != scenario.robot.perturbation
    assert env.scenario.operator.timeline != scenario.operator.timeline
    assert env.scenario.seed != scenario.seed


def test_the_baseline_through_the_environment_is_the_run_loop():
    """Through the environment, the baseline drives the robot exactly as `wheelleg run`
    does: the same simulated state after a second, to the bit, with sensor noise and
    latency, a model error and a push drawn for the episode."""
    spec = RandomizationSpec.model_validate({
        "perturbation": {"mass_scale": [0.95, 1.05], "friction_scale": [0.8, 1.2]},
        "sensors": {"noise_scale": [1.0, 1.5], "gyro_bias_radps": [[-1e-3, 1e-3]] * 3,
                    "latency_ms": [2, 3]},
        "pushes": {"count": [1, 1], "force_n": [40.0, 50.0], "duration_s": [0.1, 0.1],
                   "t_fraction": [0.02, 0.03]}})
    env = WheellegEnv("balance", randomize=spec)
    policy = BaselinePolicy(env)
    _, infos = _rollout(env, policy, 1000)
    assert env.scenario.disturbances.pushes and env.scenario.sensors.latency_ms >= 2
    loop = prepare(env.scenario, events=EventList())
    assert loop.run(1000) == 1000
    assert np.array_equal(loop.robot.data.qpos, env.sim.data.qpos)
    assert np.array_equal(loop.robot.data.qvel, env.sim.data.qvel)
    assert [(e.t_s, e.message) for e in loop.events] == [(e.t_s, e.message) for e in env.events]
    assert infos[-1]["time_s"] == pytest.approx(1.0)


def test_the_baseline_keeps_the_robot_up_for_a_20_s_balance_episode():
    """The registered environment, its commands and randomization drawn from seed 0
    (speeds to +-1 m/s, yaw rates to +-0.5 rad/s, model errors, sensor imperfections):
    the baseline balances the whole episode, judged on ground truth."""
    env = gym.make("wheelleg/Balance-v0")
    policy = BaselinePolicy(env)
    obs, info = env.reset(seed=0)
    heights, tilts, contacts, total = [], [], 0.0, 0.0
    while True:
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        truth = info["truth"]
        heights.append(truth["com_height_m"])
        tilts.append(abs(truth["theta_rad"]))
        contacts += truth["contacts_body"] + truth["contacts_floor_hit"]
        total += reward
        if terminated or truncated:
            break
    assert truncated and not terminated and info["ended_by"] is None
    assert info["time_s"] == pytest.approx(20.0)
    assert contacts == 0
    assert min(heights) > 0.65 and max(heights) < 0.78 and max(tilts) < 0.3
    assert abs(heights[-1] - 0.72) < 0.02 and tilts[-1] < 0.05  # at rest, upright
    assert total > 15.0  # of at most 20: the commands are followed most of the time
    assert policy.controller.mode.value == "balance"


def test_zero_torque_falls_and_ends_the_episode():
    env = WheellegEnv("balance")
    env.reset(seed=0)
    for _ in range(3000):
        _, _, terminated, truncated, info = env.step(np.zeros(70))
        if terminated:
            break
    # Unpowered, the legs fold under the robot: the knees go down first.
    assert terminated and not truncated and info["time_s"] < 3.0
    assert info["ended_by"] == fall(info["truth"]) == "a knee touches the ground"
    assert info["truth"]["contacts_knee"] > 0 and info["truth"]["com_height_m"] < 0.6
    with pytest.raises(RuntimeError, match="call reset"):
        env.step(np.zeros(70))


def test_the_residual_wrapper_at_zero_is_the_baseline():
    env = ResidualAction(WheellegEnv("balance", randomize="default"))
    assert env.action_space.shape == (14,) and env.action_space.high.max() == 1.0
    plain = WheellegEnv("balance", randomize="default")
    first, infos = _rollout(plain, BaselinePolicy(plain), 200)
    wrapped, _ = _rollout(env, lambda _: np.zeros(14, np.float32), 200)
    assert all(np.array_equal(a, b) for a, b in zip(first, wrapped, strict=True))
    assert abs(infos[-1]["truth"]["yaw_w_rad"]) < 1e-3
    # A residual acts on the robot: 4 N m more on the left wheel and less on the right
    # turn it right against the baseline, which holds a zero yaw rate.
    _, infos = _rollout(env, lambda _: np.array([0, 0, 0, 1, 0, 0, 0, -1, *[0] * 6],
                                                np.float32), 200)
    assert infos[-1]["truth"]["yaw_w_rad"] < -0.02


def test_the_crawl_tunnel_baseline_makes_progress():
    env = gym.make("wheelleg/CrawlTunnel-v0", randomize=None)
    policy = BaselinePolicy(env)
    obs, info = env.reset(seed=0)
    start = info["truth"]["com_world_x_m"]
    progress = 0.0
    for _ in range(4500):  # 2 s of standstill that calibrate the gyro, then 2.5 s
        obs, _, terminated, truncated, info = env.step(policy(obs))
        progress += info["reward_terms"]["progress"]
        assert not (terminated or truncated) and info["reward_terms"]["contact"] == 0.0
    # Along the first straight, progress is the CoM's advance along +x.
    assert progress == pytest.approx(info["truth"]["com_world_x_m"] - start, abs=0.01)
    assert progress > 0.3  # crawling at 0.35 m/s after it sets off
    assert policy.controller.mode.value == "crawl"


def test_bad_arguments_are_refused_with_their_reason():
    with pytest.raises(ValueError, match="task 'swim': not one of balance, crawl_tunnel"):
        WheellegEnv("swim")
    with pytest.raises(ValueError, match="action_repeat: must be at least 1"):
        WheellegEnv("balance", action_repeat=0)
    with pytest.raises(ValueError, match="action_repeat=1"):
        BaselinePolicy(WheellegEnv("balance", action_repeat=10))

    class Kneel(BalanceTask):
        def scenario(self) -> Scenario:
            base = super().scenario().model_dump()
            base["operator"]["timeline"] = [{"t_s": 1.0, "request": "kneel"}]
            return Scenario.model_validate(base)

    with pytest.raises(ValueError, match=r"operator\.timeline\[0\]\.request: the "
                                         r"environment's observation carries only"):
        WheellegEnv(Kneel())
    env = WheellegEnv("balance")
    with pytest.raises(RuntimeError, match="call reset"):
        env.step(np.zeros(70))
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"action of shape \(14,\): expected \(70,\)"):
        env.step(np.zeros(14))


def test_the_example_runs_the_baseline(capsys):
    example = runpy.run_path(str(ROOT / "examples" / "baseline_rollout.py"))
    result = example["main"](["--env", "wheelleg/Balance-v0", "--seed", "2", "--seconds", "0.5"])
    assert result["time_s"] == pytest.approx(0.5) and not result["terminated"]
    assert "com height" in capsys.readouterr().out
    assert wheelleg.envs.ENV_IDS
