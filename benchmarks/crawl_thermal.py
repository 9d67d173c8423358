"""How long each crawl height can be held before the elbows fold back (issue 15 item 3).

The crawl posture is held (`hold` mode) for `--seconds` at each torso height; the
elbows' RMS torque over their angle-dependent rating r (`metrics.json`'s
`joint_torque`) then gives, through the drives' I^2 t model (`sim/drives.py`: the
thermal state follows r^2 through a first-order lag of the drive's time constant), the
time from cold until the state reaches the fold-back start: -tau ln(1 - start / r^2).

    .venv/bin/python benchmarks/crawl_thermal.py [--heights 0.31 0.33 0.35 0.40 0.45]
"""

from __future__ import annotations

import argparse
import math
import tempfile
from pathlib import Path

from wheelleg.eval.runner import run_scenario
from wheelleg.robot.params import DEFAULT, DRIVE_FOLDBACK_START
from wheelleg.scenarios.schema import Scenario


def hold_time_s(ratio: float, tau_s: float) -> float:
    """Time [s] from cold until a drive at `ratio` times its rating starts folding back."""
    heat = ratio * ratio
    return math.inf if heat <= DRIVE_FOLDBACK_START else -tau_s * math.log(
        1.0 - DRIVE_FOLDBACK_START / heat)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--heights", type=float, nargs="+", default=[0.31, 0.33, 0.35, 0.40, 0.45],
                   help="torso heights [m]")
    p.add_argument("--seconds", type=float, default=2.0, help="hold time simulated [s]")
    args = p.parse_args()
    tau = next(j.thermal_tau_s for j in DEFAULT.actuated_joints if j.name == "left_elbow")
    print("| torso height | elbow RMS | rated | ratio | held from cold |\n|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for h in args.heights:
            sc = Scenario.model_validate({
                "description": "the crawl posture held", "duration_s": args.seconds,
                "robot": {"initial": {"mode": "hold", "pose": "crawl", "torso_height_m": h}}})
            elbow = run_scenario(sc, Path(tmp) / f"{h}", plots=False).metrics[
                "joint_torque"]["left_elbow"]
            r = elbow["rms_over_rated"]
            print(f"| {h:.2f} m | {elbow['rms_nm']:.1f} N m | {elbow['rated_nm']:.1f} N m "
                  f"| {r:.2f} | {hold_time_s(r, tau):.0f} s |", flush=True)


if __name__ == "__main__":
    main()
