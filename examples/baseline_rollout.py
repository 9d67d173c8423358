"""Run the baseline (the project's own controllers) through a Gymnasium environment and
print what ground truth says of the episode. It trains nothing: it shows the loop a
learning user writes, with the baseline in the policy's place.

    python examples/baseline_rollout.py                                # Balance-v0, seed 0
    python examples/baseline_rollout.py --env wheelleg/CrawlTunnel-v0 --seed 3
    python examples/baseline_rollout.py --no-randomize --scenario-out episode.yaml
    wheelleg run episode.yaml --video                                  # the same episode

docs/gym.md describes the environments.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

import gymnasium as gym

import wheelleg.envs
from wheelleg.envs import BaselinePolicy
from wheelleg.scenarios.loader import scenario_yaml


def main(argv: list[str] | None = None) -> dict[str, Any]:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--env", default="wheelleg/Balance-v0", choices=sorted(wheelleg.envs.ENV_IDS))
    p.add_argument("--seed", type=int, default=0, help="the episode's seed (reset(seed=...))")
    p.add_argument("--seconds", type=float, help="stop after this much simulated time [s]")
    p.add_argument("--no-randomize", action="store_true",
                   help="the task's scenario as it is (no model errors, noise or pushes)")
    p.add_argument("--scenario-out", type=Path,
                   help="write the episode's scenario here (`wheelleg run` re-runs it)")
    args = p.parse_args(argv)

    env = gym.make(args.env, **({"randomize": None} if args.no_randomize else {}))
    policy = BaselinePolicy(env)
    obs, info = env.reset(seed=args.seed)
    if args.scenario_out:
        args.scenario_out.write_text(scenario_yaml(env.unwrapped.scenario), encoding="utf-8")
    total, lowest, tilt, wall0 = 0.0, float("inf"), 0.0, time.perf_counter()
    terminated = truncated = False
    while not (terminated or truncated):
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        total += reward
        lowest = min(lowest, info["truth"]["com_height_m"])
        tilt = max(tilt, abs(info["truth"]["theta_rad"]))
        if args.seconds is not None and info["time_s"] >= args.seconds - 1e-9:
            break
    truth = info["truth"]
    wall = time.perf_counter() - wall0
    print(f"{args.env} seed {args.seed}: {info['time_s']:.2f} s simulated in {wall:.1f} s, "
          f"return {total:.3f}, {'terminated: ' + info['ended_by'] if terminated else 'up'}")
    print(f"  end (ground truth): com height {truth['com_height_m']:.4f} m, tilt "
          f"{truth['theta_rad']:+.4f} rad, at ({truth['com_world_x_m']:.3f}, "
          f"{truth['com_world_y_m']:.3f}) m; lowest com height {lowest:.4f} m, largest tilt "
          f"{tilt:.4f} rad; baseline mode {policy.controller.mode.value}")
    return {"time_s": info["time_s"], "return": total, "terminated": terminated,
            "truncated": truncated, "truth": truth}


if __name__ == "__main__":
    main()
