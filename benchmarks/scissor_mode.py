"""The legs' scissor mode of the balancing robot: its frequency and damping, measured.

The calves are pushed fore and aft in antiphase (150 N for 20 ms each, at 1 s) and the
axle's true yaw rate against the torso's (the telemetry's truth: `yaw_rate_radps` less
the derivative of `torso_yaw_rad`) rings down. The ring-down's frequency is taken from
its zero crossings and its damping ratio from the logarithmic decrement of its
successive swings (those above five times the noise before the push), on either engine,
at any latency, with the yaw loop closed or opened (`--open-yaw`: its gains zeroed, a
measurement of the robot, not a way to run it).

    .venv/bin/python benchmarks/scissor_mode.py [--engine mujoco|pybullet]
        [--latency-ms 1] [--command-ms 1] [--open-yaw]

`wheelleg.models.scissor_yaw` is the model of this mode; docs/engines.md has the figures.
"""

from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np

from wheelleg.control import lqr
from wheelleg.eval.runner import run_scenario
from wheelleg.eval.telemetry import read_telemetry
from wheelleg.scenarios.schema import Scenario

PUSH_S = 1.0
"""When the calves are pushed [s]."""


def ring_down(t: np.ndarray, rate: np.ndarray, noise: float) -> tuple[float, float, int]:
    """Frequency [Hz], damping ratio [-] and the number of swings used, of the
    oscillation `rate` (after the push) whose swings stand above `noise`."""
    r = rate - np.median(rate[t > t[0] + 1.0]) if t[-1] > t[0] + 1.0 else rate
    swings = []
    start = 0
    crossings = np.flatnonzero(np.signbit(r[1:]) != np.signbit(r[:-1])) + 1
    for end in crossings:
        if end - start > 2:
            k = start + int(np.argmax(np.abs(r[start:end])))
            swings.append((t[k], abs(r[k])))
        start = end
    swings = [s for s in swings if s[1] > noise]
    kept = []
    for s in swings:  # the ring-down: swings while they keep above the noise, in order
        if kept and s[0] - kept[-1][0] > 0.2:
            break
        kept.append(s)
    if len(kept) < 3:
        return float("nan"), float("nan"), len(kept)
    ts, amps = np.array(kept).T
    f = 0.5 / float(np.mean(np.diff(ts)))
    decay = -np.polyfit(ts, np.log(amps), 1)[0]  # [1/s]
    return f, float(decay / np.hypot(2 * np.pi * f, decay)), len(kept)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--engine", default="mujoco", choices=("mujoco", "pybullet"))
    ap.add_argument("--latency-ms", type=float, default=1.0, help="observation latency [ms]")
    ap.add_argument("--command-ms", type=float, default=1.0, help="command latency [ms]")
    ap.add_argument("--open-yaw", action="store_true", help="zero the yaw loop's gains")
    args = ap.parse_args()
    if args.open_yaw:
        lqr._yaw_gains = lambda *_: (0.0, 0.0)
        lqr.GainSchedule.scissor = lambda self, model: np.zeros(4)
    scenario = Scenario.model_validate({
        "description": "scissor mode", "duration_s": PUSH_S + 1.5,
        "robot": {"initial": {"mode": "balance", "pose": "stand"}},
        "sensors": {"latency_ms": args.latency_ms, "command_latency_ms": args.command_ms},
        "disturbances": {"pushes": [
            {"t_s": PUSH_S, "body": f"{side}_calf", "force_n": [sign * 150.0, 0.0, 0.0],
             "duration_s": 0.02} for side, sign in (("left", -1.0), ("right", 1.0))]},
    })
    with tempfile.TemporaryDirectory() as tmp:
        m = run_scenario(scenario, Path(tmp), plots=False, engine=args.engine).metrics
        tel = read_telemetry(Path(tmp) / "telemetry.parquet")
    t = tel["time_s"]
    rate = tel["yaw_rate_radps"] - np.gradient(np.unwrap(tel["torso_yaw_rad"]), t)
    before = (t > PUSH_S - 0.5) & (t < PUSH_S)
    noise = float(np.sqrt(np.mean(rate[before] ** 2)))
    after = t > PUSH_S + 0.03  # from the end of the push
    f, zeta, n = ring_down(t[after], rate[after], 5.0 * noise)
    late = t > PUSH_S + 0.5
    print(f"{args.engine}, {args.latency_ms:g} ms + {args.command_ms:g} ms, yaw loop "
          f"{'open' if args.open_yaw else 'closed'}: fell {m['fell']}; scissor rate "
          f"{noise:.4f} rad/s RMS before the push, {np.abs(rate[after]).max():.3f} at most "
          f"after it, {np.abs(rate[late]).max():.3f} at most from 0.5 s after it; "
          f"ring-down {f:.2f} Hz, damping ratio {zeta:.3f} ({n} swings)")


if __name__ == "__main__":
    main()
